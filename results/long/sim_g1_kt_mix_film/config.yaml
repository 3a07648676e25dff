# morphformer TrainConfig, complete (docs/design/config.md): `morphformer train --config <this file>` reruns it
name: sim_g1/kt_mix_film
model:
  vision:
    image_size: 32
    patch_size: 8
    width: 64
    depth: 2
    mlp_dim: 128
    num_heads: 2
  vlm:
    width: 64
    depth: 4
    mlp_dim: 128
    num_heads: 4
    num_kv_heads: 1
    head_dim: 16
  expert:
    width: 64
    depth: 4
    mlp_dim: 128
    num_heads: 4
    num_kv_heads: 1
    head_dim: 16
  vocab_size: 512
  max_token_len: 64
  horizon: 16
  max_action_dim: 32
  max_state_dim: 32
  state_bins: 256
  num_steps: 10
  time_min_period: 0.004
  time_max_period: 4.0
  loss_over_real_dims: false
  env_state_dim: 14
  state_token: true
  env_state_in_prompt: false
  gradient_checkpointing: false
  morphology:
    kinematic_tokens: true
    chunks: 1
    encoder: linear
    aux_tokens: 0
    chunk_embedding: true
    topology: mix
    topology_init: zero
    soft_per_head: false
    spd_max: 8
    adj_theta_max: 4.0
    max_joints: 32
    film: true
    kt_attend_actions: true
    axis_frame: joint
datasets:
- repo_id: local/g1_dex1_red_block_in_yellow_box
  embodiment: g1_dex1
  root: data/g1_dex1_red_block_in_yellow_box
  weight: 1.0
  action_joints: null
  cameras: {}
  state_key: observation.state
  action_key: action
  check_joint_names: true
  video_backend: null
  episode_fraction: 1.0
  episode_seed: 0
  action_space: absolute
  absolute_joints: null
  env_state_key: observation.environment_state
init_weights: ''
tokenizer: word
image_slots: []
finetune: full
batch_size: 32
steps: 40000
lr: 0.002
min_lr: 0.0002
warmup_steps: 200
weight_decay: 1.0e-10
betas:
- 0.9
- 0.95
grad_clip: 1.0
ema_decay: 0.999
seed: 0
save_interval: 5000
log_interval: 50
eval_interval: 0
keep_checkpoints: 3
num_workers: 0
norm_max_samples: 100000
gradient_checkpointing: true
mixed_precision: auto
fsdp: false
wandb: false
output_dir: runs/long/sim_g1_kt_mix_film

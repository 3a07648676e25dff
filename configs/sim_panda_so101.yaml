# The CPU benchmark mixture: Panda (our sim, 3 tasks) : SO-101 = 8:2, small model, KT + Mix-Mask + FiLM.
# Collect the data first:
#   morphformer collect --embodiment panda --task cube_in_bowl --episodes 50 --out data/panda_cube_in_bowl
#   (same for can_in_mug, banana_in_bin; so101 orange_on_plate)
# Train:  morphformer train --config configs/sim_panda_so101.yaml [--field=value ...]
preset: sim_panda_so101/kt_mix_film   # start from a preset; every field below overrides it
name: sim_panda_so101_kt_mix_film
datasets:
  - {repo_id: local/panda_cube_in_bowl, embodiment: panda, root: data/panda_cube_in_bowl, weight: 2.667}
  - {repo_id: local/panda_can_in_mug, embodiment: panda, root: data/panda_can_in_mug, weight: 2.667}
  - {repo_id: local/panda_banana_in_bin, embodiment: panda, root: data/panda_banana_in_bin, weight: 2.666}
  - {repo_id: local/so101_orange_on_plate, embodiment: so101, root: data/so101_orange_on_plate, weight: 2}
steps: 3000
batch_size: 16
lr: 3.0e-4
ema_decay: null
output_dir: runs/train/sim_panda_so101_kt_mix_film

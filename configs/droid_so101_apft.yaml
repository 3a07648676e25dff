# The paper's multi-embodiment protocol (Table 3): DROID 1/8 (Panda) + LeIsaac pick-orange (SO-101), 8:2,
# AP-FT of pi0.5 from lerobot/pi05_base (VLM frozen), bs 32, H 16, 125k steps. Needs GPUs:
#   accelerate launch --multi_gpu --num_processes 8 -m morphformer.cli train --config configs/droid_so101_apft.yaml
# The datasets come from the preset (src/morphformer/data/presets.py: published schemas, camera maps, DROID's
# 1/8 episode subset); listing `datasets:` here would replace them. Point them at local copies with overrides:
#   ... --datasets.0.root=/data/droid_1.0.1 --datasets.1.root=/data/leisaac-pick-orange
preset: droid_so101_apft/kt_mix_film
tokenizer: /path/to/paligemma/tokenizer.model   # or the hub id google/paligemma-3b-pt-224 (gated)
init_weights: lerobot/pi05_base                 # or a local model.safetensors
ema_decay: null
output_dir: runs/train/droid_so101_apft_kt_mix_film

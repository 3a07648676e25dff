# The CPU benchmark's state track, Panda (3 tasks) : SO-101 = 8:2, KT + Mix-Mask + FiLM: the preset
# sim_panda_so101/kt_mix_film as a file (src/morphformer/train/presets.py: the `tiny` model, batch 32,
# lr 2e-3, EMA 0.999, 40k steps; each dataset binds its action space and environment state).
# Collect the data first (the long runs used 200 demonstrations per task):
#   morphformer collect --embodiment panda --task cube_in_bowl --episodes 200 --obs-mode state --out data/panda_cube_in_bowl
#   (the same for can_in_mug and banana_in_bin; --embodiment so101 --task orange_on_plate)
# Train:  morphformer train --config configs/sim_panda_so101.yaml [--field=value ...]
# The datasets come from the preset; listing `datasets:` here would replace them. Point them at other
# folders with overrides: --datasets.3.root=/data/so101_orange_on_plate. The quickstart's length: --steps=6000.
preset: sim_panda_so101/kt_mix_film
output_dir: runs/train/sim_panda_so101_kt_mix_film

"""Helpers for testing and benchmarking code built on morphformer; the library itself never imports them.

- `random_dataset.write_random_dataset`: a small LeRobot dataset of random states, actions and
  images for any joint names, written with LeRobot's own writer.
- `lerobot_peer.lerobot_sizes`, `lerobot_peer.lerobot_config`: LeRobot's own pi0.5 built at a
  `Pi05Config`'s sizes, the reference that parity tests and benchmarks compare against.
- `checkpoints.random_checkpoint`, `checkpoints.smoke_config`: a real checkpoint from a step or two
  of training on random datasets, and the short `TrainConfig` behind it.
- `reacher`: a two-joint planar reacher gymnasium env with its own observation keys and action
  convention, its URDF and scripted `.npz` recordings: the "own robot" of docs/guide/own-robot.md.
- `sentencepiece_model.write_sentencepiece_model`: a small SentencePiece model with PaliGemma's
  special ids, so the SentencePiece tokenizer's code path runs offline.

They ship with the package (not in tests/) because the scripts in bench/ and the LeRobot plugin's
tests use them too (docs/design/training.md, "Test and benchmark helpers").
"""

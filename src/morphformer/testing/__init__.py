"""Helpers for testing and benchmarking code built on morphformer; the library itself never imports them.

- `random_dataset.write_random_dataset`: a small LeRobot dataset of random states, actions and
  images for any joint names, written with LeRobot's own writer.
- `lerobot_peer.lerobot_sizes`, `lerobot_peer.lerobot_config`: LeRobot's own pi0.5 built at a
  `Pi05Config`'s sizes, the reference that parity tests and benchmarks compare against.

They ship with the package (not in tests/) because the scripts in bench/ and the LeRobot plugin's
tests use them too (docs/design/training.md, "Test and benchmark helpers").
"""

"""Training: `TrainConfig` and presets, the accelerate trainer and checkpoints (the deployable policy: `morphformer.policy`)."""

"""Training: the config (presets and validation), the trainer of Algorithm 1, checkpoints, trained policies."""

"""Training: config, the trainer loop, checkpoints and CSV logs."""

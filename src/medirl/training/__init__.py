"""MEDIRL training: sampling, losses, schedule, checkpoints, distributed."""

"""Training of the trackers: one process or torchrun DDP, checkpoints with their config, exact resume."""

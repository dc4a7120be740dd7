"""uavmec.training."""

"""uavmec.plotting."""

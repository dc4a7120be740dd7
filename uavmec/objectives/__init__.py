"""uavmec.objectives."""

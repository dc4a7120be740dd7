"""uavmec.physics."""

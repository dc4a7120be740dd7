"""uavmec.policies."""

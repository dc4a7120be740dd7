"""uavmec.analysis."""

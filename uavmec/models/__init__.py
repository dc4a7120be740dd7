"""uavmec.models."""

"""The command-line apps: ``python -m uavmec.train``, ``uavmec.evaluate`` and ``uavmec.sweep`` (Hydra mains)."""

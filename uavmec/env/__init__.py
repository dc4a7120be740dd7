"""The two-hop UAV-MEC environment: config, observations, TorchRL EnvBase."""

from uavmec.env.config import ConfigError, EnvConfig, Layout

__all__ = ["ConfigError", "EnvConfig", "Layout"]

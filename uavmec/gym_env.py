"""The Gymnasium facade under its first name: :mod:`uavmec.env.gym`, re-exported (importing
this module registers ``uavmec/TwoHopAoI-v0`` as that one does; ``gym.make(
"uavmec.gym_env:uavmec/TwoHopAoI-v0")`` keeps working)."""

from typing import Any

from uavmec.env import gym as _gym
from uavmec.env.gym import ENV_ID, TwoHopAoIGymEnv, observation_bounds, register

__all__ = ["ENV_ID", "TwoHopAoIGymEnv", "observation_bounds", "register"]


def __getattr__(name: str) -> Any:
    """Any other name of :mod:`uavmec.env.gym` (``INFO_KEYS``, ``OBS_KEYS``, …)."""
    return getattr(_gym, name)

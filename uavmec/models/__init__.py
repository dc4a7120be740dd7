"""Actor and critic networks of MADDPG and FRL (SPEC §10)."""

from __future__ import annotations

from uavmec.models.actors import (
    NETWORK_PRESETS,
    NetworkConfig,
    make_actors,
    make_bs_actor,
    make_joint_policy,
    make_uav_actor,
)
from uavmec.models.critics import (
    joint_action_dim,
    make_central_critic,
    make_global_critic,
    make_local_critic,
)

__all__ = [
    "NETWORK_PRESETS", "NetworkConfig", "joint_action_dim", "make_actors", "make_bs_actor",
    "make_central_critic", "make_global_critic", "make_joint_policy", "make_local_critic",
    "make_uav_actor",
]

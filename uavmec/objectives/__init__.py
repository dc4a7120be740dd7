"""Losses of MADDPG and FRL, and federated aggregation of the UAV actors (SPEC §10)."""

from __future__ import annotations

from uavmec.objectives.common import (
    TwoGroupLoss,
    fake_batch,
    flat_joint_action,
    per_agent_joint_actions,
    td0_target,
)
from uavmec.objectives.federation import Federation, federate_, federation_matrix
from uavmec.objectives.frl import FRLLoss
from uavmec.objectives.maddpg import MADDPGLoss

__all__ = [
    "FRLLoss", "Federation", "MADDPGLoss", "TwoGroupLoss", "fake_batch", "federate_",
    "federation_matrix", "flat_joint_action", "per_agent_joint_actions", "td0_target",
]

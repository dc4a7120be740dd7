"""Geometry and mobility (SPEC §1, §9): displacement, clipping, the collision rule.

All functions are pure and batched over any leading dims ``*B``; positions are
horizontal coordinates in metres, shape ``[*B, M, 2]``.
"""

from __future__ import annotations

import torch
from torch import Tensor


def horizontal_distance(a_xy: Tensor, b_xy: Tensor) -> Tensor:
    """Pairwise horizontal distances (m): ``[*B, M, 2] × [*B, K, 2] → [*B, M, K]``."""
    return torch.linalg.vector_norm(a_xy.unsqueeze(-2) - b_xy.unsqueeze(-3), dim=-1)


def displacement(move: Tensor, *, max_step: float) -> Tensor:
    """Displacement (m) from raw move actions ``[*B, M, 2]`` in [−1, 1].

    ``move · D``, rescaled to length D when longer (SPEC §9).
    """
    disp = move * max_step
    length = torch.linalg.vector_norm(disp, dim=-1, keepdim=True)
    scale = torch.where(length > max_step, max_step / length.clamp_min(1e-12),
                        torch.ones_like(length))
    return disp * scale


def move_uavs(uav_xy: Tensor, move: Tensor, *, max_step: float, area: float,
              min_separation: float) -> tuple[Tensor, Tensor]:
    """Apply one slot of motion with the collision rule (SPEC §9, step 1).

    The proposed position is the old one plus :func:`displacement`, clipped to
    ``[0, area]²``. Then, for at most M rounds, every UAV closer than
    ``min_separation`` to another UAV's current position (proposed, or old if it
    already reverted) reverts to its old position — violations are evaluated
    simultaneously and every UAV involved reverts, even one that proposed no move.

    Returns:
        ``(new_xy [*B, M, 2], blocked [*B, M] bool)``; blocked UAVs pay the penalty.
    """
    proposed = (uav_xy + displacement(move, max_step=max_step)).clamp(0.0, area)
    num_uavs = uav_xy.shape[-2]
    blocked = torch.zeros(uav_xy.shape[:-1], dtype=torch.bool, device=uav_xy.device)
    eye = torch.eye(num_uavs, dtype=torch.bool, device=uav_xy.device)
    pos = proposed
    for _ in range(num_uavs):
        dist = horizontal_distance(pos, pos)
        violation = ((dist < min_separation) & ~eye).any(dim=-1)
        if not bool(violation.any()):
            break
        blocked = blocked | violation
        pos = torch.where(blocked.unsqueeze(-1), uav_xy, proposed)
    return pos, blocked


def nearest_uav(uav_xy: Tensor, dev_xy: Tensor) -> Tensor:
    """Index of each device's horizontally nearest UAV, ties to the lowest index: ``[*B, K]``."""
    return horizontal_distance(uav_xy, dev_xy).argmin(dim=-2)

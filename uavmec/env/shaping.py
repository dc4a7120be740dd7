"""Potential-based reward shaping for the trajectory (Ng, Harada & Russell 1999).

A training option, off by default (SPEC §10b; docs/learning.md): the agents learn
from r + F with F = γ·Φ(s') − Φ(s), where Φ depends on the state only. Such an F
leaves the optimal policy of the γ-discounted problem unchanged (Ng et al. 1999,
Thm. 1) and the AoI metrics are not rewards, so no reported number changes
meaning; what it changes is that a move's effect on Φ arrives in the *same* slot,
where a critic can see it, instead of through ages many slots later.

``coverage``: Φ(s) = −κ · mean_k min_m d_km / r_max, the mean horizontal distance
of each device to its nearest UAV in coverage radii, times κ = ``shaping_scale``.
Its maximisers are k-medians positions over the devices, which is where the
`static` heuristic hovers.
"""

from __future__ import annotations

from torch import Tensor

from uavmec.env.config import SHAPINGS
from uavmec.physics import horizontal_distance

__all__ = ["SHAPINGS", "coverage_potential", "shaping_reward"]


def coverage_potential(uav_xy: Tensor, dev_xy: Tensor, *, scale: float, radius_m: float) -> Tensor:
    """Φ(s) = −scale · mean_k min_m ‖u_m − x_k‖ / radius_m: ``[*B]`` (reward units).

    Args:
        uav_xy: ``[*B, M, 2]`` UAV positions (m).
        dev_xy: ``[*B, K, 2]`` device positions (m).
        scale: κ ≥ 0, reward units per coverage radius of mean distance.
        radius_m: coverage radius r_max (m), the distance unit.
    """
    nearest = horizontal_distance(uav_xy, dev_xy).amin(-2)  # [*B, K]
    return -scale * nearest.mean(-1) / radius_m


def shaping_reward(uav_xy: Tensor, dev_xy: Tensor, next_uav_xy: Tensor, next_dev_xy: Tensor, *,
                   scale: float, radius_m: float, gamma: float) -> Tensor:
    """F = γ·Φ(s') − Φ(s): ``[*B]``, added to every agent's reward of the slot s → s'."""
    before = coverage_potential(uav_xy, dev_xy, scale=scale, radius_m=radius_m)
    after = coverage_potential(next_uav_xy, next_dev_xy, scale=scale, radius_m=radius_m)
    return gamma * after - before

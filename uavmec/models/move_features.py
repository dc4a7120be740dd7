"""Critic features of where this slot's move takes the UAVs (SPEC §10b, critic option).

A move action changes the value only through the UAVs' next positions, and the
value of a position depends on the distances to the devices — a product of
action and state that an MLP on ``(s, a)`` must discover from data. These pure,
differentiable functions compute it in closed form from the action, so that a
critic sees ``(s, a, φ(s, a))`` and ``∂Q/∂a_move`` flows through the known
geometry: p' = clip(p + D·move/max(1, |move|), 0, W) (SPEC §9, the collision rule
ignored), distances d_{m,k} = |p'_m − x̂_k| / W and a soft coverage flag
σ((r_max − W·d)/(2D)) (≈ 1 inside the coverage radius, ≈ 0 outside).

``critic_move_features=true`` switches them on for every critic that sees UAV
actions (MADDPG's centralised critics, FRL's global and UAV local critics).
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from uavmec.env.config import EnvConfig
from uavmec.env.observations import state_positions


def step_of(move: Tensor, cfg: EnvConfig) -> Tensor:
    """Displacement (area units) of move actions ``[..., 2]``: D·a, rescaled to length D if longer."""
    norm = torch.linalg.vector_norm(move, dim=-1, keepdim=True)
    return move / norm.clamp_min(1.0) * (cfg.max_step_m / cfg.area_m)


def soft_coverage(dist: Tensor, cfg: EnvConfig) -> Tensor:
    """σ((r_max − W·d) / (2D)) for distances ``d`` in area units."""
    return torch.sigmoid((cfg.coverage_radius_m - cfg.area_m * dist) / (2.0 * cfg.max_step_m))


def global_move_features(cfg: EnvConfig, state: Tensor, joint_action: Tensor) -> Tensor:
    """``[*, 2MK + 3K]``: distances and soft coverage of every (UAV, device) pair after the
    move, each device's soft "covered by any UAV", and that times its UAV-tier age."""
    m, k = cfg.num_uavs, cfg.num_devices
    dev, uav = state_positions(cfg, state)
    move = joint_action[..., :m * cfg.uav_action_dim].unflatten(-1, (m, cfg.uav_action_dim))
    nxt = (uav + step_of(move[..., :2], cfg)).clamp(0.0, 1.0)                  # [*, M, 2]
    dist = torch.linalg.vector_norm(nxt.unsqueeze(-2) - dev.unsqueeze(-3), dim=-1)  # [*, M, K]
    cov = soft_coverage(dist, cfg)
    any_cov = 1.0 - torch.prod(1.0 - cov, dim=-2)                               # [*, K]
    aoi_uav = state[..., :k]
    return torch.cat([dist.flatten(-2), cov.flatten(-2), any_cov, any_cov * aoi_uav,
                      (1.0 - any_cov) * aoi_uav], dim=-1)


def local_move_features(cfg: EnvConfig, obs: Tensor, action: Tensor) -> Tensor:
    """``[*, 3K]`` for one UAV's own observation and action: distance to each device after
    its move, soft coverage, and coverage times the device's UAV-tier age."""
    k = cfg.num_devices
    rel = obs[..., 2 * k:4 * k].unflatten(-1, (k, 2))                         # x̂_k − x_m, ÷ W
    rel_next = rel - step_of(action[..., :2], cfg).unsqueeze(-2)
    dist = torch.linalg.vector_norm(rel_next, dim=-1)
    cov = soft_coverage(dist, cfg)
    return torch.cat([dist, cov, cov * obs[..., :k]], dim=-1)


def global_feature_dim(cfg: EnvConfig) -> int:
    return 2 * cfg.num_uavs * cfg.num_devices + 3 * cfg.num_devices


def local_feature_dim(cfg: EnvConfig) -> int:
    return 3 * cfg.num_devices


class WithMoveFeatures(nn.Module):
    """``Q(x, a) = mlp(x, a, φ(x, a))``: wraps a critic MLP with move features ``φ``.

    Args:
        mlp: an ``MLP``/``MultiAgentMLP`` whose input size includes ``φ``'s.
        kind: ``"global"`` (x = state, a = joint action) or ``"local"`` (x = a UAV's
            observation, a = its action).
    """

    def __init__(self, mlp: nn.Module, cfg: EnvConfig, kind: str) -> None:
        super().__init__()
        if kind not in ("global", "local"):
            raise ValueError(f"kind must be global or local, got {kind!r}")
        self.mlp = mlp
        self.cfg = cfg
        self.kind = kind

    def forward(self, x: Tensor, action: Tensor) -> Tensor:
        fn = global_move_features if self.kind == "global" else local_move_features
        feats = fn(self.cfg, x, action)
        return self.mlp(torch.cat([x, action, feats], dim=-1))

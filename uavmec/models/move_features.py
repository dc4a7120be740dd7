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

``critic_afterstate=true`` goes one step further (afterstates, Sutton & Barto
§6.8): the critic's input is the state *after* the deterministic part of the
move — the UAV positions and velocities (global state) or the device offsets,
hop-1 rates, coverage flags, own position and velocity (a UAV's observation) are
replaced by their values at p' — and the move entries of the action are zeroed,
so ``Q(s, a) = W(s'(s, a_move), a_rest)``. The value of positions is then learned
across all visited states (where it varies a lot) rather than from the small
one-step effect of a move, and ``∂Q/∂a_move = ∂W/∂p'·∂p'/∂a_move``.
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


def soft_coverage(dist: Tensor, cfg: EnvConfig, width_m: float | None = None) -> Tensor:
    """σ((r_max − W·d) / w) for distances ``d`` in area units; ``w`` = 2D by default (m)."""
    width = 2.0 * cfg.max_step_m if width_m is None else width_m
    return torch.sigmoid((cfg.coverage_radius_m - cfg.area_m * dist) / width)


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


def _zero_moves(action: Tensor, n_uavs: int, action_dim: int) -> Tensor:
    """``action`` with the two move entries of each of the first ``n_uavs`` blocks zeroed."""
    mask = torch.ones(action.shape[-1], dtype=action.dtype, device=action.device)
    for m in range(n_uavs):
        mask[m * action_dim:m * action_dim + 2] = 0.0
    return action * mask


def global_afterstate(cfg: EnvConfig, state: Tensor, joint_action: Tensor) -> tuple[Tensor, Tensor]:
    """``(state at p', joint action without moves)``: UAV positions and velocities replaced."""
    m, k = cfg.num_uavs, cfg.num_devices
    _, uav = state_positions(cfg, state)
    move = joint_action[..., :m * cfg.uav_action_dim].unflatten(-1, (m, cfg.uav_action_dim))
    step = step_of(move[..., :2], cfg)
    nxt = (uav + step).clamp(0.0, 1.0)
    vel = step / (cfg.max_step_m / cfg.area_m)            # displacement / D, as in the state
    start = 9 * k + m * k
    after = torch.cat([state[..., :start], nxt.flatten(-2), vel.flatten(-2),
                       state[..., start + 4 * m:]], dim=-1)
    return after, _zero_moves(joint_action, m, cfg.uav_action_dim)


def hop1_rate_fraction(cfg: EnvConfig, dist: Tensor) -> Tensor:
    """R(d)/R(0): the hop-1 rate at horizontal distance ``d`` (area units) over the best rate."""
    snr0 = cfg.device_power_w * cfg.beta0 / cfg.noise_w
    h2 = cfg.uav_altitude_m ** 2
    rate = torch.log2(1.0 + snr0 / (h2 + (cfg.area_m * dist) ** 2))
    return rate / torch.log2(torch.tensor(1.0 + snr0 / h2, dtype=dist.dtype, device=dist.device))


def local_afterstate(cfg: EnvConfig, obs: Tensor, action: Tensor) -> tuple[Tensor, Tensor]:
    """``(observation at p', action without move)`` for UAV observations ``[*, O_U]``."""
    k = cfg.num_devices
    step = step_of(action[..., :2], cfg)
    rel = obs[..., 2 * k:4 * k].unflatten(-1, (k, 2)) - step.unsqueeze(-2)
    dist = torch.linalg.vector_norm(rel, dim=-1)
    covered = soft_coverage(dist, cfg)
    pos = obs[..., 8 * k:8 * k + 2] + step
    vel = step / (cfg.max_step_m / cfg.area_m)
    after = torch.cat([obs[..., :k], hop1_rate_fraction(cfg, dist), rel.flatten(-2),
                       obs[..., 4 * k:7 * k], covered, pos, vel, obs[..., 8 * k + 4:]], dim=-1)
    return after, _zero_moves(action, 1, cfg.uav_action_dim)


def global_feature_dim(cfg: EnvConfig) -> int:
    return 2 * cfg.num_uavs * cfg.num_devices + 3 * cfg.num_devices


def local_feature_dim(cfg: EnvConfig) -> int:
    return 3 * cfg.num_devices


class WithMoveFeatures(nn.Module):
    """``Q(x, a) = mlp(x, a, φ(x, a))``: wraps a critic MLP with move features ``φ``.

    Args:
        mlp: an ``MLP``/``StackedMLP`` whose input size includes ``φ``'s.
        kind: ``"global"`` (x = state, a = joint action) or ``"local"`` (x = a UAV's
            observation, a = its action).
    """

    def __init__(self, mlp: nn.Module, cfg: EnvConfig, kind: str, *, features: bool = True,
                 afterstate: bool = False) -> None:
        super().__init__()
        if kind not in ("global", "local"):
            raise ValueError(f"kind must be global or local, got {kind!r}")
        self.mlp = mlp
        self.cfg = cfg
        self.kind = kind
        self.features = features
        self.afterstate = afterstate

    def forward(self, x: Tensor, action: Tensor) -> Tensor:
        parts = []
        if self.features:
            fn = global_move_features if self.kind == "global" else local_move_features
            parts.append(fn(self.cfg, x, action))
        if self.afterstate:
            fn = global_afterstate if self.kind == "global" else local_afterstate
            x, action = fn(self.cfg, x, action)
        return self.mlp(torch.cat([x, action, *parts], dim=-1))

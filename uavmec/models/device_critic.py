"""Critics decomposed over devices (SPEC §10b, a structured-critic option).

The rewards are means over devices (BS: −(1/a)·mean_k A^B_k; UAV ``team``:
−(1/a)·mean_k A^U_k; UAV ``voronoi``: the mean over the UAV's cell), so a value
is a (weighted) mean of per-device values. ``critic_arch=device`` builds critics
of the form

    Q(s, a) = Σ_k w_k·q(x_k(s, a)) / Σ_k w_k + g(c(s, a)),

one small MLP ``q`` shared by all K devices (K times the data per weight, and
permutation-equivariant in k), applied to each device's own features ``x_k``:
its ages, the distance to the nearest UAV and a soft "covered by any UAV" (10 m
wide), its stage and remaining work, owner, the distance and soft coverage of
every UAV **after this slot's move** (p' = p + D·move, differentiable, see
:mod:`uavmec.models.move_features`), every UAV's score for it (raw and centred),
and the actions of its owner (CPU, power, mean hop-2 weight, BS CPU weight and
mean subcarrier score); plus a context shared by all devices. ``g`` sees the
context, the UAVs' distance to their nearest other UAV after the move
(collisions) and the hop-2/backlog block of the state. Weights ``w_k`` are 1
(BS and ``team`` rewards), or UAV i's soft Voronoi membership after the move
(``voronoi``).

``critic_arch=device_select`` adds, per device, what the hop-1 matching will make
of the scores (the "realised selection" of SPEC §10b, softened): with
``p_{m,k} = softmax_m(score_{m,k}/T + log cov_{m,k})`` the probability that UAV m
takes device k (T = :data:`SELECT_TEMPERATURE` action units; only UAVs in range
after the move count), the expected distance of the taking UAV, the probability
that it is the device's nearest UAV, and the expected number of stage-0 devices
the taking UAV is given (its hop-1 load). Under equal scores the matching gives a
device to the lowest-index UAV in range (SPEC §4); these features let the critic
value *which* UAV takes a device, and pass that value's gradient to the scores.

Each agent's critic has its own parameters (:class:`~uavmec.models.actors.PerAgentLinear`
over the agent rows), as MADDPG requires; FRL's global critic is one row.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from uavmec.env.config import EnvConfig
from uavmec.env.observations import state_positions
from uavmec.models.actors import PerAgentLinear
from uavmec.models.move_features import hop1_rate_fraction, soft_coverage, step_of


SELECT_TEMPERATURE = 0.1
"""Temperature (action units) of the soft hop-1 selection of ``critic_arch=device_select``."""

COVER_WIDTH_M = 10.0
"""Width (m) of the soft "covered by any UAV" feature: its gradient reaches ≈ 3 widths."""


def _per_agent_mlp(n_agents: int, n_in: int, hidden: tuple[int, ...],
                   activation: type[nn.Module], device) -> nn.Sequential:
    layers: list[nn.Module] = []
    for h in hidden:
        layers += [PerAgentLinear(n_agents, n_in, h, device=device), activation()]
        n_in = h
    layers.append(PerAgentLinear(n_agents, n_in, 1, device=device))
    return nn.Sequential(*layers)


def soft_selection(score: Tensor, cov: Tensor, dist: Tensor, stage0: Tensor) -> Tensor:
    """``[*, K, 3]``: expected distance of the UAV that takes each device, the probability it
    is the device's nearest UAV, and its expected stage-0 load (devices), under
    ``p_{m,k} = softmax_m(score/T + log cov)`` (module docstring). Inputs ``[*, M, K]`` and
    ``stage0 [*, K]`` (1 = the device's task is in upload)."""
    logits = score / SELECT_TEMPERATURE + torch.log(cov.clamp_min(1e-30))   # out of range: ≈ −69
    p = torch.softmax(logits, dim=-2)                                      # [*, M, K]
    nearest = (dist <= dist.amin(-2, keepdim=True)).to(p.dtype)
    load = (p * stage0.unsqueeze(-2)).sum(-1, keepdim=True)               # [*, M, 1]
    return torch.stack([(p * dist).sum(-2), (p * nearest).sum(-2), (p * load).sum(-2)], dim=-1)


def device_features(cfg: EnvConfig, state: Tensor, joint: Tensor, *, select: bool = False
                    ) -> tuple[Tensor, Tensor, Tensor]:
    """``(x [*, K, F], context [*, C], dist [*, M, K])`` of a global state and joint action;
    ``select``: also the soft hop-1 selection features (:func:`soft_selection`)."""
    m, k, l_ = cfg.num_uavs, cfg.num_devices, cfg.hop2_subcarriers
    a_u = cfg.uav_action_dim
    aoi_u, aoi_b = state[..., :k], state[..., k:2 * k]
    stage = state[..., 4 * k:8 * k].unflatten(-1, (4, k))                  # [*, 4, K]
    frac = state[..., 8 * k:9 * k]
    owner = state[..., 9 * k:9 * k + m * k].unflatten(-1, (m, k))          # [*, M, K]
    dev, uav = state_positions(cfg, state)
    uav_a = joint[..., :m * a_u].unflatten(-1, (m, a_u))                   # [*, M, A_U]
    bs_a = joint[..., m * a_u:]
    nxt = (uav + step_of(uav_a[..., :2], cfg)).clamp(0.0, 1.0)
    dist = torch.linalg.vector_norm(nxt.unsqueeze(-2) - dev.unsqueeze(-3), dim=-1)   # [*, M, K]
    cov = soft_coverage(dist, cfg)
    # how far the device is from being covered: nearest UAV, and a wide soft "covered by any"
    near = dist.amin(-2)                                                   # [*, K]
    any_cov = 1.0 - torch.prod(1.0 - soft_coverage(dist, cfg, width_m=COVER_WIDTH_M), dim=-2)
    score = uav_a[..., 2:2 + k]                                            # [*, M, K]
    centred = score - score.mean(-1, keepdim=True)
    power = uav_a[..., 2 + k]
    weight = uav_a[..., 3 + k:3 + k + l_].mean(-1)
    cpu = uav_a[..., 3 + k + l_]
    bs_sub = bs_a[..., :m * l_].unflatten(-1, (m, l_)).mean(-1)
    bs_cpu = bs_a[..., m * l_:m * l_ + m]
    per_uav = torch.stack([cpu, power, weight, bs_cpu, bs_sub], dim=-1)    # [*, M, 5]
    owned = torch.einsum("...mk,...mf->...kf", owner, per_uav)             # [*, K, 5]
    t_frac = state[..., -1:]
    ctx = torch.cat([aoi_u.mean(-1, keepdim=True), aoi_b.mean(-1, keepdim=True), t_frac,
                     stage.mean(-1)], dim=-1)                              # [*, 7]
    x = torch.cat([aoi_u.unsqueeze(-1), aoi_b.unsqueeze(-1), near.unsqueeze(-1),
                   any_cov.unsqueeze(-1), stage.transpose(-1, -2),
                   frac.unsqueeze(-1), owner.transpose(-1, -2), dist.transpose(-1, -2),
                   cov.transpose(-1, -2), score.transpose(-1, -2), centred.transpose(-1, -2),
                   owned, ctx.unsqueeze(-2).expand(*ctx.shape[:-1], k, ctx.shape[-1])], dim=-1)
    if select:
        x = torch.cat([x, soft_selection(score, cov, dist, stage[..., 0, :])], dim=-1)
    # context of the global term: UAV spacing after the move and the hop-2/backlog block
    pair = torch.linalg.vector_norm(nxt.unsqueeze(-2) - nxt.unsqueeze(-3), dim=-1)
    pair = pair + torch.eye(m, dtype=pair.dtype, device=pair.device) * 10.0
    tail = state[..., -(2 * m * l_ + 3 * m + 1):]
    g_in = torch.cat([ctx, pair.amin(-1), tail], dim=-1)
    return x, g_in, dist


def device_feature_dims(cfg: EnvConfig, *, select: bool = False) -> tuple[int, int]:
    """``(F, C)``: per-device feature size and the global term's input size."""
    m, l_ = cfg.num_uavs, cfg.hop2_subcarriers
    return 21 + 5 * m + 3 * int(select), 7 + m + 2 * m * l_ + 3 * m + 1


class DeviceCritic(nn.Module):
    """``Q(s, a)`` for ``n_agents`` rows, decomposed over devices (module docstring).

    Inputs ``state [*, n, S]``, ``joint [*, n, A_all]`` -> ``[*, n, 1]``; with
    ``rows=False`` (FRL's global critic) ``[*, S]``, ``[*, A_all]`` -> ``[*, 1]``.

    Args:
        weighting: ``"mean"`` (BS / team rewards) or ``"voronoi"`` (row i = UAV i's
            cell, soft nearest-UAV membership after the move, temperature D).
    """

    def __init__(self, cfg: EnvConfig, *, n_agents: int, hidden: tuple[int, ...],
                 activation: type[nn.Module], weighting: str = "mean", rows: bool = True,
                 select: bool = False, device=None) -> None:
        super().__init__()
        if weighting not in ("mean", "voronoi"):
            raise ValueError(f"weighting must be mean or voronoi, got {weighting!r}")
        self.cfg = cfg
        self.rows = rows
        self.weighting = weighting
        self.select = select
        f, c = device_feature_dims(cfg, select=select)
        self.q = _per_agent_mlp(n_agents, f, hidden, activation, device)
        self.g = _per_agent_mlp(n_agents, c, hidden[-1:], activation, device)

    def forward(self, state: Tensor, joint: Tensor) -> Tensor:
        if not self.rows:
            state, joint = state.unsqueeze(-2), joint.unsqueeze(-2)
        x, g_in, dist = device_features(self.cfg, state, joint, select=self.select)
        q = self.q(x).squeeze(-1)                                  # [*, n, K]
        if self.weighting == "voronoi":
            scale = self.cfg.max_step_m / self.cfg.area_m
            member = torch.softmax(-dist / scale, dim=-2)          # [*, n, M, K]
            n = q.shape[-2]
            w = torch.diagonal(member[..., :n, :], dim1=-3, dim2=-2).transpose(-1, -2)
            value = (w * q).sum(-1) + q.mean(-1) * 1e-3
            value = value / (w.sum(-1) + 1e-3)
        else:
            value = q.mean(-1)
        out = value.unsqueeze(-1) + self.g(g_in.unsqueeze(-2)).squeeze(-2)
        return out.squeeze(-2) if not self.rows else out


class LocalDeviceCritic(nn.Module):
    """FRL's UAV local critic ``Q_m(o_m, a_m)`` decomposed over the devices of o_m.

    Per device: the 8 observation entries with the offset, hop-1 rate and coverage
    taken after the move, the distance after the move, the UAV's score for it (raw
    and centred) and its CPU, power and mean weight; mean over devices plus a
    global term on the UAV's own entries. ``[*, M, O_U]``, ``[*, M, A_U]`` -> ``[*, M, 1]``.
    """

    def __init__(self, cfg: EnvConfig, *, hidden: tuple[int, ...],
                 activation: type[nn.Module], device=None) -> None:
        super().__init__()
        self.cfg = cfg
        m = cfg.num_uavs
        self.own = cfg.uav_obs_dim - 8 * cfg.num_devices
        self.q = _per_agent_mlp(m, 8 + 1 + 2 + 3 + 1 + self.own, hidden, activation, device)
        self.g = _per_agent_mlp(m, self.own + 5, hidden[-1:], activation, device)

    def forward(self, obs: Tensor, action: Tensor) -> Tensor:
        c, k, l_ = self.cfg, self.cfg.num_devices, self.cfg.hop2_subcarriers
        step = step_of(action[..., :2], c)
        rel = obs[..., 2 * k:4 * k].unflatten(-1, (k, 2)) - step.unsqueeze(-2)   # [*, M, K, 2]
        dist = torch.linalg.vector_norm(rel, dim=-1)
        score = action[..., 2:2 + k]
        acts = torch.stack([action[..., 2 + k], action[..., 3 + k:3 + k + l_].mean(-1),
                            action[..., 3 + k + l_]], dim=-1)                    # [*, M, 3]
        own = obs[..., 8 * k:]
        per = torch.stack([obs[..., :k], hop1_rate_fraction(c, dist), rel[..., 0], rel[..., 1],
                           obs[..., 4 * k:5 * k], obs[..., 5 * k:6 * k], obs[..., 6 * k:7 * k],
                           soft_coverage(dist, c), dist, score,
                           score - score.mean(-1, keepdim=True)], dim=-1)        # [*, M, K, 11]
        ctx = torch.cat([acts, obs[..., :k].mean(-1, keepdim=True), own], dim=-1)
        x = torch.cat([per, ctx.unsqueeze(-2).expand(*per.shape[:-1], ctx.shape[-1])], dim=-1)
        q = self.q(x).squeeze(-1).mean(-1, keepdim=True)                         # [*, M, 1]
        nonmove = torch.cat([own, acts, step * (c.area_m / c.max_step_m)], dim=-1)
        return q + self.g(nonmove.unsqueeze(-2)).squeeze(-2)

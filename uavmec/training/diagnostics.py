"""Training diagnostics: action saturation and critic quality on an evaluation rollout.

Pure functions, no logging and no state; the training loop calls them on the
rollout that :func:`~uavmec.training.evaluation.evaluate_policy` returns with
``return_rollout=True``.

* :func:`action_stats` — mean action and the fraction of entries in tanh
  saturation (``|a| > threshold``), per action component (action units, [-1, 1]).
* :func:`discounted_returns` — the return-to-go ``G_t = Σ_{j≥t} γ^{j−t} r_j``
  within the rollout (reward units).
* :func:`critic_quality` — Pearson correlation, bias and RMSE between predicted
  ``Q(s_t, a_t)`` and ``G_t`` (reward units), with :func:`valid_mask` to drop the
  last slots, where the truncated return-to-go misses too much of the tail.
* :func:`q_on_rollout` — ``Q`` of the executed actions from an FRL or MADDPG loss.
* :func:`rollout_diagnostics` — all of the above as one flat ``{name: float}``
  (returns of ``r − r̄`` when the loss centres rewards, :func:`reward_offset`).

Action layouts (SPEC §9): UAV ``[move_x, move_y, score_1..K, power, weight_1..L, cpu]``,
BS ``[s_{1,1}..s_{M,L} (row-major by UAV), u_1..u_M]``.
"""

from __future__ import annotations

import math
from typing import Any

import torch
from tensordict import TensorDictBase
from torch import Tensor

from uavmec.env.config import EnvConfig

__all__ = [
    "action_dim_names",
    "action_stats",
    "discounted_returns",
    "valid_mask",
    "critic_quality",
    "q_on_rollout",
    "reward_offset",
    "rollout_diagnostics",
]


# ----------------------------------------------------------------------------- actions
def action_dim_names(cfg: EnvConfig) -> dict[str, list[str]]:
    """Name of every action component, in layout order (indices are 1-based).

    Returns:
        ``{"uav": ["move_x", "move_y", "score_1", …, "score_K", "power", "weight_1", …,
        "weight_L", "cpu"], "bs": ["sub_1_1", …, "sub_M_L", "cpu_1", …, "cpu_M"]}``;
        the lengths are ``cfg.uav_action_dim`` and ``cfg.bs_action_dim``.
    """
    k, l_, m = cfg.num_devices, cfg.hop2_subcarriers, cfg.num_uavs
    uav = ["move_x", "move_y", *(f"score_{i}" for i in range(1, k + 1)), "power",
           *(f"weight_{i}" for i in range(1, l_ + 1)), "cpu"]
    bs = [*(f"sub_{i}_{j}" for i in range(1, m + 1) for j in range(1, l_ + 1)),
          *(f"cpu_{i}" for i in range(1, m + 1))]
    return {"uav": uav, "bs": bs}


def _action_groups(cfg: EnvConfig) -> dict[str, dict[str, slice]]:
    """Aggregated components: ``group -> {entry name -> slice of the last dim}``."""
    k, l_, m = cfg.num_devices, cfg.hop2_subcarriers, cfg.num_uavs
    return {
        "uav": {"move_x": slice(0, 1), "move_y": slice(1, 2), "score": slice(2, 2 + k),
                "power": slice(2 + k, 3 + k), "weight": slice(3 + k, 3 + k + l_),
                "cpu": slice(3 + k + l_, 4 + k + l_)},
        "bs": {"bs_sub": slice(0, m * l_), "bs_cpu": slice(m * l_, m * l_ + m)},
    }


def action_stats(uav_action: Tensor, bs_action: Tensor, cfg: EnvConfig, *,
                 threshold: float = 0.99) -> dict[str, float]:
    """Mean and saturated fraction of each action component (action units, [-1, 1]).

    Statistics pool all leading dims and agents. The K device scores are one entry
    ``score``, the L power weights ``weight``; the BS subcarrier scores ``bs_sub``
    and its CPU weights ``bs_cpu``.

    Args:
        uav_action: ``[..., M, A_U]``.
        bs_action: ``[..., 1, A_B]``.
        cfg: the scenario (sizes of the layouts).
        threshold: an entry is saturated when ``|a| > threshold``.

    Returns:
        ``action/<group>/<entry>/mean`` and ``action/<group>/<entry>/saturated`` for
        the UAV entries ``move_x, move_y, score, power, weight, cpu`` and the BS
        entries ``bs_sub, bs_cpu``, plus ``action/uav/saturated`` and
        ``action/bs/saturated`` over every component of the group.
    """
    actions = {"uav": uav_action, "bs": bs_action}
    dims = {"uav": cfg.uav_action_dim, "bs": cfg.bs_action_dim}
    out: dict[str, float] = {}
    for group, entries in _action_groups(cfg).items():
        a = actions[group].detach()
        if a.shape[-1] != dims[group]:
            raise ValueError(f"{group} action has {a.shape[-1]} components, expected "
                             f"{dims[group]} for this config")
        a = a.reshape(-1, a.shape[-1]).float()
        sat = a.abs() > threshold
        for name, sl in entries.items():
            out[f"action/{group}/{name}/mean"] = a[:, sl].mean().item()
            out[f"action/{group}/{name}/saturated"] = sat[:, sl].float().mean().item()
        out[f"action/{group}/saturated"] = sat.float().mean().item()
    return out


# ----------------------------------------------------------------------------- returns
def discounted_returns(reward: Tensor, gamma: float, *, done: Tensor | None = None) -> Tensor:
    """Return-to-go ``G_t = Σ_{t≤j<T} γ^{j−t} r_j`` within the rollout (reward units).

    Args:
        reward: ``[E, T, n, 1]`` or ``[E, T, 1]`` (time on dim 1).
        gamma: discount per slot.
        done: optional flags shaped like ``reward`` (the ``("next", …, "done")`` of
            each step); where ``done_t`` is set the sum stops after ``r_t``, so a
            rollout that crosses an auto-reset does not mix episodes.

    Returns:
        ``G``, shaped like ``reward``. The rollout end is treated as the episode end
        (no bootstrap); see :func:`critic_quality` for what that implies.
    """
    if reward.ndim < 2:
        raise ValueError(f"reward must have a time dim at dim 1, got shape {tuple(reward.shape)}")
    reward = reward.detach()
    keep = None
    if done is not None:
        keep = (~done.detach().bool().reshape(reward.shape)).to(reward.dtype)
    out = torch.empty_like(reward)
    running = torch.zeros_like(reward[:, 0])
    for t in range(reward.shape[1] - 1, -1, -1):
        nxt = running if keep is None else running * keep[:, t]
        running = reward[:, t] + gamma * nxt
        out[:, t] = running
    return out


def valid_mask(T: int, gamma: float) -> Tensor:
    """``[T]`` bool, True for ``t < T − H`` with ``H = min(T // 2, ceil(3 / (1 − γ)))``.

    Beyond ``T − H`` the truncated return-to-go misses more than ``γ^H ≈ e^{-3}``
    (about 5 %) of the discounted weight; ``γ = 1`` gives ``H = T // 2``.
    """
    # round first: 3 / (1 − 0.9) is 30.000000000000004 in floating point
    h = T // 2 if gamma >= 1.0 else min(T // 2, math.ceil(round(3.0 / (1.0 - gamma), 9)))
    return torch.arange(T) < T - h


def critic_quality(q_pred: Tensor, returns: Tensor, *,
                   valid: Tensor | None = None) -> dict[str, float]:
    """How well ``Q(s_t, a_t)`` tracks the observed return-to-go ``G_t`` (reward units).

    ``corr`` is the Pearson correlation, ``bias`` is ``mean(q − G)`` and ``rmse`` is
    ``sqrt(mean((q − G)²))``, over all (selected) entries. ``corr`` is NaN when
    either side is constant; all three are NaN when nothing is selected.

    With a truncated episode the return-to-go stops at T while the critic
    (trained with bootstrapping through truncation) estimates the
    infinite-horizon value, so ``G_t`` misses the tail ``Σ_{j≥T} γ^{j−t} r_j``
    and is biased near the end (with the negative AoI rewards, ``G`` is
    too high there). Pass ``valid = valid_mask(T, gamma)`` to use only the first
    ``T − H`` slots.

    Args:
        q_pred: predictions, e.g. ``[E, T, n, 1]``.
        returns: ``G``, same shape.
        valid: bool mask broadcastable to ``q_pred``, or a ``[T]`` time mask
            (applied along dim 1 when ``q_pred`` has more than one dim).
    """
    q = q_pred.detach().float()
    g = returns.detach().float().reshape(q.shape)
    if valid is not None:
        valid = valid.to(q.device).bool()
        if valid.ndim == 1 and q.ndim > 1 and valid.shape[0] == q.shape[1]:
            valid = valid.reshape(1, -1, *([1] * (q.ndim - 2)))
        valid = valid.expand(q.shape)
        q, g = q[valid], g[valid]
    q, g = q.reshape(-1), g.reshape(-1)
    if q.numel() == 0:
        nan = float("nan")
        return {"corr": nan, "bias": nan, "rmse": nan}
    diff = q - g
    qc, gc = q - q.mean(), g - g.mean()
    denom = (qc.pow(2).sum() * gc.pow(2).sum()).sqrt()
    corr = (qc * gc).sum() / denom if denom > 0 else torch.tensor(float("nan"))
    return {"corr": float(corr), "bias": diff.mean().item(),
            "rmse": diff.pow(2).mean().sqrt().item()}


# ----------------------------------------------------------------------------- critics
@torch.no_grad()
def q_on_rollout(loss: Any, td: TensorDictBase) -> dict[str, Tensor]:
    """Predicted ``Q`` of the executed actions along a rollout (reward units).

    Args:
        loss: an :class:`~uavmec.objectives.frl.FRLLoss` or
            :class:`~uavmec.objectives.maddpg.MADDPGLoss` (online critic params).
        td: a rollout ``[E, T]`` with root ``state``, ``("uav","observation")``,
            ``("uav","action")``, ``("bs","action")``.

    Returns:
        ``"bs"``: ``[E, T, 1, 1]`` (shaped like ``("next","bs","reward")``) — FRL: the
        first global critic ``Q^g_1(s, a_all)``; MADDPG: the BS central critic.
        ``"uav"``: ``[E, T, M, 1]`` — FRL: the local critics ``Q_m(o_m, a_m)``
        (absent when FRL runs without local critics); MADDPG: the UAV central
        critics ``Q_m(s, a_all)``.
    """
    from uavmec.objectives.common import flat_joint_action
    from uavmec.objectives.frl import FRLLoss
    from uavmec.objectives.maddpg import MADDPGLoss

    lead = tuple(td.batch_size)
    state = td.get("state").reshape(-1, td.get("state").shape[-1])
    uav_a, bs_a = td.get(("uav", "action")), td.get(("bs", "action"))
    m = uav_a.shape[-2]
    uav_flat = uav_a.reshape(-1, *uav_a.shape[-2:])
    joint = flat_joint_action(uav_flat, bs_a.reshape(-1, *bs_a.shape[-2:]))   # [N, A_all]
    out: dict[str, Tensor] = {}
    if isinstance(loss, FRLLoss):
        q_bs = loss.global_q(loss.global_critic_params[0], state, joint)          # [N, 1]
        out["bs"] = q_bs.reshape(*lead, 1, 1)
        if loss.use_local_critics:
            obs = td.get(("uav", "observation"))
            q_uav = loss.local_q("uav", loss.uav_local_critic_params,
                                 obs.reshape(-1, *obs.shape[-2:]), uav_flat)      # [N, M, 1]
            out["uav"] = q_uav.reshape(*lead, m, 1)
    elif isinstance(loss, MADDPGLoss):
        q_bs = loss.central_q("bs", loss.bs_critic_params, state, joint.unsqueeze(-2))
        out["bs"] = q_bs.reshape(*lead, 1, 1)
        rows = joint.unsqueeze(-2).expand(joint.shape[0], m, joint.shape[-1])
        q_uav = loss.central_q("uav", loss.uav_critic_params, state, rows)        # [N, M, 1]
        out["uav"] = q_uav.reshape(*lead, m, 1)
    else:
        raise TypeError(f"expected an FRLLoss or MADDPGLoss, got {type(loss).__name__}")
    return out


def reward_offset(loss: Any, group: str) -> float:
    """The running mean reward r̄ that ``loss`` subtracts with reward centring, else 0.

    With centring on, the critics fit ``Σ γ^j (r_j − r̄)``, which is the raw value
    shifted by ``−r̄/(1 − γ)``; returns of ``r − r̄`` are what they should match.
    0 when the loss has no centring, it is off, or r̄ is not yet set (NaN).
    """
    if not getattr(loss, "reward_centering", False):
        return 0.0
    buf = getattr(loss, f"reward_mean_{group}", None)
    if buf is None or not bool(torch.isfinite(buf)):
        return 0.0
    return float(buf)


def rollout_diagnostics(loss: Any, td: TensorDictBase, cfg: EnvConfig,
                        gamma: float | None = None) -> dict[str, float]:
    """Action statistics and critic quality on one rollout ``[E, T]``, as flat floats.

    Keys: those of :func:`action_stats` (on the root actions), then
    ``critic/<g>/corr``, ``critic/<g>/bias``, ``critic/<g>/rmse`` for ``g = bs`` and,
    when :func:`q_on_rollout` gives it, ``g = uav``: predicted ``Q`` against the
    return-to-go of that group's reward, over the first ``T − H`` slots
    (:func:`valid_mask`). With reward centring the returns are of ``r − r̄``
    (:func:`reward_offset`), the quantity the critics fit.

    Args:
        loss: FRL or MADDPG loss module.
        td: rollout from ``env.rollout`` (e.g. ``evaluate_policy(..., return_rollout=True)``).
        cfg: the scenario.
        gamma: discount of the returns; ``None`` uses ``loss.gamma``.
    """
    if td.batch_dims != 2:
        raise ValueError(f"expected a rollout with batch dims [E, T], got {tuple(td.batch_size)}")
    gamma = float(loss.gamma if gamma is None else gamma)
    out = action_stats(td.get(("uav", "action")), td.get(("bs", "action")), cfg)
    q = q_on_rollout(loss, td)
    mask = valid_mask(td.batch_size[1], gamma)
    for group, q_pred in q.items():
        reward = td.get(("next", group, "reward")) - reward_offset(loss, group)
        done = td.get(("next", group, "done"), None)
        g = discounted_returns(reward, gamma, done=done)
        for name, value in critic_quality(q_pred, g, valid=mask).items():
            out[f"critic/{group}/{name}"] = value
    return out

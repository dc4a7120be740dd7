"""Deterministic evaluation of any policy on one batched environment.

Each of the ``episodes`` environments of the batch plays one full episode
(T slots) from its own reset; metrics are time averages over the T reported
AoI values (A(1) … A(T)) and devices, then means over episodes (SPEC §8).
"""

from __future__ import annotations

from typing import Any

import torch
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from uavmec.env.config import EnvConfig


@torch.no_grad()
def evaluate_policy(policy: TensorDictModuleBase, cfg: EnvConfig, *, episodes: int, seed: int,
                    device: str = "cpu", keep_trajectory: bool = False,
                    return_rollout: bool = False, prior: str = "none") -> dict[str, Any]:
    """Run ``episodes`` episodes in one batched env seeded with ``seed``.

    ``prior``: the heuristic a residual policy reads (``("uav","prior_action")``,
    :mod:`uavmec.policies.prior`); ``"none"`` for every other policy.

    Returns:
        ``aoi_uav``, ``aoi_bs`` (slots), ``per_device_aoi_uav``/``_bs`` (slots),
        ``delivered_per_episode``, ``reward_uav``/``reward_bs`` (episode return per
        agent, averaged), ``episodes``, and, if asked, the UAV trajectory of episode 0.
        With ``return_rollout=True`` also ``"rollout"``: the rollout TensorDict
        ``[episodes, T]`` (e.g. for :func:`uavmec.training.diagnostics.rollout_diagnostics`).
        It is not JSON-serialisable: callers must ``pop("rollout")`` before writing
        the result to a metrics file.
    """
    from uavmec.env.two_hop import TwoHopAoIEnv

    if episodes < 1:
        raise ValueError(f"`eval.episodes` must be ≥ 1, got {episodes}")
    from uavmec.policies.prior import with_prior

    env = with_prior(TwoHopAoIEnv(cfg, batch_size=(episodes,), seed=seed, device=device), prior)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        td = env.rollout(cfg.episode_slots, policy, break_when_any_done=False)
    nxt = td["next"]
    aoi_u, aoi_b = nxt["info", "aoi_uav"], nxt["info", "aoi_bs"]  # [E, T, K]
    out: dict[str, Any] = {
        "aoi_uav": aoi_u.mean().item(),
        "aoi_bs": aoi_b.mean().item(),
        "aoi_uav_per_episode": aoi_u.mean((1, 2)).tolist(),
        "aoi_bs_per_episode": aoi_b.mean((1, 2)).tolist(),
        "per_device_aoi_uav": aoi_u.mean((0, 1)).tolist(),
        "per_device_aoi_bs": aoi_b.mean((0, 1)).tolist(),
        "delivered_per_episode": nxt["info", "delivered"].sum((1, 2)).float().mean().item(),
        "reward_uav": nxt["uav", "reward"].sum(1).mean().item(),
        "reward_bs": nxt["bs", "reward"].sum(1).mean().item(),
        "collisions_per_episode": nxt["info", "collisions"].sum((1, 2)).float().mean().item(),
        "episodes": episodes,
    }
    if keep_trajectory:
        start = td["info", "uav_pos"][0, :1]
        out["trajectory"] = {
            "uav_xy": torch.cat([start, nxt["info", "uav_pos"][0]], 0).tolist(),
            "devices": td["info", "dev_pos"][0, 0].tolist(),
            "bs": list(env.bs_xy),
            "coverage_radius_m": cfg.coverage_radius_m,
            "area_m": cfg.area_m,
        }
    if return_rollout:
        out["rollout"] = td
    return out

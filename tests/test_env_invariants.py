"""SPEC §1–§8 constraints checked on every step of long batched rollouts."""

from __future__ import annotations

import pytest
import torch

from uavmec import make_env
from uavmec.physics import horizontal_distance
from uavmec.policies import make_heuristic

SCENARIOS = [
    ("noma", {}),
    ("ofdma", {"noma_users": 1}),
    ("relay_only", {"uav_compute": False}),
    ("crowded", {"num_devices": 24, "hop1_subcarriers": 2, "hop2_subcarriers": 1,
                 "coverage_radius_m": 40.0, "max_step_m": 6.0, "min_separation_m": 30.0}),
]


def _rollout(overrides, policy, batch=16):
    env = make_env(batch_size=(batch,), seed=7, **overrides)
    pol = make_heuristic(policy, env.cfg, seed=3)
    start = env.reset()
    td = env.rollout(100, pol, tensordict=start, auto_reset=False)
    return env, start, td


@pytest.mark.parametrize("policy", ["random", "greedy"])
@pytest.mark.parametrize("name, overrides", SCENARIOS, ids=[s[0] for s in SCENARIOS])
def test_invariants_every_step(name, overrides, policy):
    env, start, td = _rollout(overrides, policy)
    c = env.cfg
    nxt = td["next"]
    info, prev = nxt["info"], td["info"]
    aoi_u, aoi_b = info["aoi_uav"], info["aoi_bs"]
    steps = torch.arange(1, 101, dtype=torch.float32).view(1, 100, 1)
    # AoI: A^U ≤ A^B, ages are ≥ 1, grow by one unless refreshed, and never exceed t+1
    assert (aoi_u <= aoi_b).all()
    assert (aoi_u >= 1).all() and (aoi_b <= steps).all()
    prev_b = torch.cat([torch.zeros_like(aoi_b[:, :1]), aoi_b[:, :-1]], 1)
    prev_u = torch.cat([torch.zeros_like(aoi_u[:, :1]), aoi_u[:, :-1]], 1)
    delivered = info["delivered"]
    assert torch.equal(aoi_b[~delivered], prev_b[~delivered] + 1)
    assert (aoi_b[delivered] <= prev_b[delivered] + 1).all()
    assert (aoi_u <= prev_u + 1).all()
    # a delivered task spent at least S slots in the system
    s_min = 4 if c.uav_compute else 3
    assert (aoi_b[delivered] >= s_min).all()
    # hop 1: ≤ F uploads per slot, one UAV per device, only stage-0 covered devices served
    hop1 = info["hop1_uav"]
    served = hop1 >= 0
    assert (served.sum(-1) <= c.hop1_subcarriers).all()
    assert (prev["stage"][served] == 0).all()
    pos = info["uav_pos"]
    dist = horizontal_distance(pos, info["dev_pos"])  # [B, T, M, K]
    d_served = torch.gather(dist, -2, hop1.clamp_min(0).unsqueeze(-2)).squeeze(-2)
    assert (d_served[served] <= c.coverage_radius_m + 1e-3).all()
    # the lock: a device partly uploaded to UAV m is only served by m
    locked = (prev["owner"] >= 0) & (prev["stage"] == 0) & served
    assert torch.equal(hop1[locked], prev["owner"][locked])
    # hop 2: ≤ noma_users UAVs per subcarrier, only holders of stage-2 tasks, power ≤ P_max
    alloc = info["hop2_alloc"]
    assert (alloc.sum(-2) <= c.noma_users).all()
    holders = prev["hop2_backlog_bits"] > 0
    assert not (alloc.any(-1) & ~holders).any()
    power = info["hop2_power_w"]
    assert (power >= 0).all() and (power.sum(-1) <= c.uav_power_w * (1 + 1e-5)).all()
    assert (power[~alloc] == 0).all()
    # geometry: separation ≥ D_min, in the area, moves ≤ D
    m = c.num_uavs
    sep = horizontal_distance(pos, pos) + torch.eye(m) * 1e9
    assert (sep >= c.min_separation_m - 1e-3).all()
    assert (pos >= 0).all() and (pos <= c.area_m).all()
    moved = torch.linalg.vector_norm(pos - prev["uav_pos"], dim=-1)
    assert (moved <= c.max_step_m + 1e-4).all()
    assert (moved[info["collisions"]] == 0).all()
    # stages are valid; relay-only never uses stage 1
    stages = info["stage"]
    assert ((stages >= 0) & (stages <= 3)).all()
    if not c.uav_compute:
        assert not (stages == 1).any()
    # work conservation: backlogs are non-negative
    for key in ("uav_backlog_cycles", "hop2_backlog_bits", "bs_backlog_cycles"):
        assert (info[key] >= -1e-3).all()


def test_rewards_follow_spec_formula():
    env, start, td = _rollout({}, "random", batch=8)
    c = env.cfg
    info = td["next", "info"]
    near = horizontal_distance(info["uav_pos"], info["dev_pos"]).argmin(-2)  # [B, T, K]
    r_uav = td["next", "uav", "reward"].squeeze(-1)
    for m in range(c.num_uavs):
        member = (near == m).float()
        cnt = member.sum(-1)
        own = (member * info["aoi_uav"]).sum(-1) / cnt.clamp_min(1)
        mean = torch.where(cnt > 0, own, info["aoi_uav"].mean(-1))
        want = -mean / c.reward_scale_slots - c.collision_penalty * info["collisions"][..., m]
        assert torch.allclose(r_uav[..., m], want, atol=1e-5)
    want_bs = -info["aoi_bs"].mean(-1) / c.reward_scale_slots
    assert torch.allclose(td["next", "bs", "reward"].reshape(want_bs.shape), want_bs, atol=1e-5)

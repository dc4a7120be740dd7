"""Lower bound of SPEC §11: numbers worked by hand, monotonicity, the sawtooth formula
against brute force, and the finite-horizon caveat."""

from __future__ import annotations

import itertools
import math

import pytest

from uavmec.analysis.lower_bound import (finite_horizon_bound_bs_aoi, finite_schedule_minimum,
                                         lower_bound, lower_bound_bs_aoi, sawtooth_bound,
                                         stage_slots)
from uavmec.env.config import EnvConfig

KB = 8192
R1 = 20e6 * math.log2(1 + 0.1 * 1e-5 / (50.0 ** 2 * 1e-13)) * 1e-3  # = 2e4·log2(4001) bits/slot


def phi(q: float, s: float) -> float:
    return q + s - s * s / (2 * q) - 0.5


# ------------------------------------------------------------------- worked by hand
def test_default_config_by_hand():
    lb = lower_bound(EnvConfig())
    assert math.isclose(R1, 2e4 * math.log2(4001), rel_tol=1e-12)
    assert math.isclose(R1, 239_322.9, rel_tol=1e-6)
    assert [s.name for s in lb.stages] == ["upload", "uav_compute", "forward", "bs_compute"]
    assert [s.slots for s in lb.stages] == [1, 1, 1, 1] and lb.S == 4
    up, uav, fwd, bs = lb.stages
    # hop 1: 4 subcarriers × R1 bits over a mean task of 35 KB
    assert math.isclose(up.tasks_per_slot, 4 * R1 / (35 * KB), rel_tol=1e-12)
    assert math.isclose(up.tasks_per_slot, 3.33877, rel_tol=1e-5)
    # UAV compute: 5 UAVs × 5e6 cycles/slot over 0.5 × 16.5e6 cycles
    assert math.isclose(uav.tasks_per_slot, 25e6 / 8.25e6, rel_tol=1e-12)
    assert math.isinf(fwd.tasks_per_slot) and fwd.slots == 1  # fading on by default
    assert math.isclose(bs.tasks_per_slot, 30e6 / 8.25e6, rel_tol=1e-12)
    assert lb.binding == "uav_compute" and lb.regime == "throughput"
    # q = K/Λ = 15 · 8.25 / 25 = 4.95; bound = 4.95 + 4 − 16/9.9 − 0.5
    assert math.isclose(lb.q, 4.95, rel_tol=1e-12)
    assert math.isclose(lb.bound, 4.95 + 4 - 16 / 9.9 - 0.5, rel_tol=1e-12)
    assert math.isclose(lower_bound_bs_aoi(EnvConfig()), 6.833838, rel_tol=1e-6)


def test_stage_needing_two_slots_by_hand():
    # the smallest task is 40 KB = 327 680 bit > R1 ≈ 239 323 bit: the upload needs 2 slots
    cfg = EnvConfig.from_dict(task_data_kb=[40, 50])
    lb = lower_bound(cfg)
    assert lb.stage("upload").slots == 2 and lb.S == 5
    lam = 4 * R1 / (45 * KB)  # ≈ 2.5968 < 3.0303 (UAV compute): hop 1 now binds
    assert lb.binding == "upload" and math.isclose(lb.Lambda, lam, rel_tol=1e-12)
    q = 15 / lam
    assert math.isclose(lb.q, q, rel_tol=1e-12) and math.isclose(q, 5.77630, rel_tol=1e-5)
    assert math.isclose(lb.bound, q + 5 - 25 / (2 * q) - 0.5, rel_tol=1e-12)
    assert math.isclose(lb.bound, 8.11228, rel_tol=1e-5)


def test_big_uav_work_needs_more_slots():
    # λ·C_lo = 0.5 × 2.2e7 = 1.1e7 cycles at 5e6/slot → 3 slots; S = 1 + 3 + 1 + 1
    lb = lower_bound(EnvConfig.from_dict(task_cycles=[2.2e7, 3e7]))
    assert lb.stage("uav_compute").slots == 3 and lb.S == 6


def test_finish_tolerance_in_slot_count():
    r = 1000.0
    assert stage_slots(2 * r, r) == 2
    assert stage_slots(2 * r * (1 + 1e-7), r) == 2  # within the 1e-6 tolerance
    assert stage_slots(2 * r * (1 + 1e-5), r) == 3
    assert stage_slots(0.0, r) == 1 and stage_slots(5.0, math.inf) == 1


def test_relay_only_by_hand():
    lb = lower_bound(EnvConfig.from_dict(uav_compute=False))
    assert [s.name for s in lb.stages] == ["upload", "forward", "bs_compute"]
    assert lb.S == 3
    assert lb.stage("forward").min_work == 20 * KB  # the forward carries D, not D'
    bs = lb.stage("bs_compute")
    assert bs.mean_work == 16.5e6 and math.isclose(bs.tasks_per_slot, 30 / 16.5, rel_tol=1e-12)
    assert lb.binding == "bs_compute"
    q = 15 * 16.5 / 30  # 8.25
    assert math.isclose(lb.bound, q + 3 - 9 / (2 * q) - 0.5, rel_tol=1e-12)
    assert math.isclose(lb.bound, 10.204545, rel_tol=1e-6)


def test_fading_changes_only_hop2():
    on = lower_bound(EnvConfig())
    off = lower_bound(EnvConfig.from_dict(fading=False))
    for a, b in zip(on.stages, off.stages):
        if a.name != "forward":
            assert a == b
    fwd = off.stage("forward")
    snr = 1.0 * (1e-5 / 25.0 ** 2) / 1e-13  # 1.6e5, UAV right above the BS at 25 m
    r_one = 3 * 20e6 * math.log2(1 + snr / 3) * 1e-3
    assert math.isclose(fwd.best_rate, r_one, rel_tol=1e-12)
    # network: P_l ≤ min(noma_users, M/L)·P_max = 5/3 W per subcarrier
    assert math.isclose(fwd.capacity, 3 * 20e6 * math.log2(1 + 5 / 3 * snr) * 1e-3, rel_tol=1e-12)
    assert fwd.min_work == 0.55 * 20 * KB and fwd.slots == 1
    assert off.bound == on.bound  # hop 2 does not bind at the defaults
    # one OFDMA subcarrier: hop 2 binds without fading and is unbounded with it
    kw = {"hop2_subcarriers": 1, "noma_users": 1}
    tight = lower_bound(EnvConfig.from_dict(fading=False, **kw))
    cap = 20e6 * math.log2(1 + snr) * 1e-3
    assert tight.binding == "forward"
    assert math.isclose(tight.Lambda, cap / (0.55 * 35 * KB), rel_tol=1e-12)
    assert tight.bound > on.bound
    assert lower_bound(EnvConfig.from_dict(fading=True, **kw)).bound == on.bound
    # a weak UAV transmitter: without fading the forward needs many slots, with fading one
    weak = {"uav_power_w": 1e-6}
    n = math.ceil(0.55 * 20 * KB * (1 - 1e-6) / (3 * 20e6 * math.log2(1 + 0.16 / 3) * 1e-3))
    assert lower_bound(EnvConfig.from_dict(fading=False, **weak)).S == 3 + n
    assert lower_bound(EnvConfig.from_dict(fading=True, **weak)).S == 4


def test_hop1_slot_packing_is_tighter_and_by_hand():
    lb = lower_bound(EnvConfig(), hop1_slot_packing=True)
    # D ~ U[163 840, 409 600] bit: one subcarrier-slot if D ≤ R1, else two
    p1 = (R1 * (1 / (1 - 1e-6)) - 20 * KB) / (30 * KB)
    assert math.isclose(lb.stage("upload").mean_work, p1 + 2 * (1 - p1), rel_tol=1e-6)
    assert lb.binding == "upload" and math.isclose(lb.Lambda, 4 / (2 - p1), rel_tol=1e-6)
    assert lb.bound >= lower_bound_bs_aoi(EnvConfig())


def test_latency_regime():
    # K = 5 devices: K/Λ = 1.65 < S = 4, so q = S and the bound is 1.5 S − ½
    lb = lower_bound(EnvConfig.from_dict(num_devices=5))
    assert lb.regime == "latency" and lb.q == 4.0 and lb.bound == 5.5


def test_monotone_in_devices_and_subcarriers():
    by_k = [lower_bound_bs_aoi(EnvConfig.from_dict(num_devices=k)) for k in range(1, 41)]
    assert all(b2 >= b1 for b1, b2 in zip(by_k, by_k[1:]))
    assert by_k[-1] > by_k[0]
    for compute in (True, False):
        by_f = [lower_bound_bs_aoi(EnvConfig.from_dict(hop1_subcarriers=f, num_devices=30,
                                                       uav_compute=compute))
                for f in range(1, 9)]
        assert all(b2 <= b1 for b1, b2 in zip(by_f, by_f[1:]))
    assert lower_bound_bs_aoi(EnvConfig.from_dict(hop1_subcarriers=1)) > lower_bound_bs_aoi(
        EnvConfig())


# --------------------------------------------------------- sawtooth vs brute force
def closed_loop_ages(system_times: list[int]) -> list[int]:
    """A(τ), τ = 1, 2, … from the definitions (SPEC §3, §8): tasks back to back with the
    given system times; task j generated at g_j, delivered at instant g_j + Y_j."""
    gens = [0]
    for y in system_times:
        gens.append(gens[-1] + y)
    b, out = 0, []
    for tau in range(1, gens[-1] + 1):
        # tasks delivered at instants ≤ τ: task j is delivered at gens[j + 1]
        for j, g in enumerate(gens[:-1]):
            if gens[j + 1] <= tau:
                b = max(b, g)
        out.append(tau - b)
    return out


def long_run_mean(pattern: list[int], *, cycles: int = 6) -> float:
    """Mean age over whole periods of a periodic schedule, after two warm-up periods."""
    ages = closed_loop_ages(pattern * cycles)
    period = sum(pattern)
    window = ages[2 * period: (cycles - 1) * period]
    return sum(window) / len(window)


@pytest.mark.parametrize("s,q", [(3, 3), (3, 5), (4, 4), (4, 7), (5, 9)])
def test_alternating_schedule_attains_the_formula(s, q):
    assert math.isclose(long_run_mean([s, 2 * q - s]), sawtooth_bound(q, s), rel_tol=1e-12)
    assert math.isclose(long_run_mean([q]), 1.5 * q - 0.5, rel_tol=1e-12)  # periodic
    assert 1.5 * q - 0.5 >= sawtooth_bound(q, s)


@pytest.mark.parametrize("s", [2, 3, 4])
def test_no_periodic_schedule_beats_the_formula(s):
    # all patterns of period ≤ 3 with system times in [S, S + 6]
    seen_equal = 0
    for period in (1, 2, 3):
        for pattern in itertools.product(range(s, s + 7), repeat=period):
            q = sum(pattern) / period
            m = long_run_mean(list(pattern), cycles=5)
            assert m >= sawtooth_bound(q, s) - 1e-12, pattern
            seen_equal += math.isclose(m, sawtooth_bound(q, s), rel_tol=1e-12)
    assert seen_equal > 0


def test_sawtooth_bound_rejects_q_below_s():
    with pytest.raises(ValueError):
        sawtooth_bound(3.0, 4)


# ----------------------------------------------------------------- finite horizon
def brute_force_finite(T: int, S: int) -> list[float]:
    """Least Σ_{τ=1..T} A(τ) per delivery count, by enumerating every schedule."""
    best = [math.inf] * (T // S + 1)

    def rec(prefix: list[int], total: int) -> None:
        # close the episode with the current task still in flight (any Y > T − total)
        ages = closed_loop_ages(prefix + [T + 1 - total + S])[:T]
        c = len(prefix)
        best[c] = min(best[c], float(sum(ages)))
        for y in range(S, T - total + 1):
            rec(prefix + [y], total + y)

    rec([], 0)
    return best


@pytest.mark.parametrize("T,S", [(12, 2), (13, 3), (10, 4)])
def test_finite_dp_matches_brute_force(T, S):
    assert list(finite_schedule_minimum(T, S)) == brute_force_finite(T, S)


def test_finite_episode_can_beat_the_long_run_bound():
    # T = 100, S = 4, no throughput limit: delivering every task in 4 slots gives
    # A(τ) = τ for τ = 1..7 (sum 28; the first delivery, at τ = 4, does not lower the
    # age since b = 0 already), then 4,5,6,7 repeated: τ = 8..99 is 23 periods of 22,
    # and A(100) = 4. Total 28 + 506 + 4 = 538, mean 5.38 < 1.5·4 − ½ = 5.5.
    g = finite_schedule_minimum(100, 4)
    assert g[-1] == 538.0 and min(g) == 538.0
    assert g[-1] / 100 < sawtooth_bound(4, 4) == 5.5
    ages = closed_loop_ages([4] * 26)[:100]
    assert sum(ages) == 538


def test_finite_horizon_bound_is_below_the_long_run_one():
    for kw in ({}, {"uav_compute": False}, {"task_data_kb": [40, 50]}, {"num_devices": 5}):
        cfg = EnvConfig.from_dict(kw)
        fin, lr = finite_horizon_bound_bs_aoi(cfg), lower_bound_bs_aoi(cfg)
        assert 0 < fin <= lr
    # latency regime: the finite bound is the unconstrained DP minimum, 5.38
    assert math.isclose(finite_horizon_bound_bs_aoi(EnvConfig.from_dict(num_devices=5)), 5.38)
    # non-decreasing in K
    fins = [finite_horizon_bound_bs_aoi(EnvConfig.from_dict(num_devices=k)) for k in (5, 15, 30)]
    assert fins[0] <= fins[1] <= fins[2]


# ------------------------------------------------------------- against the env itself
def _fixed_policy(td):
    import torch

    uav_obs = td["uav", "observation"]
    b, m = uav_obs.shape[:-2], uav_obs.shape[-2]
    ua = torch.ones(*b, m, 2 + 1 + 1 + 3 + 1)
    ua[..., :2] = 0.0  # hover
    td["uav", "action"] = ua
    td["bs", "action"] = torch.ones(*b, 1, 3 + 1)
    return td


def test_one_device_below_its_uav_reaches_the_finite_minimum():
    """K = 1 right below the UAV, smallest tasks, no fading, full resources: every task
    takes S = 4 slots, so the episode mean is 5.38 — under the long-run bound 5.5 and
    at the finite-horizon bound (docs/lower_bound.md, "finite episodes")."""
    pytest.importorskip("uavmec.env.two_hop")
    import torch

    import uavmec

    kw = dict(num_uavs=1, num_devices=1, noma_users=1, fading=False,
              task_data_kb=[20, 20], task_cycles=[3e6, 3e6],
              layout={"devices": [[100.0, 100.0]], "uavs": [[100.0, 100.0]]})
    cfg = EnvConfig.from_dict(kw)
    env = uavmec.make_env(batch_size=(2,), seed=0, **kw)
    with torch.no_grad():
        roll = env.rollout(cfg.episode_slots, policy=_fixed_policy, break_when_any_done=False)
    aoi_bs = roll["next", "info", "aoi_bs"].float().mean().item()
    assert lower_bound(cfg).S == 4
    assert math.isclose(aoi_bs, 5.38, abs_tol=1e-5)
    assert aoi_bs < lower_bound_bs_aoi(cfg) == 5.5
    assert aoi_bs >= finite_horizon_bound_bs_aoi(cfg) - 1e-9


def test_random_policy_stays_above_both_bounds():
    pytest.importorskip("uavmec.env.two_hop")
    import torch

    import uavmec

    cfg = EnvConfig()
    env = uavmec.make_env(batch_size=(4,), seed=1)
    with torch.no_grad():
        roll = env.rollout(cfg.episode_slots, break_when_any_done=False)
    aoi_bs = roll["next", "info", "aoi_bs"].float().mean().item()
    assert aoi_bs >= lower_bound_bs_aoi(cfg) >= finite_horizon_bound_bs_aoi(cfg)


@pytest.mark.parametrize("overrides", [
    {},
    {"num_devices": 6, "hop1_subcarriers": 2},
    {"num_devices": 24, "hop1_subcarriers": 6, "hop2_subcarriers": 1},
    {"num_devices": 12, "hop2_subcarriers": 4, "noma_users": 1},
    {"num_devices": 18, "uav_compute": False},
], ids=["default", "K6F2", "K24F6L1", "K12L4ofdma", "K18relay"])
def test_every_heuristic_stays_above_the_bound_and_greedy_beats_random(overrides):
    from uavmec.training.evaluation import evaluate_policy
    from uavmec.policies import make_heuristic

    cfg = EnvConfig.from_dict(overrides)
    bound = lower_bound_bs_aoi(cfg)
    aoi = {name: evaluate_policy(make_heuristic(name, cfg, seed=0), cfg, episodes=8,
                                 seed=11)["aoi_bs"] for name in ("random", "greedy", "static")}
    assert all(v > bound for v in aoi.values()), (bound, aoi)
    assert aoi["greedy"] < aoi["random"], aoi

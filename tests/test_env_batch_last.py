"""The batch-last slot (the fast mode's, :mod:`uavmec.env.batch_last`) equals the batch-first one.

Both implementations run eager here, on the same state, actions and slot randomness,
for the scenario families the sweeps cover (K, F, L, NOMA/OFDMA, relay-only), fading
off, both UAV rewards, shaping and low-precision observations; each scenario over a
rollout long enough for every stage, an auto-reset and collisions to occur. Integer
and boolean entries (AoI, stages, owners, matchings, allocations, flags) must be
equal; floats to within 1e-5 (relative and absolute), the tolerance of the compiled
mode's test: the two differ by float32 roundings, e.g. eager ``vector_norm`` accumulates
in double, so a UAV position can differ by one ulp (measured: ≤ 1.5e-5 m at 200 m, every
integer entry equal, all ten scenarios). Every step starts both from the same state,
so roundings do not compound. The compiled mode against the eager env is
``tests/test_env_fast.py``.
"""

from __future__ import annotations

import pytest
import torch

from uavmec import make_env
from uavmec.env.batch_last import BatchLastSlot, to_batch_first, to_batch_last

SCENARIOS = {
    "default": {},
    "k9": {"num_devices": 9},
    "f2": {"hop1_subcarriers": 2},
    "l5": {"hop2_subcarriers": 5},
    "ofdma": {"noma_users": 1},
    "relay_only": {"uav_compute": False},
    "no_fading": {"fading": False},
    "team_reward": {"uav_reward": "team"},
    "shaping": {"shaping": "coverage", "shaping_scale": 0.5},
    "crowded": {"num_uavs": 7, "area_m": 60.0, "min_separation_m": 12.0},
}


def _actions(env, gen):
    c, bs = env.cfg, tuple(env.batch_size)
    ua = torch.rand((*bs, c.num_uavs, c.uav_action_dim), generator=gen) * 2.2 - 1.1
    ba = torch.rand((*bs, 1, c.bs_action_dim), generator=gen) * 2.2 - 1.1
    return ua, ba


def _compare(want: dict, got: dict, where: str, *, state: bool = False) -> None:
    """Same keys, shapes, dtypes and values; outputs contiguous (the state's layout is
    the compiler's to choose; the compiled test checks it)."""
    assert list(got) == list(want), f"keys differ {where}"
    for key, w in want.items():
        g = got[key]
        assert g.shape == w.shape and g.dtype == w.dtype, f"{key} {where}: {g.shape} {w.shape}"
        if not state:
            assert g.is_contiguous(), f"{key} {where} not contiguous"
        if w.dtype.is_floating_point:
            torch.testing.assert_close(g, w, rtol=1e-5, atol=1e-5, msg=f"{key} {where}")
        else:
            assert torch.equal(g, w), f"{key} {where}"


def batch_last_slot(env):
    return BatchLastSlot(env.cfg, bs_xy=env._bs_xy, obs_dtype=env.obs_dtype)


def _rollout(overrides: dict, *, batch=(16,), steps: int = 110, obs_dtype="float32", seed=3,
             make_slot=batch_last_slot):
    """``make_slot(env)``'s slot against the env's own, step by step; event counts."""
    env = make_env(batch_size=batch, seed=seed, obs_dtype=obs_dtype, **overrides)
    fast = make_slot(env)
    gen = torch.Generator().manual_seed(seed)
    env.reset()
    counts = {"delivered": 0, "collisions": 0, "noma": 0}
    for t in range(steps):
        if t == 100:
            env.reset()
        ua, ba = _actions(env, gen)
        s, rnd = env.state, env.draw_slot_randomness()
        want_state, want_info, want_flat = env._transition(s, ua, ba, rnd)
        got_state, got_info, got_flat = fast(s, ua, ba, rnd)
        _compare(want_state.as_dict(), got_state.as_dict(), f"state step {t}", state=True)
        _compare(want_info, got_info, f"info step {t}")
        _compare(want_flat, got_flat, f"flat step {t}")
        env._state, env._info = want_state, want_info
        counts["delivered"] += int(want_info["delivered"].sum())
        counts["collisions"] += int(want_info["collisions"].sum())
        counts["noma"] += int((want_info["hop2_alloc"].sum(-2) > 1).sum())
    return counts


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_batch_last_slot_equals_batch_first(name):
    counts = _rollout(SCENARIOS[name])
    assert counts["delivered"] > 0  # the whole pipeline ran, tasks reached the BS
    if name == "crowded":
        assert counts["collisions"] > 0
    if SCENARIOS[name].get("noma_users", 2) > 1:
        assert counts["noma"] > 0  # subcarriers shared under NOMA, so SIC mattered


@pytest.mark.parametrize("batch", [(), (1,), (2, 3)], ids=["()", "(1,)", "(2,3)"])
def test_batch_last_slot_any_batch_shape(batch):
    _rollout({}, batch=batch, steps=30)


@pytest.mark.parametrize("obs_dtype", ["float16", "bfloat16"])
def test_batch_last_slot_low_precision_observations(obs_dtype):
    _rollout({}, steps=30, obs_dtype=obs_dtype)


def test_layout_round_trip():
    x = torch.arange(2 * 3 * 4 * 5.0).reshape(2, 3, 4, 5)
    bl = to_batch_last(x, 2)
    assert bl.shape == (4, 5, 6) and torch.equal(bl[:, :, 4], x[1, 1])
    back = to_batch_first(bl, (2, 3))
    assert back.is_contiguous() and torch.equal(back, x)

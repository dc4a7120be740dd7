"""The C++ CPU slot (the fast mode, :mod:`uavmec.env.cpu_kernel`) equals the eager reference.

On the same state, actions (some outside [−1, 1], so the clamp is exercised) and slot
randomness, every step of nine scenario families (K, F, L, NOMA/OFDMA, relay-only, fading
off, both UAV rewards, a crowded area with collisions) and of scores full of ties,
the kernel's outputs against the eager slot's (:meth:`TwoHopAoIEnv._transition`: the
sort-based rankings of :mod:`uavmec.physics`): integer and boolean entries (AoI, stages,
owners, matchings, allocations, flags) equal, floats within 1e-5 (relative and absolute):
the two differ by float32 roundings, e.g. eager ``vector_norm`` accumulates in double, so
a UAV position can differ by one ulp. Every step starts both from the same state, so
roundings do not compound (``tests/test_env_fast.py`` runs the fast env on its own state).
The kernel is built on first use (≈ 1 min, then cached). Where it refuses (another
torch, off the CPU, too many UAVs) it names ``compile_slot``.
"""

from __future__ import annotations

import pytest
import torch

from uavmec import make_env
from uavmec.env.cpu_kernel import CpuKernelSlot, kernel_params, load_kernel
from uavmec.env.state import EnvState

pytestmark = pytest.mark.usefixtures("needs_kernel")

SCENARIOS = {
    "default": {},
    "k9": {"num_devices": 9},
    "f2": {"hop1_subcarriers": 2},
    "l5": {"hop2_subcarriers": 5},
    "ofdma": {"noma_users": 1},
    "relay_only": {"uav_compute": False},
    "no_fading": {"fading": False},
    "team_reward": {"uav_reward": "team"},
    "crowded": {"num_uavs": 7, "area_m": 60.0, "min_separation_m": 12.0},
}


def kernel_slot(env):
    return CpuKernelSlot(env.cfg, bs_xy=env._bs_xy, obs_dtype=env.obs_dtype)


def _actions(env, gen):
    c, bs = env.cfg, tuple(env.batch_size)
    ua = torch.rand((*bs, c.num_uavs, c.uav_action_dim), generator=gen) * 2.2 - 1.1
    ba = torch.rand((*bs, 1, c.bs_action_dim), generator=gen) * 2.2 - 1.1
    return ua, ba


def _compare(want: dict, got: dict, where: str, *, state: bool = False) -> None:
    """Same keys, shapes, dtypes and values; outputs contiguous (not checked for the state,
    which is the slot's own)."""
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


def _rollout(overrides: dict, *, batch=(16,), steps: int = 110, obs_dtype="float32", seed=3,
             actions=_actions):
    """The kernel's slot against the env's own eager one (:meth:`TwoHopAoIEnv._transition`),
    step by step from the eager state, with ``actions(env, gen)``; event counts."""
    env = make_env(batch_size=batch, seed=seed, obs_dtype=obs_dtype, **overrides)
    fast = kernel_slot(env)
    gen = torch.Generator().manual_seed(seed)
    env.reset()
    counts = {"delivered": 0, "collisions": 0, "noma": 0}
    for t in range(steps):
        if t == 100:
            env.reset()
        ua, ba = actions(env, gen)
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


def _tied_actions(env, gen):
    """Actions in {−1, 0, 1}: every score ties with many others (the rankings' tie rules)."""
    c, bs = env.cfg, tuple(env.batch_size)
    ua = torch.randint(-1, 2, (*bs, c.num_uavs, c.uav_action_dim), generator=gen).float()
    ba = torch.randint(-1, 2, (*bs, 1, c.bs_action_dim), generator=gen).float()
    return ua, ba


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_cpu_kernel_equals_eager(name):
    counts = _rollout(SCENARIOS[name])
    assert counts["delivered"] > 0
    if name == "crowded":
        assert counts["collisions"] > 0
    if SCENARIOS[name].get("noma_users", 2) > 1:
        assert counts["noma"] > 0


@pytest.mark.parametrize("name", ["default", "ofdma", "crowded"])
def test_cpu_kernel_equals_eager_on_tied_scores(name):
    """Scores in {−1, 0, 1}: the hop-1 matching's and the hop-2 allocation's tie rules
    (the lower UAV, then the lower device index) as the eager stable sorts apply them."""
    counts = _rollout(SCENARIOS[name], steps=60, actions=_tied_actions)
    assert counts["delivered"] > 0


@pytest.mark.parametrize("batch", [(), (1,), (2, 3), (21,)], ids=["()", "(1,)", "(2,3)", "(21,)"])
def test_cpu_kernel_any_batch_shape(batch):
    """The kernel runs blocks of 16 (or 8) envs, one per vector lane: a batch of 1, 6 or
    21 envs ends in a partial block (its spare lanes compute on a copy of the last env and
    are not written)."""
    _rollout({}, batch=batch, steps=30)


def test_cpu_kernel_lanes_are_independent():
    """An env's slot does not depend on which lane, block or batch it runs in: the same
    state, actions and randomness give the same outputs, bit for bit, in a batch of 1 and
    at positions 5, 13, 18 and 20 of a batch of 21 whose other envs differ (with 16 lanes:
    lanes 5 and 13 of the full block, 2 and 4 of the partial one; with 8: blocks 0 to 2)."""
    env = make_env(batch_size=(21,), seed=5, num_uavs=7, area_m=60.0, min_separation_m=12.0)
    gen = torch.Generator().manual_seed(5)
    env.reset()
    slot = kernel_slot(env)
    for _ in range(12):  # a state some way into the episode, with collisions
        ua, ba = _actions(env, gen)
        env._state, env._info, _ = slot(env.state, ua, ba, env.draw_slot_randomness())
    ua, ba = _actions(env, gen)
    s, rnd = env.state, env.draw_slot_randomness()
    state, info, flat = slot(s, ua, ba, rnd)
    for i in (5, 13, 18, 20):
        one = EnvState(**{k: v[i:i + 1] for k, v in s.as_dict().items()})
        state1, _, flat1 = slot(one, ua[i:i + 1], ba[i:i + 1], tuple(r[i:i + 1] for r in rnd))
        for key, v in {**state.as_dict(), **flat}.items():
            w = {**state1.as_dict(), **flat1}[key]
            assert torch.equal(v[i:i + 1], w), (i, key)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(SCENARIOS))
def test_cpu_kernel_widths_agree(name):
    """16 lanes (the AVX-512 build) and 8 lanes give the same numbers, bit for bit: every
    state, info, observation and reward entry over 40 slots of each scenario family, at a
    batch of 37 (full blocks and a partial one of either width). Builds the 8-lane kernel
    beside the default one (≈ 1 min, cached); only where AVX-512F is there."""
    default = load_kernel()
    if default.lanes != 16:
        pytest.skip("the default kernel runs 8 lanes here (no AVX-512F)")
    env = make_env(batch_size=(37,), seed=11, **SCENARIOS[name])
    gen = torch.Generator().manual_seed(11)
    env.reset()
    wide, narrow = kernel_slot(env), kernel_slot(env)
    wide._slot, narrow._slot = default.slot, load_kernel(lanes=8).slot
    assert load_kernel(lanes=8).lanes == 8
    for step in range(40):
        ua, ba = _actions(env, gen)
        s, rnd = env.state, env.draw_slot_randomness()
        state, _, flat = wide(s, ua, ba, rnd)
        state8, _, flat8 = narrow(s, ua, ba, rnd)
        for key, v in {**state.as_dict(), **flat}.items():
            assert torch.equal(v, {**state8.as_dict(), **flat8}[key]), (step, key)
        env._state = state


@pytest.mark.parametrize("obs_dtype", ["float16", "bfloat16"])
def test_cpu_kernel_low_precision_observations(obs_dtype):
    _rollout({}, steps=30, obs_dtype=obs_dtype)


@pytest.mark.parametrize("obs_dtype", [torch.float16, torch.bfloat16])
def test_cpu_kernel_rounds_low_precision_like_torch(obs_dtype):
    """The kernel rounds the observations to float16 / bfloat16 itself: bit for bit as
    torch's ``.to`` on random floats of every magnitude, ties, subnormals, overflow, ±0,
    ±inf and NaN (the vector path and the scalar tail: 1,003 numbers)."""
    gen = torch.Generator().manual_seed(0)
    x = torch.randn(1000, generator=gen) * torch.exp2(torch.randint(-30, 30, (1000,), generator=gen))
    half_ties = torch.tensor([1 + 2.0**-11, 1 + 3 * 2.0**-11, 2.0**-24, 2.0**-25, 6.0e-8])
    bf16_ties = torch.tensor([1 + 2.0**-8, 1 + 3 * 2.0**-8, 3.0e38, 1e-39])
    special = torch.tensor([0.0, -0.0, 65504.0, 65520.0, 70000.0, float("inf"), float("-inf"),
                            float("nan"), -float("nan")])
    x = torch.cat([x, half_ties, bf16_ties, special])[:1003].contiguous()
    code = 1 if obs_dtype == torch.float16 else 2
    got = load_kernel().round_obs(x, code)
    want = x.to(obs_dtype)
    assert got.dtype == obs_dtype
    nan = torch.isnan(want)
    assert torch.equal(torch.isnan(got), nan)
    assert torch.equal(got[~nan].view(torch.int16), want[~nan].view(torch.int16))


@pytest.mark.parametrize("obs_dtype", [torch.float16, torch.bfloat16])
def test_cpu_kernel_writes_low_precision_observations(obs_dtype):
    """With ``obs_dtype`` the kernel writes the observations and the state in it: the bits
    of the float32 kernel's outputs cast by torch, over 20 slots of a crowded scenario at
    B = 37 (full blocks and a partial one); the other outputs unchanged."""
    env = make_env(batch_size=(37,), seed=2, **SCENARIOS["crowded"])
    gen = torch.Generator().manual_seed(2)
    env.reset()
    f32 = kernel_slot(env)
    low = CpuKernelSlot(env.cfg, bs_xy=env._bs_xy, obs_dtype=obs_dtype)
    for step in range(20):
        ua, ba = _actions(env, gen)
        s, rnd = env.state, env.draw_slot_randomness()
        state, _, flat = f32(s, ua, ba, rnd)
        _, _, flat_low = low(s, ua, ba, rnd)
        for key, v in flat.items():
            if key in ("uav.observation", "bs.observation", "state"):
                assert flat_low[key].dtype == obs_dtype
                assert torch.equal(flat_low[key].view(torch.int16),
                                   v.to(obs_dtype).view(torch.int16)), (step, key)
            else:
                assert torch.equal(flat_low[key], v), (step, key)
        env._state = state


def test_kernel_params_round_like_torch_scalars():
    """The constants reach the kernel as Python computes them (it rounds each to float32,
    as torch rounds a scalar operand): spot-check the compound ones against SPEC."""
    env = make_env(seed=0, offload_ratio=0.3, output_ratio=0.2, task_data_kb=[10, 40])
    ints, floats = kernel_params(env.cfg, env._bs_xy)
    assert ints[:6] == [5, 15, 3, 4, 2, 100] and ints[9] == 0  # float32 observations
    assert kernel_params(env.cfg, env._bs_xy, torch.bfloat16)[0][9] == 2
    assert floats[4] == 50.0**2 and floats[12] == (50.0 - 25.0) ** 2
    assert floats[18] == pytest.approx(0.7) and floats[19] == pytest.approx(0.06)
    assert floats[21] == 10 * 8192 and floats[22] == 30 * 8192

"""The C++ CPU slot (the fast mode's on the CPU, :mod:`uavmec.env.cpu_kernel`) equals the eager one.

Same check as ``tests/test_env_batch_last.py``, whose rollout it reuses: on the same
state, actions (some outside [−1, 1], so the clamp is exercised) and slot randomness,
every step of ten scenario families (K, F, L, NOMA/OFDMA, relay-only, fading off, both
UAV rewards, shaping, a crowded area with collisions), integer and boolean entries
equal and floats within 1e-5. The kernel is built on first use (≈ 1 min, then cached).
"""

from __future__ import annotations

import pytest
import torch

from test_env_batch_last import SCENARIOS, _actions, _rollout
from uavmec import make_env
from uavmec.env.cpu_kernel import CpuKernelSlot, kernel_params, load_kernel
from uavmec.env.state import EnvState

pytestmark = pytest.mark.usefixtures("needs_kernel")


def kernel_slot(env):
    return CpuKernelSlot(env.cfg, bs_xy=env._bs_xy, obs_dtype=env.obs_dtype)


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_cpu_kernel_equals_eager(name):
    counts = _rollout(SCENARIOS[name], make_slot=kernel_slot)
    assert counts["delivered"] > 0
    if name == "crowded":
        assert counts["collisions"] > 0
    if SCENARIOS[name].get("noma_users", 2) > 1:
        assert counts["noma"] > 0


@pytest.mark.parametrize("batch", [(), (1,), (2, 3), (21,)], ids=["()", "(1,)", "(2,3)", "(21,)"])
def test_cpu_kernel_any_batch_shape(batch):
    """The kernel runs blocks of 16 (or 8) envs, one per vector lane: a batch of 1, 6 or
    21 envs ends in a partial block (its spare lanes compute on a copy of the last env and
    are not written)."""
    _rollout({}, batch=batch, steps=30, make_slot=kernel_slot)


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
    _rollout({}, steps=30, obs_dtype=obs_dtype, make_slot=kernel_slot)


def test_kernel_params_round_like_torch_scalars():
    """The constants reach the kernel as Python computes them (it rounds each to float32,
    as torch rounds a scalar operand): spot-check the compound ones against SPEC."""
    env = make_env(seed=0, offload_ratio=0.3, output_ratio=0.2, task_data_kb=[10, 40])
    ints, floats = kernel_params(env.cfg, env._bs_xy)
    assert ints[:6] == [5, 15, 3, 4, 2, 100]
    assert floats[4] == 50.0**2 and floats[12] == (50.0 - 25.0) ** 2
    assert floats[18] == pytest.approx(0.7) and floats[19] == pytest.approx(0.06)
    assert floats[21] == 10 * 8192 and floats[22] == 30 * 8192

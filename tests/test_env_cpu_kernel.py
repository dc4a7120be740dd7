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

from test_env_batch_last import SCENARIOS, _rollout
from uavmec import make_env
from uavmec.env.cpu_kernel import CpuKernelSlot, kernel_params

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


@pytest.mark.parametrize("batch", [(), (1,), (2, 3)], ids=["()", "(1,)", "(2,3)"])
def test_cpu_kernel_any_batch_shape(batch):
    _rollout({}, batch=batch, steps=30, make_slot=kernel_slot)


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

"""The env's fast mode gives the eager values (issue 8).

* ``compile_slot=True`` (the whole step by the C++ kernel, :mod:`uavmec.env.cpu_kernel`)
  against the default eager env on 100-slot rollouts with random actions, auto-reset
  included, each env on its own state;
* :meth:`TwoHopAoIEnv.step_tensors` (the lean path) against ``step``;
* ``make_env`` accepting ``compile_slot``, and refusing, naming the key, a non-bool, a
  device other than the CPU, more UAVs than the kernel holds and a torch it is not
  verified on.

Speed is measured by ``experiments/bench_env.py`` (``make bench``), never here.
The kernel's tests skip, with the reason, where it cannot be built (no C++ compiler
or no ninja).
"""

from __future__ import annotations

import re

import pytest
import torch

from uavmec import make_env
from uavmec.env import cpu_kernel
from uavmec.env.config import ConfigError


def random_actions(env, gen: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    c, bs = env.cfg, tuple(env.batch_size)
    ua = torch.rand((*bs, c.num_uavs, c.uav_action_dim), generator=gen) * 2.2 - 1.1
    ba = torch.rand((*bs, 1, c.bs_action_dim), generator=gen) * 2.2 - 1.1
    return ua, ba


def rollout_pair(env_a, env_b, steps: int, seed: int = 0):
    """Step both envs with the same actions via ``step_and_maybe_reset``; yield both outputs."""
    gen = torch.Generator().manual_seed(seed)
    td_a, td_b = env_a.reset(), env_b.reset()
    for _ in range(steps):
        ua, ba = random_actions(env_a, gen)
        for td in (td_a, td_b):
            td["uav", "action"], td["bs", "action"] = ua.clone(), ba.clone()
        out_a, td_a = env_a.step_and_maybe_reset(td_a)
        out_b, td_b = env_b.step_and_maybe_reset(td_b)
        yield out_a["next"], out_b["next"]


def assert_same_step(a, b, t: int, *, obs_atol: float) -> None:
    for key in (("info", "aoi_uav"), ("info", "aoi_bs"), ("info", "delivered"),
                ("info", "collisions"), ("info", "stage"), ("info", "owner"),
                ("info", "hop1_uav"), ("info", "hop2_alloc"), "done", "truncated",
                ("uav", "done"), ("bs", "truncated")):
        assert torch.equal(a[key], b[key]), f"{key} differs at step {t}"
    for key in (("uav", "reward"), ("bs", "reward")):
        assert torch.allclose(a[key], b[key], rtol=0.0, atol=1e-6), f"{key} differs at step {t}"
    for key in (("uav", "observation"), ("bs", "observation"), "state", ("info", "uav_pos")):
        assert torch.allclose(a[key], b[key], rtol=1e-5, atol=obs_atol), f"{key} at step {t}"


# ------------------------------------------------------------------ make_env
def test_make_env_accepts_compile_slot():
    env = make_env(batch_size=(2,), seed=0, compile_slot=True)  # the first step builds it
    assert isinstance(env._kernel, cpu_kernel.CpuKernelSlot)
    assert make_env(seed=0)._kernel is None
    assert make_env(seed=0, compile_slot=False)._kernel is None


@pytest.mark.parametrize("bad", ["yes", 1, None, "kernel", "inductor"])
def test_make_env_refuses_bad_compile_slot(bad):
    with pytest.raises(ConfigError, match="compile_slot.*must be true .* or false"):
        make_env(seed=0, compile_slot=bad)


def test_kernel_refuses_another_torch_naming_compile_slot(monkeypatch):
    monkeypatch.setattr(cpu_kernel, "VERIFIED_TORCH", "0.0.1")
    this = re.escape(torch.__version__)
    with pytest.raises(ConfigError, match=rf"compile_slot.*0\.0\.1 only, this is torch {this};"):
        make_env(seed=0, compile_slot=True)
    make_env(seed=0)  # the eager env runs on any torch


def test_kernel_refuses_off_the_cpu_and_too_many_uavs():
    cfg = make_env(seed=0).cfg
    with pytest.raises(ConfigError, match="compile_slot.*CPU only, not on cuda"):
        cpu_kernel.CpuKernelSlot(cfg, bs_xy=(100.0, 100.0), obs_dtype=torch.float32,
                                 device="cuda")
    with pytest.raises(ConfigError, match="compile_slot.*at most 64 UAVs.*num_uavs=65"):
        make_env(seed=0, num_uavs=65, compile_slot=True)


# ------------------------------------------------------------------ lean path
def test_step_tensors_equals_step():
    env_a, env_b = make_env(batch_size=(3,), seed=5), make_env(batch_size=(3,), seed=5)
    env_a.reset(), env_b.reset()
    gen = torch.Generator().manual_seed(1)
    for t in range(30):
        ua, ba = random_actions(env_a, gen)
        td = env_a.full_action_spec.zero()
        td["uav", "action"], td["bs", "action"] = ua, ba
        want = env_a.step(td)["next"]
        got = env_b.step_tensors(ua, ba)
        assert torch.equal(got.pop("truncated"), want["truncated"])
        for key, value in got.items():
            assert torch.equal(value, want[tuple(key.split("."))]), f"{key} at step {t}"


# ------------------------------------------------------------------ the kernel
OTHER_SCENARIO = {"uav_compute": False, "noma_users": 1, "num_devices": 9,
                  "hop1_subcarriers": 2, "hop2_subcarriers": 4, "uav_reward": "team"}
"""Far from the default: relay-only, OFDMA, K = 9, F = 2, L = 4, team reward."""


def test_kernel_matches_eager_100_slots(needs_kernel):
    """Identical AoI, flags and rewards over 100+ slots (an auto-reset included). The
    fast env runs on its own state: float32 roundings that differ from eager's would
    compound here."""
    eager = make_env(batch_size=(4,), seed=11)
    fast = make_env(batch_size=(4,), seed=11, compile_slot=True)
    for t, (a, b) in enumerate(rollout_pair(eager, fast, 105)):
        assert_same_step(a, b, t, obs_atol=1e-5)


def test_kernel_matches_eager_other_scenario(needs_kernel):
    """The C++ kernel on the scenario above and batch (3,), on its own state over 105
    slots with an auto-reset: the eager env's AoI, flags and rewards."""
    cfg = OTHER_SCENARIO
    eager = make_env(batch_size=(3,), seed=5, **cfg)
    fast = make_env(batch_size=(3,), seed=5, compile_slot=True, **cfg)
    for t, (a, b) in enumerate(rollout_pair(eager, fast, 105, seed=2)):
        assert_same_step(a, b, t, obs_atol=1e-5)

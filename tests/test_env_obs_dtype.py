"""The low-precision observation option (``obs_dtype``, issue 8).

The dynamics stay float32: with the same seed and actions, a float16 or bfloat16 env
must give bit-identical AoI, flags, rewards and positions to the float32 one, and
observations equal to the float32 observations rounded once (so within the dtype's
half-ulp: 2⁻¹¹ relative for float16, 2⁻⁸ for bfloat16). Specs carry the dtype; a bad
value is refused, naming the key, before anything is built.
"""

from __future__ import annotations

import pytest
import torch

from uavmec import make_env
from uavmec.env.config import ConfigError

OBS = (("uav", "observation"), ("bs", "observation"), "state")
EXACT = (("info", "aoi_uav"), ("info", "aoi_bs"), ("info", "delivered"), ("info", "stage"),
         ("info", "owner"), ("info", "uav_pos"), ("info", "hop2_power_w"),
         ("uav", "reward"), ("bs", "reward"), "done", "truncated")
HALF_ULP = {torch.float16: 2.0**-11, torch.bfloat16: 2.0**-8}


def _rollout(env, steps: int, seed: int = 0):
    """``steps`` slots with the same random actions (auto-reset included); the outputs."""
    gen = torch.Generator().manual_seed(seed)
    c, bs = env.cfg, tuple(env.batch_size)
    td = env.reset()
    out = [td.clone()]
    for _ in range(steps):
        td["uav", "action"] = torch.rand((*bs, c.num_uavs, c.uav_action_dim), generator=gen) * 2 - 1
        td["bs", "action"] = torch.rand((*bs, 1, c.bs_action_dim), generator=gen) * 2 - 1
        step, td = env.step_and_maybe_reset(td)
        out.append(step["next"].clone())
    return out


@pytest.mark.parametrize("dtype", [torch.float16, torch.bfloat16])
def test_dynamics_identical_and_observations_rounded_once(dtype):
    ref = _rollout(make_env(batch_size=(3,), seed=4), 105)
    low = _rollout(make_env(batch_size=(3,), seed=4, obs_dtype=dtype), 105)
    for t, (a, b) in enumerate(zip(ref, low)):
        for key in OBS:
            assert b[key].dtype == dtype, (key, t)
            assert torch.equal(b[key], a[key].to(dtype)), (key, t)
            err = (b[key].float() - a[key]).abs()
            # half an ulp, relative (plus float16's subnormal spacing for values near 0)
            assert bool((err <= HALF_ULP[dtype] * a[key].abs() + 2.0**-25).all()), (key, t)
        for key in EXACT:
            if key in a.keys(True):
                assert b[key].dtype == a[key].dtype, (key, t)
                assert torch.equal(a[key], b[key]), (key, t)


def test_specs_carry_the_dtype_and_hold_the_outputs():
    env = make_env(batch_size=(2,), seed=0, obs_dtype="bfloat16")
    spec = env.observation_spec
    for key in OBS:
        assert spec[key].dtype == torch.bfloat16, key
    assert spec["info", "aoi_bs"].dtype == torch.float32
    assert env.full_reward_spec["bs", "reward"].dtype == torch.float32
    td = env.rollout(4)
    for key in OBS:
        assert spec[key].is_in(td["next"][:, -1][key]), key
        assert spec[key].is_in(td[:, 0][key]), key   # the reset's observation too
    # the lean path (the gym facade's) gives the same dtype
    out = env.step_tensors(td["uav", "action"][:, 0], td["bs", "action"][:, 0])
    assert out["uav.observation"].dtype == torch.bfloat16
    assert out["info.aoi_bs"].dtype == torch.float32


def test_default_is_float32_and_names_are_accepted():
    assert make_env(seed=0).obs_dtype == torch.float32
    assert make_env(seed=0, obs_dtype="torch.float16").obs_dtype == torch.float16
    assert make_env(seed=0, obs_dtype=torch.float32).obs_dtype == torch.float32


@pytest.mark.parametrize("bad", ["int8", torch.float64, 16, None, "half"])
def test_bad_obs_dtype_is_refused_naming_the_key(bad):
    with pytest.raises(ConfigError, match="obs_dtype"):
        make_env(seed=0, obs_dtype=bad)


def test_fast_step_gives_the_same_low_precision_observations(needs_kernel):
    """The fast mode (the C++ kernel) casts as the eager env does."""
    eager = _rollout(make_env(batch_size=(2,), seed=7, obs_dtype="float16"), 12)
    fast = _rollout(make_env(batch_size=(2,), seed=7, obs_dtype="float16", compile_slot=True), 12)
    for t, (a, b) in enumerate(zip(eager, fast)):
        for key in OBS:
            assert b[key].dtype == torch.float16, (key, t)
            # float16 rounding of float32 values that agree to 1e-5 (tests/test_env_fast.py)
            assert torch.allclose(a[key].float(), b[key].float(), rtol=2.0**-10, atol=1e-4), (key, t)
        assert torch.equal(a["info", "aoi_bs"], b["info", "aoi_bs"]), t

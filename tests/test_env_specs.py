"""TorchRL spec conformance, shapes and dtypes of every key (SPEC §9)."""

from __future__ import annotations

import pytest
import torch
from torchrl.envs.utils import check_env_specs

from uavmec import make_env

VARIANTS = {"noma": {}, "ofdma": {"noma_users": 1}, "relay_only": {"uav_compute": False}}


@pytest.mark.parametrize("batch", [(), (4,)])
@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_check_env_specs(batch, variant):
    env = make_env(batch_size=batch, seed=0, num_devices=6, num_uavs=3, **VARIANTS[variant])
    check_env_specs(env, seed=None)


@pytest.mark.parametrize("batch", [(), (4,)])
@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_fast_mode_output_needs_no_torchrl_processing(batch, variant):
    """The fast mode skips ``EnvBase._step_proc_data`` (reward reshapes, done completion):
    its step output must already be what that processing would return. Keys, shapes,
    dtypes and values equal TorchRL's processed copy, and the fast env passes
    ``check_env_specs``."""
    from torchrl.envs import EnvBase

    env = make_env(batch_size=batch, seed=0, num_devices=6, num_uavs=3, compile_slot=True,
                   **VARIANTS[variant])
    check_env_specs(env, seed=None)
    td = env.reset()
    for _ in range(3):
        td = env.rand_action(td)
        out = env._step(td)
        processed = EnvBase._step_proc_data(env, out.clone())
        assert env._step_proc_data(out) is out
        assert set(processed.keys(True, True)) == set(out.keys(True, True))
        for key in processed.keys(True, True):
            want, got = processed.get(key), out.get(key)
            assert got.shape == want.shape and got.dtype == want.dtype, key
            assert torch.equal(got, want), key
        td = env.step_mdp(env.step(td))


def test_shapes_and_dtypes_of_every_key():
    env = make_env(batch_size=(2,), seed=0)
    m, k, l_ = 5, 15, 3
    td = env.rollout(3)
    o_u, o_b = env.cfg.uav_obs_dim, env.cfg.bs_obs_dim
    expect = {
        ("uav", "observation"): ((2, 3, m, o_u), torch.float32),
        ("uav", "action"): ((2, 3, m, 2 + k + 1 + l_ + 1), torch.float32),
        ("bs", "observation"): ((2, 3, 1, o_b), torch.float32),
        ("bs", "action"): ((2, 3, 1, m * l_ + m), torch.float32),
        "state": ((2, 3, env.cfg.state_dim), torch.float32),
        ("next", "uav", "reward"): ((2, 3, m, 1), torch.float32),
        ("next", "bs", "reward"): ((2, 3, 1, 1), torch.float32),
        ("next", "done"): ((2, 3, 1), torch.bool),
        ("next", "terminated"): ((2, 3, 1), torch.bool),
        ("next", "truncated"): ((2, 3, 1), torch.bool),
        ("next", "uav", "done"): ((2, 3, m, 1), torch.bool),
        ("next", "bs", "truncated"): ((2, 3, 1, 1), torch.bool),
        ("next", "info", "aoi_uav"): ((2, 3, k), torch.float32),
        ("next", "info", "aoi_bs"): ((2, 3, k), torch.float32),
        ("next", "info", "delivered"): ((2, 3, k), torch.bool),
        ("next", "info", "uav_pos"): ((2, 3, m, 2), torch.float32),
        ("next", "info", "collisions"): ((2, 3, m), torch.bool),
    }
    for key, (shape, dtype) in expect.items():
        assert tuple(td[key].shape) == shape, key
        assert td[key].dtype == dtype, key
    assert o_u == 8 * k + 2 * m + 5 and o_b == k + 2 * m * l_ + 3 * m + 1
    assert env.cfg.state_dim == k * (9 + m) + 7 * m + 2 * m * l_ + 1 == 276
    # the action spec is bounded in [−1, 1]
    spec = env.full_action_spec["uav", "action"]
    assert float(spec.space.low.min()) == -1.0 and float(spec.space.high.max()) == 1.0


def test_truncation_after_episode_slots():
    env = make_env(batch_size=(2,), seed=0, episode_slots=7, num_devices=4, num_uavs=2)
    td = env.rollout(20, break_when_any_done=True)
    assert td.shape == (2, 7)
    assert td["next", "truncated"][:, -1].all() and not td["next", "truncated"][:, :-1].any()
    assert not td["next", "terminated"].any()


def test_observations_are_order_one():
    env = make_env(batch_size=(8,), seed=3)
    td = env.rollout(100)
    for key in (("next", "uav", "observation"), ("next", "bs", "observation")):
        x = td[key]
        assert torch.isfinite(x).all()
        assert x.abs().max() < 20.0, key


def test_group_map_names_every_agent_of_every_group():
    """TorchRL's multi-agent convention (BenchMARL reads it): one entry per group, its agents
    in the order of the group's agent dimension of every spec."""
    import uavmec

    env = uavmec.make_env(batch_size=(2,), num_uavs=3, num_devices=6)
    gm = env.group_map
    assert gm == {"uav": ["uav_0", "uav_1", "uav_2"], "bs": ["bs_0"]}
    for group, agents in gm.items():
        assert env.full_action_spec[group, "action"].shape[:2] == (2, len(agents))
        assert env.full_observation_spec[group, "observation"].shape[1] == len(agents)
        assert env.full_reward_spec[group, "reward"].shape[1] == len(agents)
    assert uavmec.make_env().group_map["uav"] == [f"uav_{i}" for i in range(5)]

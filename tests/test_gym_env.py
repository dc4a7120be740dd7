"""The Gymnasium facade (``uavmec.env.gym``, also ``uavmec.gym_env``): API conformance, spaces,
seeding, info, registration."""

from __future__ import annotations

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

from uavmec import make_env
from uavmec.env.config import ConfigError, EnvConfig
from uavmec.env.gym import ENV_ID, TwoHopAoIGymEnv, observation_bounds
from uavmec.policies import make_heuristic

SMALL = {"num_devices": 4, "num_uavs": 2, "episode_slots": 12}


def _gym_warnings(caught: list[warnings.WarningMessage]) -> list[str]:
    """Messages Gymnasium's logger emitted (they all carry ``WARN:``)."""
    return [str(w.message) for w in caught if "WARN:" in str(w.message)]


def test_importing_uavmec_registers_nothing_and_module_id_form_works() -> None:
    code = (
        "import gymnasium as gym, uavmec\n"
        f"assert {ENV_ID!r} not in gym.registry, 'import uavmec must not register'\n"
        f"env = gym.make('uavmec.gym_env:{ENV_ID}', num_devices=3, num_uavs=2)\n"
        "obs, _ = env.reset(seed=0)\n"
        "assert obs['uav'].shape == (2, env.unwrapped.cfg.uav_obs_dim)\n"
        "import uavmec.env.gym as new, uavmec.gym_env as old\n"
        "assert type(env.unwrapped) is new.TwoHopAoIGymEnv is old.TwoHopAoIGymEnv\n"
        "assert old.INFO_KEYS is new.INFO_KEYS and old.observation_bounds is new.observation_bounds\n"
        "print('ok')\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip().endswith("ok")


def test_check_env_passes_without_warnings() -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = gym.make(ENV_ID, **SMALL)
        check_env(env.unwrapped)  # via make: has a spec, so render modes are checked too
        env.reset(seed=3)  # the PassiveEnvChecker wrapper of make() checks these calls
        env.step(env.action_space.sample())
        env.close()
    assert _gym_warnings(caught) == []


def test_make_with_overrides_gives_the_right_spaces() -> None:
    env = gym.make(ENV_ID, num_devices=9, noma_users=1)
    cfg = env.unwrapped.cfg
    assert (cfg.num_devices, cfg.noma_users, cfg.num_uavs, cfg.hop2_subcarriers) == (9, 1, 5, 3)
    obs_space, act_space = env.observation_space, env.action_space
    assert isinstance(obs_space, gym.spaces.Dict) and isinstance(act_space, gym.spaces.Dict)
    assert set(obs_space.spaces) == {"uav", "bs", "state"}
    assert set(act_space.spaces) == {"uav", "bs"}
    assert obs_space["uav"].shape == (5, 8 * 9 + 2 * 5 + 5)
    assert obs_space["bs"].shape == (1, 9 + 2 * 5 * 3 + 3 * 5 + 1)
    assert obs_space["state"].shape == (cfg.state_dim,)
    torch_spec = env.unwrapped.torch_env.observation_spec
    for key, td_key in (("uav", ("uav", "observation")), ("bs", ("bs", "observation")),
                        ("state", "state")):
        assert obs_space[key].shape == tuple(torch_spec[td_key].shape), key
    assert act_space["uav"].shape == (5, 2 + 9 + 1 + 3 + 1)
    assert act_space["bs"].shape == (1, 5 * 3 + 5)
    for space in (*obs_space.values(), *act_space.values()):
        assert space.dtype == np.float32
    for space in act_space.values():
        assert np.all(space.low == -1.0) and np.all(space.high == 1.0)
    for space in obs_space.values():
        assert np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))
    obs, info = env.reset(seed=0)
    assert obs in obs_space
    assert all(obs[key].dtype == np.float32 for key in obs)
    assert info["t"] == 0


def test_bad_overrides_name_the_key() -> None:
    with pytest.raises(ConfigError) as err:
        gym.make(ENV_ID, num_uavs=2, noma_users=3)
    assert err.value.key == "noma_users"
    with pytest.raises(ConfigError) as err:
        TwoHopAoIGymEnv(num_drones=3)
    assert err.value.key == "num_drones"
    with pytest.raises(ValueError, match="render_mode"):
        TwoHopAoIGymEnv(render_mode="human")


def test_cfg_argument_and_overrides_combine() -> None:
    base = EnvConfig.from_dict({"num_devices": 6, "hop2_subcarriers": 2})
    env = TwoHopAoIGymEnv(cfg=base, num_uavs=3)
    assert (env.cfg.num_devices, env.cfg.hop2_subcarriers, env.cfg.num_uavs) == (6, 2, 3)
    assert base.num_uavs == 5  # the base config is not mutated


def test_full_episode_truncates_after_episode_slots() -> None:
    env = gym.make(ENV_ID, num_devices=4, num_uavs=2, episode_slots=7)
    env.action_space.seed(0)
    env.reset(seed=1)
    flags = []
    for step in range(1, 8):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        flags.append((terminated, truncated))
        assert info["t"] == step
        assert isinstance(reward, float) and np.isfinite(reward)
        assert type(terminated) is bool and type(truncated) is bool
    assert flags == [(False, False)] * 6 + [(False, True)]
    with pytest.raises(RuntimeError, match="reset"):
        env.unwrapped.step(env.action_space.sample())
    env.reset()  # a new episode runs again
    assert env.step(env.action_space.sample())[3] is False


def _trajectory(env: gym.Env, seed: int, actions: list[dict[str, np.ndarray]]
                ) -> list[dict[str, np.ndarray]]:
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        out.append(env.step(a)[0])
    return out


def test_same_seed_same_trajectory_and_matches_torch_env() -> None:
    env = TwoHopAoIGymEnv(**SMALL)
    env.action_space.seed(5)
    actions = [env.action_space.sample() for _ in range(8)]
    first = _trajectory(env, 11, actions)
    second = _trajectory(env, 11, actions)
    for a, b in zip(first, second):
        for key in ("uav", "bs", "state"):
            np.testing.assert_array_equal(a[key], b[key])
    other = env.reset(seed=12)[0]
    assert not np.array_equal(other["state"], first[0]["state"])
    # the unseeded reset after a seeded one continues the stream deterministically
    env.reset(seed=11)
    again_1 = env.reset()[0]
    env.reset(seed=11)
    again_2 = env.reset()[0]
    np.testing.assert_array_equal(again_1["state"], again_2["state"])
    assert not np.array_equal(again_1["state"], first[0]["state"])
    # the facade is the TorchRL env with batch (): same seed, same numbers
    td = make_env(seed=11, **SMALL).reset()
    np.testing.assert_array_equal(first[0]["state"], td["state"].numpy())
    np.testing.assert_array_equal(first[0]["uav"], td["uav", "observation"].numpy())


def test_splitmix64_rng_reaches_the_env() -> None:
    """``rng="splitmix64"``: reproducible, other numbers than the default, and the TorchRL
    env's with the same option (the facade passes it through)."""
    env = TwoHopAoIGymEnv(rng="splitmix64", **SMALL)
    env.action_space.seed(5)
    actions = [env.action_space.sample() for _ in range(6)]
    first, second = _trajectory(env, 11, actions), _trajectory(env, 11, actions)
    for a, b in zip(first, second):
        np.testing.assert_array_equal(a["state"], b["state"])
    default = _trajectory(TwoHopAoIGymEnv(**SMALL), 11, actions)
    assert not np.array_equal(default[0]["state"], first[0]["state"])
    td = make_env(seed=11, rng="splitmix64", **SMALL).reset()
    np.testing.assert_array_equal(first[0]["state"], td["state"].numpy())


def test_unseeded_first_reset_uses_np_random() -> None:
    a, b = TwoHopAoIGymEnv(**SMALL), TwoHopAoIGymEnv(**SMALL)
    a._np_random, _ = gym.utils.seeding.np_random(7)
    b._np_random, _ = gym.utils.seeding.np_random(7)
    np.testing.assert_array_equal(a.reset()[0]["state"], b.reset()[0]["state"])


def test_info_arrays_and_rewards() -> None:
    env = TwoHopAoIGymEnv(num_devices=5, num_uavs=3, episode_slots=30)
    cfg = env.cfg
    env.action_space.seed(2)
    _, info0 = env.reset(seed=4)
    infos = [info0]
    for _ in range(cfg.episode_slots):
        obs, reward, _, _, info = env.step(env.action_space.sample())
        assert obs in env.observation_space
        shapes = {"reward_uav": ((3,), np.float32), "aoi_uav": ((5,), np.float32),
                  "aoi_bs": ((5,), np.float32), "delivered": ((5,), np.bool_),
                  "uav_pos": ((3, 2), np.float32), "dev_pos": ((5, 2), np.float32),
                  "collisions": ((3,), np.bool_)}
        for key, (shape, dtype) in shapes.items():
            assert isinstance(info[key], np.ndarray), key
            assert info[key].shape == shape and info[key].dtype == dtype, key
        assert np.all(info["aoi_uav"] <= info["aoi_bs"])  # A^U ≤ A^B (SPEC §8)
        assert np.all(info["aoi_bs"] <= info["t"])
        np.testing.assert_allclose(reward, -info["aoi_bs"].mean() / cfg.reward_scale_slots,
                                   rtol=1e-5)
        assert np.all((info["uav_pos"] >= 0.0) & (info["uav_pos"] <= cfg.area_m))
        # per-UAV rewards: minus the age of their own devices, minus the collision penalty
        assert np.all(info["reward_uav"] <= -cfg.collision_penalty * info["collisions"] + 1e-6)
        infos.append(info)
    assert sum(int(i["delivered"].sum()) for i in infos[1:]) > 0  # tasks do get delivered
    for a, b in zip(infos, infos[1:]):  # fresh arrays every call: users keep them
        assert not np.shares_memory(a["dev_pos"], b["dev_pos"])


def test_actions_are_validated() -> None:
    env = TwoHopAoIGymEnv(**SMALL)
    env.reset(seed=0)
    good = env.action_space.sample()
    with pytest.raises(ValueError, match=r"action\['uav'\] must have shape \[2, 11\]"):
        env.step({"uav": np.zeros((2, 10), np.float32), "bs": good["bs"]})
    with pytest.raises(ValueError, match="'bs'"):
        env.step({"uav": good["uav"]})
    with pytest.raises(ValueError, match="NaN"):
        env.step({"uav": np.full((2, 11), np.nan, np.float32), "bs": good["bs"]})
    env.step({"uav": good["uav"].tolist(), "bs": good["bs"].astype(np.float64)})  # lists, f64 ok
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"layout": None})


@pytest.mark.parametrize("overrides", [
    {"num_devices": 6, "num_uavs": 3, "episode_slots": 50},
    {"num_devices": 5, "num_uavs": 2, "episode_slots": 40, "uav_compute": False,
     "noma_users": 1, "fading": False, "max_step_m": 20.0},
])
def test_observations_stay_inside_the_boxes(overrides: dict) -> None:
    """Long batched rollouts under random and greedy actions never leave the declared bounds."""
    cfg = EnvConfig.from_dict(overrides)
    bounds = observation_bounds(cfg)
    keys = {"uav": ("uav", "observation"), "bs": ("bs", "observation"), "state": "state"}
    for name in ("random", "greedy"):
        env = make_env(batch_size=(6,), seed=3, **overrides)
        with torch.no_grad():
            td = env.rollout(cfg.episode_slots, make_heuristic(name, cfg, seed=0),
                             break_when_any_done=False)
        for key, td_key in keys.items():
            lo, hi = bounds[key]
            for obs in (td[td_key], td["next", td_key]):
                x = obs.numpy()
                assert x.shape[2:] == lo.shape, key
                assert np.all(x >= lo) and np.all(x <= hi), (name, key)


def test_uav_at_bs_height_is_refused() -> None:
    # |h − H| < 1 m would make the hop-2 gain (and its observation bound) infinite
    with pytest.raises(ConfigError, match="uav_altitude_m"):
        EnvConfig.from_dict({"num_devices": 3, "num_uavs": 2, "uav_altitude_m": 25.0,
                             "bs_height_m": 25.0})


def test_render_rgb_array() -> None:
    env = gym.make(ENV_ID, render_mode="rgb_array", **SMALL)
    env.reset(seed=0)
    for _ in range(3):
        env.step(env.action_space.sample())
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.shape[0] > 100
    assert frame.std() > 5  # something was drawn
    plain = TwoHopAoIGymEnv(**SMALL)
    plain.reset(seed=0)
    assert plain.render() is None


def test_lean_step_matches_torch_env_and_compile_slot(request) -> None:
    """The facade's lean step gives the TorchRL env's numbers; compile_slot=True the same."""
    env = TwoHopAoIGymEnv(**SMALL)
    env.action_space.seed(3)
    actions = [env.action_space.sample() for _ in range(12)]
    torch_env = make_env(seed=21, **SMALL)
    td = torch_env.reset()
    env.reset(seed=21)
    for a in actions:
        td["uav", "action"] = torch.as_tensor(a["uav"])
        td["bs", "action"] = torch.as_tensor(a["bs"])
        nxt = torch_env.step(td)["next"]
        obs, reward, _, truncated, info = env.step(a)
        np.testing.assert_array_equal(obs["uav"], nxt["uav", "observation"].numpy())
        np.testing.assert_array_equal(obs["state"], nxt["state"].numpy())
        np.testing.assert_array_equal(info["aoi_bs"], nxt["info", "aoi_bs"].numpy())
        np.testing.assert_array_equal(info["reward_uav"], nxt["uav", "reward"].reshape(-1).numpy())
        assert reward == float(nxt["bs", "reward"].item())
        assert truncated == bool(nxt["truncated"].item())
        td = nxt
    request.getfixturevalue("needs_kernel")
    fast = TwoHopAoIGymEnv(compile_slot=True, **SMALL)
    for a, b in zip(_trajectory(env, 4, actions), _trajectory(fast, 4, actions)):
        for key in ("uav", "bs", "state"):
            np.testing.assert_allclose(a[key], b[key], rtol=1e-5, atol=1e-5)

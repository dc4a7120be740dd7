"""Bad input is refused with an error that names the offending field (SPEC §14)."""

from __future__ import annotations

import pytest
import torch

from uavmec import make_env
from uavmec.env.config import ConfigError, EnvConfig


@pytest.mark.parametrize("overrides, key", [
    ({"num_devices": 0}, "num_devices"),
    ({"num_uavs": 2, "noma_users": 3}, "noma_users"),
    ({"noma_users": 0}, "noma_users"),
    ({"offload_ratio": 1.5}, "offload_ratio"),
    ({"output_ratio": -0.1}, "output_ratio"),
    ({"hop2_subcarriers": -1}, "hop2_subcarriers"),
    ({"hop1_subcarriers": 2.5}, "hop1_subcarriers"),
    ({"task_data_kb": [50, 20]}, "task_data_kb"),
    ({"task_cycles": [0, 10]}, "task_cycles"),
    ({"area_m": float("nan")}, "area_m"),
    ({"uav_compute": "yes"}, "uav_compute"),
    ({"num_devise": 3}, "num_devise"),
    ({"num_devices": 2, "layout": {"devices": [[1, 1]]}}, "layout.devices"),
    ({"layout": {"uavs": [[1, 1], [2, 2], [50, 50], [90, 90], [150, 150]]}}, "layout.uavs"),
    ({"layout": {"uavs": [[1, 1], [30, 30], [60, 60], [90, 90], [250, 150]]}}, "layout.uavs"),
    ({"layout": {"drones": []}}, "layout.drones"),
])
def test_bad_config_names_the_key(overrides, key):
    with pytest.raises(ConfigError) as err:
        EnvConfig.from_dict(overrides)
    assert err.value.key == key
    assert f"`{key}`" in str(err.value)
    with pytest.raises(ConfigError):
        make_env(**overrides)


def test_wrong_action_shape_is_refused():
    env = make_env(batch_size=(2,), seed=0)
    td = env.reset()
    td["uav", "action"] = torch.zeros(2, 5, 21)
    td["bs", "action"] = torch.zeros(2, 1, 20)
    with pytest.raises(ValueError, match=r"\('uav', 'action'\)"):
        env.step(td)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), float("-inf")])
@pytest.mark.parametrize("group", ["uav", "bs"])
def test_non_finite_action_is_refused(value, group):
    env = make_env(batch_size=(2,), seed=0)
    td = env.reset()
    td["uav", "action"] = torch.zeros(2, 5, 22)
    td["bs", "action"] = torch.zeros(2, 1, 20)
    td[group, "action"][1, 0, 3] = value
    with pytest.raises(ValueError, match=rf"\('{group}', 'action'\) contains NaN"):
        env.step(td)


def test_huge_finite_action_is_accepted():
    """The finiteness check must not confuse large finite values with infinities."""
    env = make_env(batch_size=(2,), seed=0)
    td = env.reset()
    td["uav", "action"] = torch.full((2, 5, 22), 3e38)
    td["bs", "action"] = torch.full((2, 1, 20), -3e38)
    env.step(td)


def test_step_before_reset_is_refused():
    env = make_env(seed=0)
    td = env.full_action_spec.zero()
    with pytest.raises(RuntimeError, match="reset"):
        env._step(td)


def test_uav_at_bs_height_is_refused():
    with pytest.raises(ConfigError) as err:
        EnvConfig.from_dict({"uav_altitude_m": 25.0, "bs_height_m": 25.0})
    assert err.value.key == "uav_altitude_m"

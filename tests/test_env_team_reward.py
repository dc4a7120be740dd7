"""``env.uav_reward``: the Voronoi (local, default) and the team UAV reward (SPEC §9)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf
from torchrl.envs.utils import check_env_specs

from uavmec import make_env
from uavmec.env.config import ConfigError, EnvConfig
from uavmec.sweeps import runs as R

ROOT = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------------ worked by hand
def _three_uavs(uav_reward: str | None = None):
    """UAV 0 hovers over device 0 (the period-4 sawtooth of test_env_handworked: 20 KB,
    λC = 1.5e6 cycles: upload, UAV, forward, BS one slot each); devices 1 and 2 are out of
    every UAV's 10 m coverage, so their A^U = t + 1. UAVs 1 and 2, 12 m apart, fly toward
    each other: the proposals (2 m each) are 8 m < D_min = 10 m apart, so both are blocked
    and revert every slot. Voronoi cells: V_0 = {0, 1}, V_1 = {2}, V_2 = ∅."""
    extra = {} if uav_reward is None else {"uav_reward": uav_reward}
    env = make_env(seed=0, num_uavs=3, num_devices=3, hop1_subcarriers=1, hop2_subcarriers=1,
                   noma_users=1, fading=False, task_cycles=[3e6, 3e6], task_data_kb=[20, 20],
                   coverage_radius_m=10.0,
                   layout={"devices": [[100.0, 100.0], [10.0, 10.0], [150.0, 150.0]],
                           "uavs": [[100.0, 100.0], [150.0, 100.0], [162.0, 100.0]]},
                   **extra)
    return env


def _drive(env, steps: int):
    c = env.cfg
    act = torch.ones(c.num_uavs, c.uav_action_dim)
    act[:, :2] = 0.0
    act[1, 0], act[2, 0] = 1.0, -1.0  # UAV 1 → +x, UAV 2 → −x: toward each other
    td = env.reset()
    out = []
    for _ in range(steps):
        td["uav", "action"] = act.clone()
        td["bs", "action"] = torch.ones(1, c.bs_action_dim)
        td = env.step(td)["next"]
        out.append(td)
    return out


STEPS = 8
# A(t + 1) reported after step t, ages 0 at reset: device 0 served every 4 slots
AOI_0 = [1, 2, 3, 4, 1, 2, 3, 4]
AOI_FAR = [t + 1 for t in range(STEPS)]
BLOCKED = [False, True, True]


def test_team_rewards_worked_by_hand():
    env = _three_uavs("team")
    a, pen = env.cfg.reward_scale_slots, env.cfg.collision_penalty
    assert (a, pen) == (10.0, 0.1)
    for t, td in enumerate(_drive(env, STEPS)):
        aoi = td["info", "aoi_uav"]
        assert aoi.tolist() == [AOI_0[t], AOI_FAR[t], AOI_FAR[t]], t
        assert td["info", "collisions"].tolist() == BLOCKED, t
        assert td["info", "uav_pos"].tolist() == [[100, 100], [150, 100], [162, 100]], t
        r = td["uav", "reward"].squeeze(-1)
        # by hand: every UAV averages all three devices
        mean = (AOI_0[t] + 2 * AOI_FAR[t]) / 3
        want = [-mean / a - pen * b for b in BLOCKED]
        assert r.tolist() == pytest.approx(want, abs=1e-6), t
        # the SPEC formula on what the env reports
        formula = -aoi.mean() / a - pen * td["info", "collisions"].float()
        assert torch.allclose(r, formula, atol=1e-6), t
    # literal values: step 0 all A^U = 1 → −0.1 (blocked: −0.2); step 4 A^U = (1, 5, 5)
    steps = _drive(_three_uavs("team"), 5)
    assert steps[0]["uav", "reward"].squeeze(-1).tolist() == pytest.approx([-0.1, -0.2, -0.2])
    assert steps[4]["uav", "reward"].squeeze(-1).tolist() == pytest.approx(
        [-11 / 30, -11 / 30 - 0.1, -11 / 30 - 0.1])


def test_voronoi_rewards_worked_by_hand_and_differ_from_team():
    team = _drive(_three_uavs("team"), STEPS)
    voronoi = _drive(_three_uavs("voronoi"), STEPS)
    default = _drive(_three_uavs(), STEPS)
    for t in range(STEPS):
        r_v = voronoi[t]["uav", "reward"].squeeze(-1)
        a0, af = AOI_0[t], AOI_FAR[t]
        # V_0 = {0, 1}; V_1 = {2}; V_2 = ∅ → all devices
        want = [-(a0 + af) / 20, -af / 10 - 0.1, -(a0 + 2 * af) / 30 - 0.1]
        assert r_v.tolist() == pytest.approx(want, abs=1e-6), t
        assert torch.equal(default[t]["uav", "reward"], voronoi[t]["uav", "reward"]), t
        # the reward changes nothing else
        for key in (("info", "aoi_uav"), ("info", "aoi_bs"), ("bs", "reward"), ("info", "uav_pos"),
                    ("uav", "observation"), ("bs", "observation"), "state"):
            assert torch.equal(team[t][key], voronoi[t][key]), (t, key)
    # equal while every age is equal (t < 4), different once device 0 is served
    for t in range(STEPS):
        same = torch.allclose(team[t]["uav", "reward"], voronoi[t]["uav", "reward"], atol=1e-6)
        assert same == (t < 4), t
    assert voronoi[4]["uav", "reward"].squeeze(-1).tolist() == pytest.approx(
        [-0.3, -0.6, -11 / 30 - 0.1])


# ------------------------------------------------------------------ random rollouts
def _random_steps(uav_reward: str, batch: int = 4, steps: int = 12, **extra):
    env = make_env(batch_size=(batch,), seed=7, num_uavs=4, num_devices=9, min_separation_m=30.0,
                   max_step_m=8.0, area_m=120.0, uav_reward=uav_reward, **extra)
    c = env.cfg
    gen = torch.Generator().manual_seed(11)
    td = env.reset()
    out = []
    for _ in range(steps):
        td["uav", "action"] = torch.rand(batch, c.num_uavs, c.uav_action_dim, generator=gen) * 2 - 1
        td["bs", "action"] = torch.rand(batch, 1, c.bs_action_dim, generator=gen) * 2 - 1
        td = env.step(td)["next"]
        out.append(td.clone())
    return env, torch.stack(out, 1)


def test_team_reward_formula_and_equal_rewards_on_random_rollout():
    env, td = _random_steps("team")
    c = env.cfg
    info = td["info"]
    r = td["uav", "reward"].squeeze(-1)  # [B, T, M]
    blocked = info["collisions"]
    assert blocked.any() and (~blocked).all(-1).any(), "want slots with and without collisions"
    want = (-info["aoi_uav"].mean(-1, keepdim=True) / c.reward_scale_slots
            - c.collision_penalty * blocked.float())
    assert torch.allclose(r, want, atol=1e-6)
    # nobody blocked → every UAV gets the same reward
    free = ~blocked.any(-1)
    assert torch.equal(r[free], r[free][..., :1].expand_as(r[free]))
    # unblocked UAVs share one reward, blocked ones are exactly the penalty below it
    base = r + c.collision_penalty * blocked.float()
    assert torch.allclose(base, base[..., :1].expand_as(base), atol=1e-6)
    # the same actions under the Voronoi reward: same dynamics, different UAV rewards
    _, td_v = _random_steps("voronoi")
    assert torch.equal(td_v["info", "aoi_uav"], info["aoi_uav"])
    assert torch.equal(td_v["bs", "reward"], td["bs", "reward"])
    assert not torch.allclose(td_v["uav", "reward"], td["uav", "reward"], atol=1e-4)


@pytest.mark.parametrize("batch", [(), (4,)])
def test_check_env_specs_with_team(batch):
    env = make_env(batch_size=batch, seed=0, num_devices=6, num_uavs=3, uav_reward="team")
    check_env_specs(env, seed=None)


# ------------------------------------------------------------------ default and reference
def test_default_is_voronoi():
    assert EnvConfig().uav_reward == "voronoi"
    assert make_env(num_devices=3, num_uavs=2).cfg.uav_reward == "voronoi"
    paper = OmegaConf.load(ROOT / "conf" / "env" / "paper.yaml")
    assert paper.uav_reward == "voronoi"
    assert EnvConfig.from_dict(OmegaConf.to_container(paper)) == EnvConfig()


def _trace_matches(trace, **extra) -> bool:
    env = make_env(seed=123, **trace["config"], **extra)
    td = env.reset()
    ok = True
    for step in trace["steps"]:
        td["uav", "action"] = torch.tensor(step["uav_action"], dtype=torch.float32)
        td["bs", "action"] = torch.tensor(step["bs_action"], dtype=torch.float32).reshape(1, -1)
        out = env.step(td)["next"]
        assert torch.equal(out["info", "aoi_uav"], torch.tensor(step["aoi_uav"]).float())
        ok &= torch.allclose(out["uav", "reward"].squeeze(-1),
                             torch.tensor(step["reward_uav"]).float(), atol=1e-5)
        td = out
    return bool(ok)


def test_reference_trace_is_the_voronoi_reward(reference_cases):
    trace = reference_cases["trace"]
    assert "uav_reward" not in trace["config"]
    assert _trace_matches(trace)
    assert _trace_matches(trace, uav_reward="voronoi")
    assert not _trace_matches(trace, uav_reward="team")  # the trace tells the two apart


# ------------------------------------------------------------------ round trip and refusals
def test_round_trip():
    cfg = EnvConfig.from_dict({"uav_reward": "team"})
    assert cfg.uav_reward == "team" and cfg.to_dict()["uav_reward"] == "team"
    assert EnvConfig.from_dict(cfg.to_dict()) == cfg
    assert cfg.replace(uav_reward="voronoi") == EnvConfig()
    assert EnvConfig().replace(uav_reward="team") == cfg


@pytest.mark.parametrize("value", ["x", "Voronoi", "local", "", 1, None, True, ["team"]])
def test_bad_uav_reward_names_the_key(value):
    with pytest.raises(ConfigError) as err:
        EnvConfig.from_dict({"uav_reward": value})
    assert err.value.key == "uav_reward"
    assert str(err.value) == (f"invalid config `uav_reward`: must be one of voronoi, team, "
                              f"got {value!r}")
    with pytest.raises(ConfigError, match="`uav_reward`"):
        make_env(uav_reward=value)
    with pytest.raises(ConfigError, match="`uav_reward`"):
        EnvConfig().replace(uav_reward=value)


TINY = ["env.num_devices=4", "env.num_uavs=2", "env.episode_slots=12", "profile=smoke",
        "profile.eval_episodes=2"]


def test_sweep_configs_carry_uav_reward():
    base = R.expand(["algo=frl", *TINY])[0]
    team = R.expand(["algo=frl", *TINY, "env.uav_reward=team"])[0]
    assert base.spec.env.uav_reward == "voronoi" and team.spec.env.uav_reward == "team"
    assert team.key != base.key
    assert R.expand(["algo=frl", *TINY, "env.uav_reward=voronoi"])[0].key == base.key
    with pytest.raises(ConfigError) as err:
        R.expand(["algo=frl", *TINY, "env.uav_reward=bogus"])
    assert err.value.key == "env.uav_reward"
    assert "invalid config `env.uav_reward`: must be one of voronoi, team, got 'bogus'" \
        in str(err.value)


def test_bad_uav_reward_is_refused_by_the_cli_before_work(tmp_path):
    env = dict(os.environ, WANDB_MODE="disabled", HYDRA_FULL_ERROR="0")
    run = subprocess.run([sys.executable, "-m", "uavmec.train", "env.uav_reward=bogus",
                          f"run_dir={tmp_path}"], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=60)
    assert run.returncode != 0
    assert "invalid config `env.uav_reward`: must be one of voronoi, team, got 'bogus'" \
        in run.stderr
    assert "Traceback" not in run.stderr + run.stdout
    assert not (tmp_path / "checkpoints").exists()

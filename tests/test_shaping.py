"""``learning.shaping=coverage``: potential-based shaping F = γΦ(s') − Φ(s) of the training
rewards, a TorchRL transform of the training env (:class:`uavmec.env.shaping.CoverageShaping`)."""

from __future__ import annotations

import pytest
import torch

from uavmec import make_env
from uavmec.cli import UsageError
from uavmec.env.config import ConfigError, EnvConfig
from uavmec.env.shaping import CoverageShaping, coverage_potential, shaping_reward, with_shaping
from uavmec.policies import make_heuristic
from uavmec.sweeps import runs as R
from uavmec.training.loop import learning_env, shaping_options, training_env_config


def test_potential_worked_by_hand():
    # devices at (0, 0) and (30, 40); UAVs at (0, 0) and (100, 0): nearest distances 0 and 50 m
    uav = torch.tensor([[0.0, 0.0], [100.0, 0.0]])
    dev = torch.tensor([[0.0, 0.0], [30.0, 40.0]])
    phi = coverage_potential(uav, dev, scale=2.0, radius_m=50.0)
    assert phi.item() == pytest.approx(-2.0 * (0 + 50) / 2 / 50)  # −1
    # UAV 0 moves 2 m toward device 1 (along (0.6, 0.8)): distances 2 and 48
    nxt = torch.tensor([[1.2, 1.6], [100.0, 0.0]])
    f = shaping_reward(uav, dev, nxt, dev, scale=2.0, radius_m=50.0, gamma=0.9)
    assert f.item() == pytest.approx(0.9 * (-2.0 * (2 + 48) / 2 / 50) - (-1.0))  # +0.1


def test_potential_batched_shapes():
    uav, dev = torch.rand(3, 4, 5, 2) * 200, torch.rand(3, 4, 15, 2) * 200
    assert coverage_potential(uav, dev, scale=1.0, radius_m=60.0).shape == (3, 4)


def _rollouts(scale: float, gamma: float, steps: int = 45, **env):
    """A greedy rollout of the plain env and of the same env with the transform, one seed;
    episodes of 20 slots, so the rollout crosses two auto-resets."""
    out = {}
    for shaping in ("none", "coverage"):
        base = make_env(batch_size=(4,), seed=3, episode_slots=20, **env)
        shaped = with_shaping(base, shaping, scale=scale, gamma=gamma)
        out[shaping] = shaped.rollout(steps, make_heuristic("greedy", base.cfg),
                                      break_when_any_done=False)
    return out["none"], out["coverage"], base.cfg


@pytest.mark.parametrize("scale", [0.5, 3.0])
def test_transform_adds_the_old_in_env_f_and_leaves_aoi(scale):
    """Same seed, same greedy rollout: every agent's reward is the plain one plus exactly the
    F the env added itself before the transform (``shaping_reward`` of the positions before
    and after each slot, auto-resets included); ages, positions, observations unchanged."""
    a, b, cfg = _rollouts(scale, 0.95)
    for key in (("info", "aoi_bs"), ("info", "aoi_uav"), ("info", "uav_pos"),
                ("uav", "observation"), ("bs", "observation"), "state", "done"):
        assert torch.equal(a["next", key], b["next", key]), key
    f = shaping_reward(a["info", "uav_pos"], a["info", "dev_pos"], a["next", "info", "uav_pos"],
                       a["next", "info", "dev_pos"], scale=scale, radius_m=cfg.coverage_radius_m,
                       gamma=0.95)  # [4, 45]
    assert bool((f != 0).all())
    for group in ("uav", "bs"):
        want = a["next", group, "reward"] + f[..., None, None]
        assert torch.equal(b["next", group, "reward"], want), group
    # greedy flies toward its devices: the move part of F is positive on average
    r = cfg.coverage_radius_m
    phi0 = coverage_potential(a["info", "uav_pos"], a["info", "dev_pos"], scale=scale, radius_m=r)
    phi1 = coverage_potential(a["next", "info", "uav_pos"], a["next", "info", "dev_pos"],
                              scale=scale, radius_m=r)
    assert (phi1 - phi0).mean() > 0


def test_shaping_none_is_the_plain_env_bit_for_bit():
    cfg = EnvConfig(episode_slots=20)
    options = {"shaping": "none", "shaping_scale": 3.0, "gamma": 0.9}
    env = learning_env(cfg, "none", options, num_envs=3, seed=7, device="cpu")
    assert type(env).__name__ == "TwoHopAoIEnv"
    plain = make_env(batch_size=(3,), seed=7, episode_slots=20)
    policy = make_heuristic("random", cfg, seed=1)
    a = plain.rollout(30, policy, break_when_any_done=False)
    b = env.rollout(30, make_heuristic("random", cfg, seed=1), break_when_any_done=False)
    assert (a == b).all()


def test_shaping_telescopes_over_an_episode():
    """Σ_t γ^t F_t = γ^T Φ(s_T) − Φ(s_0): the shaped return differs by a state term only."""
    plain = make_env(batch_size=(2,), seed=5)
    env = with_shaping(make_env(batch_size=(2,), seed=5), "coverage", scale=1.0, gamma=0.9)
    td = env.rollout(20, make_heuristic("random", plain.cfg, seed=1), break_when_any_done=False)
    tp = plain.rollout(20, make_heuristic("random", plain.cfg, seed=1),
                       break_when_any_done=False)
    f = (td["next", "bs", "reward"] - tp["next", "bs", "reward"]).reshape(2, 20)
    disc = 0.9 ** torch.arange(20.0)
    r = plain.cfg.coverage_radius_m
    phi0 = coverage_potential(td["info", "uav_pos"][:, 0], td["info", "dev_pos"][:, 0],
                              scale=1.0, radius_m=r)
    phi_t = coverage_potential(td["next", "info", "uav_pos"][:, -1],
                               td["next", "info", "dev_pos"][:, -1], scale=1.0, radius_m=r)
    torch.testing.assert_close((f * disc).sum(-1), 0.9 ** 20 * phi_t - phi0, atol=1e-4, rtol=0)


def test_training_env_shapes_with_the_runs_gamma_and_keeps_the_prior():
    options = {"shaping": "coverage", "shaping_scale": 2.0, "gamma": 0.9}
    env = learning_env(EnvConfig(), "greedy", options, num_envs=2, seed=0, device="cpu")
    shaping = [t for t in env.transform if isinstance(t, CoverageShaping)]
    assert len(shaping) == 1 and (shaping[0].scale, shaping[0].gamma) == (2.0, 0.9)
    assert shaping[0].radius_m == EnvConfig().coverage_radius_m
    assert env.rollout(2)["next", "uav", "prior_action"].shape == (2, 2, 5, 22)


def test_bad_shaping_names_the_field():
    for bad in ("bogus", "env", 3):
        with pytest.raises(UsageError, match="learning.shaping"):
            shaping_options({"shaping": bad})
    for bad in (-1.0, float("nan"), "env", True):
        with pytest.raises(UsageError, match="learning.shaping_scale"):
            shaping_options({"shaping": "coverage", "shaping_scale": bad})
    assert shaping_options({}) == {"shaping": "none", "shaping_scale": 1.0}
    assert shaping_options({"shaping": "coverage", "shaping_scale": 2}) == {
        "shaping": "coverage", "shaping_scale": 2.0}
    # refused when the run is expanded, before anything runs
    with pytest.raises(UsageError, match="learning.shaping"):
        R.expand(["algo=frl", "profile=smoke", "learning.shaping=distance"])[0].spec.key


def test_shaping_is_no_env_key():
    """The env never shapes: ``shaping`` other than ``none`` is refused, naming where it went;
    an older record's or checkpoint's keys at no shaping are read as the env they were."""
    assert not {"shaping", "shaping_scale", "shaping_gamma"} & set(EnvConfig().to_dict())
    with pytest.raises(ConfigError, match="learning.shaping"):
        EnvConfig.from_dict(shaping="coverage")
    assert EnvConfig.from_dict(shaping="none", shaping_scale=3.0, shaping_gamma=0.9) == EnvConfig()
    assert training_env_config(EnvConfig(), {"shaping": "coverage"}) == EnvConfig()


def test_training_shapes_what_it_learns_from_and_evaluation_never_shapes(tmp_path):
    """Two runs that differ only in ``learning.shaping`` and make no update: the same
    collected episodes (ages) with shaped returns, the same evaluations, unshaped."""
    from uavmec.training.loop import Profile, train

    cfg = EnvConfig(num_devices=4, num_uavs=2, hop1_subcarriers=2, hop2_subcarriers=2,
                    episode_slots=25)
    profile = Profile.from_dict({
        "name": "tiny", "net": {"actor_hidden": [8], "local_critic_hidden": [8],
                                "global_critic_hidden": [8], "activation": "relu"},
        "num_envs": 2, "steps_per_iter": 25, "iterations": 2, "warmup_iters": 2,
        "updates_per_iter": 1, "batch_size": 8, "buffer_size": 1000, "tau": 0.01,
        "noise": {"sigma_init": 0.3, "sigma_end": 0.05}, "eval_every": 1, "eval_episodes": 2,
        "checkpoint_every": 2})
    out = {s: train(cfg, algo={"name": "maddpg", "shaping": s, "shaping_scale": 2.0,
                               "prefill_greedy": 1}, profile=profile, seed=1,
                    run_dir=tmp_path / s, progress=False) for s in ("none", "coverage")}
    plain, shaped = out["none"], out["coverage"]
    assert (shaped["options"]["shaping"], shaped["options"]["shaping_scale"]) == ("coverage", 2.0)
    assert plain["options"]["shaping"] == "none"
    assert [e["aoi_bs"] for e in plain["history"]["eval"]] == [
        e["aoi_bs"] for e in shaped["history"]["eval"]]
    assert [e["reward_bs"] for e in plain["history"]["eval"]] == [
        e["reward_bs"] for e in shaped["history"]["eval"]]
    assert plain["final"]["aoi_bs"] == shaped["final"]["aoi_bs"]
    returns = [[r["bs"] for r in o["history"]["train_rewards"]] for o in (plain, shaped)]
    assert len(returns[0]) == 2 and returns[0] != returns[1]

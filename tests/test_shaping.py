"""``algo.shaping=coverage``: potential-based shaping F = γΦ(s') − Φ(s) of the training rewards."""

from __future__ import annotations

import math

import pytest
import torch

from uavmec import make_env
from uavmec.env.config import ConfigError, EnvConfig
from uavmec.env.shaping import coverage_potential, shaping_reward
from uavmec.cli import UsageError
from uavmec.policies import make_heuristic
from uavmec.training.loop import training_env_config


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


@pytest.mark.parametrize("scale", [0.5, 3.0])
def test_env_adds_exactly_f_and_leaves_aoi(scale):
    """Same seed, same greedy rollout: rewards differ by F, ages and positions not at all."""
    out = {}
    for shaping in ("none", "coverage"):
        env = make_env(batch_size=(4,), seed=3, shaping=shaping, shaping_scale=scale,
                       shaping_gamma=0.95)
        out[shaping] = env.rollout(30, make_heuristic("greedy", env.cfg), break_when_any_done=False)
    a, b = out["none"], out["coverage"]
    assert torch.equal(a["next", "info", "aoi_bs"], b["next", "info", "aoi_bs"])
    assert torch.equal(a["next", "info", "uav_pos"], b["next", "info", "uav_pos"])
    r = a["next", "info", "uav_pos"].new_tensor(env.cfg.coverage_radius_m)
    phi0 = coverage_potential(a["info", "uav_pos"], a["info", "dev_pos"], scale=scale, radius_m=r)
    phi1 = coverage_potential(a["next", "info", "uav_pos"], a["next", "info", "dev_pos"],
                              scale=scale, radius_m=r)
    f = 0.95 * phi1 - phi0  # [4, 30]
    for group in ("uav", "bs"):
        diff = b["next", group, "reward"] - a["next", group, "reward"]  # [4, 30, n, 1]
        torch.testing.assert_close(diff, f[..., None, None].expand_as(diff), atol=1e-5, rtol=0)
    # greedy flies toward its devices: the move part of F is positive on average
    assert (phi1 - phi0).mean() > 0


def test_shaping_telescopes_over_an_episode():
    """Σ_t γ^t F_t = γ^T Φ(s_T) − Φ(s_0): the shaped return differs by a state term only."""
    env = make_env(batch_size=(2,), seed=5, shaping="coverage", shaping_scale=1.0,
                   shaping_gamma=0.9)
    plain = make_env(batch_size=(2,), seed=5)
    td = env.rollout(20, make_heuristic("random", env.cfg, seed=1), break_when_any_done=False)
    tp = plain.rollout(20, make_heuristic("random", env.cfg, seed=1), break_when_any_done=False)
    f = (td["next", "bs", "reward"] - tp["next", "bs", "reward"]).reshape(2, 20)
    disc = 0.9 ** torch.arange(20.0)
    r = env.cfg.coverage_radius_m
    phi0 = coverage_potential(td["info", "uav_pos"][:, 0], td["info", "dev_pos"][:, 0],
                              scale=1.0, radius_m=r)
    phi_t = coverage_potential(td["next", "info", "uav_pos"][:, -1],
                               td["next", "info", "dev_pos"][:, -1], scale=1.0, radius_m=r)
    torch.testing.assert_close((f * disc).sum(-1), 0.9 ** 20 * phi_t - phi0, atol=1e-4, rtol=0)


def test_bad_shaping_names_the_field():
    with pytest.raises(ConfigError, match="shaping"):
        EnvConfig.from_dict(shaping="distance")
    with pytest.raises(ConfigError, match="shaping_scale"):
        EnvConfig.from_dict(shaping="coverage", shaping_scale=-1.0)
    with pytest.raises(UsageError, match="learning.shaping"):
        training_env_config(EnvConfig(), {"shaping": "bogus"})


def test_training_env_takes_the_learners_gamma():
    cfg = training_env_config(EnvConfig(), {"shaping": "coverage", "shaping_scale": 2.0,
                                            "gamma": 0.9})
    assert (cfg.shaping, cfg.shaping_scale, cfg.shaping_gamma) == ("coverage", 2.0, 0.9)
    assert training_env_config(EnvConfig(), {"shaping": "coverage"}).shaping_gamma == 0.99
    assert training_env_config(EnvConfig(), {}).shaping == "none"
    assert not math.isnan(cfg.shaping_gamma)

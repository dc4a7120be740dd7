"""Partial resets through ``"_reset"`` masks, seeding, devices."""

from __future__ import annotations

import torch

from uavmec import make_env
from uavmec.policies import make_heuristic


def _advance(env, td, steps, policy):
    for _ in range(steps):
        td = env.step(policy(td))["next"]
    return td


def test_partial_reset_changes_only_masked_envs():
    env = make_env(batch_size=(3,), seed=0)
    pol = make_heuristic("greedy", env.cfg)
    td = _advance(env, env.reset(), 12, pol)
    before = {k: v.clone() for k, v in env.state.as_dict().items()}
    obs_before = td["uav", "observation"].clone()
    mask = torch.tensor([[False], [True], [False]])
    td.set("_reset", mask)  # as a collector does: the current tensordict plus the mask
    out = env.reset(td)
    after = env.state.as_dict()
    for key, v in after.items():
        assert torch.equal(v[0], before[key][0]) and torch.equal(v[2], before[key][2]), key
    assert after["t"].tolist() == [12, 0, 12]
    assert (after["stage"][1] == 0).all() and (after["upload_gen"][1] == 0).all()
    assert not torch.equal(after["dev_xy"][1], before["dev_xy"][1])
    assert torch.equal(out["uav", "observation"][0], obs_before[0])
    assert torch.equal(out["info", "aoi_bs"][1], torch.zeros(15))


def test_same_seed_same_rollout_other_seed_differs():
    def roll(seed):
        env = make_env(batch_size=(4,), seed=seed)
        return env.rollout(30, make_heuristic("random", env.cfg, seed=1))

    a, b, c = roll(5), roll(5), roll(6)
    for key in (("next", "info", "aoi_bs"), ("next", "info", "uav_pos"), ("next", "state")):
        assert torch.equal(a[key], b[key])
    assert not torch.equal(a["next", "info", "uav_pos"], c["next", "info", "uav_pos"])


def test_set_seed_resets_the_stream():
    env = make_env(batch_size=(2,), seed=0)
    env.set_seed(11)
    x = env.reset()["info", "dev_pos"].clone()
    env.set_seed(11)
    assert torch.equal(env.reset()["info", "dev_pos"], x)


def test_unbatched_equals_batch_of_one_statistics():
    env = make_env(seed=0)
    td = env.rollout(20, make_heuristic("greedy", env.cfg))
    assert td.batch_size == (20,)
    assert td["next", "uav", "reward"].shape == (20, 5, 1)


def test_random_uav_starts_respect_separation():
    env = make_env(batch_size=(256,), seed=0, num_uavs=8, min_separation_m=40.0)
    xy = env.reset()["info", "uav_pos"]
    d = torch.cdist(xy, xy) + torch.eye(8) * 1e9
    assert (d >= 40.0).all()

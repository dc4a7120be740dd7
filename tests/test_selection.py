"""Model selection by validation episodes (``learning.validation_every``, issue 26): the
validation episodes are their own seed stream, never the evaluation's or the training's, and
the run's final evaluation — and ``uavmec.evaluate policy=checkpoint`` — uses the actors
that validated best."""

from __future__ import annotations

import pytest
import torch

from uavmec.env.config import EnvConfig
from uavmec.env.two_hop import TwoHopAoIEnv
from uavmec.errors import UsageError
from uavmec.training.checkpoints import load_checkpoint, restore_learner
from uavmec.training.evaluation import evaluate_policy
from uavmec.training.learner import make_learner
from uavmec.training.loop import Profile, train
from uavmec.training.selection import (SEED_RANGE, ModelSelection, selected_actors,
                                       validation_seed)

from test_training import SMOKE, TINY_ENV

DEFAULT_OFFSET = 1_000_003  # conf/train.yaml's eval_seed_offset


def test_validation_seeds_are_never_a_training_or_evaluation_seed() -> None:
    """Over every run seed below SEED_RANGE the three seed sets are disjoint: the seeds are
    monotone in the run seed, so comparing the ranges' ends covers every pair."""
    lo, hi = 0, SEED_RANGE - 1
    train_seeds = (lo, hi)
    eval_seeds = (lo + DEFAULT_OFFSET, hi + DEFAULT_OFFSET)
    val_seeds = (validation_seed(lo, eval_seed_offset=DEFAULT_OFFSET),
                 validation_seed(hi, eval_seed_offset=DEFAULT_OFFSET))
    assert validation_seed(7, eval_seed_offset=DEFAULT_OFFSET) - 7 == val_seeds[0]
    ranges = sorted([train_seeds, eval_seeds, val_seeds])
    for (_, end), (start, _) in zip(ranges, ranges[1:]):
        assert end < start, ranges


def test_validation_episodes_differ_from_the_evaluation_episodes() -> None:
    """The same run seed's validation and evaluation envs start from different episodes."""
    cfg = EnvConfig.from_dict(TINY_ENV)
    seed = 3
    ev = TwoHopAoIEnv(cfg, batch_size=(4,), seed=seed + DEFAULT_OFFSET).reset()
    va = TwoHopAoIEnv(cfg, batch_size=(4,),
                      seed=validation_seed(seed, eval_seed_offset=DEFAULT_OFFSET)).reset()
    again = TwoHopAoIEnv(cfg, batch_size=(4,), seed=seed + DEFAULT_OFFSET).reset()
    key = "state"
    assert torch.equal(ev[key], again[key])          # a seed is its episodes
    for b in range(4):                               # no validation episode is an evaluation one
        for c in range(4):
            assert not torch.equal(va[key][b], ev[key][c])


def test_an_offset_that_makes_validation_the_evaluation_is_refused() -> None:
    offset = validation_seed(0, eval_seed_offset=DEFAULT_OFFSET)
    with pytest.raises(UsageError, match="eval_seed_offset"):
        validation_seed(5, eval_seed_offset=offset)


def test_selection_keeps_the_best_actors_and_restores_them_exactly() -> None:
    learner = make_learner("maddpg", EnvConfig.from_dict(TINY_ENV), net=SMOKE["net"], seed=0)
    sel = ModelSelection(learner, every=2, episodes=4, seed=11, last_iteration=9)
    assert not sel.due(2)                            # no actor update yet: nothing to select
    learner.actor_updates = 1
    assert [i for i in range(1, 10) if sel.due(i)] == [2, 4, 6, 8, 9]
    scores = iter([20.0, 14.0, 17.0])                # the second validation is the best
    states = []
    for it in (2, 4, 6):
        with torch.no_grad():
            for p in learner.loss.actor_parameters():
                p.add_(0.1 * torch.randn_like(p))
        states.append(learner.actor_state())
        sel.validate(it, lambda n, s: {"aoi_bs": next(scores), "aoi_uav": 0.0})
    assert sel.select() == 4
    now = learner.actor_state()
    assert all(torch.equal(now[k], states[1][k]) for k in now)
    assert not all(torch.equal(now[k], states[2][k]) for k in now)
    assert sel.summary()["selected_aoi_bs"] == 14.0


def test_a_run_is_evaluated_with_its_validation_best_actors(tmp_path) -> None:
    """End to end: the selected iteration is the validation argmin, the final evaluation is
    that policy's (replayed from the checkpoint as ``policy=checkpoint`` does), and no
    validation ran before the first actor update."""
    cfg = EnvConfig.from_dict(TINY_ENV)
    profile = Profile.from_dict(dict(SMOKE, iterations=8, checkpoint_every=4, eval_every=8))
    out = train(cfg, algo={"name": "frl", "validation_every": 1, "validation_episodes": 3},
                profile=profile, seed=2, run_dir=tmp_path, progress=False)
    sel = out["selection"]
    hist = sel["history"]
    assert sel["seed"] == validation_seed(2, eval_seed_offset=DEFAULT_OFFSET)
    assert all(h["actor_updates"] > 0 for h in hist) and hist[-1]["iteration"] == 8
    best = min(hist, key=lambda h: h["aoi_bs"])  # the first of equal ones
    assert sel["selected_iteration"] == best["iteration"]
    ckpt, run_cfg, _ = load_checkpoint(str(tmp_path))
    learner, env_cfg = restore_learner(run_cfg, ckpt["learner"])
    learner.load_actor_state(selected_actors(ckpt))
    replay = evaluate_policy(learner.policy, env_cfg, episodes=profile.eval_episodes,
                             seed=out["eval_seed"])
    assert replay["aoi_bs"] == out["final"]["aoi_bs"]
    if best["iteration"] != 8:  # the last actors are another policy
        last, _ = restore_learner(run_cfg, ckpt["learner"])
        res = evaluate_policy(last.policy, env_cfg, episodes=3, seed=sel["seed"])
        assert res["aoi_bs"] == pytest.approx(hist[-1]["aoi_bs"])
        assert res["aoi_bs"] >= best["aoi_bs"]  # a tie keeps the earlier actors

"""Time-limit and preemption signals wait for a checkpoint (uavmec/training/preemption.py).

A scheduler's ``USR2`` (SLURM's time-limit warning, caught by submitit's handler, which
requeues the job and exits) must not act inside an iteration: it is recorded, the loop
finishes the iteration, writes a checkpoint, and only then calls the handler. These tests
use a stand-in handler with submitit's behaviour (raise ``SystemExit``); the real one runs
in ``tests/test_cluster.py``.
"""

from __future__ import annotations

import os
import signal
import subprocess

import pytest
import torch

from test_training import SMOKE, TINY_ENV, _differing, _leaves, _record
from uavmec.env.config import EnvConfig
from uavmec.training import loop
from uavmec.training.learner import Learner
from uavmec.training.loop import Profile, train
from uavmec.training.preemption import DeferredSignals, run_ignoring_sigterm


@pytest.fixture
def usr2_handler():
    """A Python handler on USR2 recording its calls (restored afterwards)."""
    calls: list[int] = []

    def handler(signum, frame):
        calls.append(signum)

    old = signal.signal(signal.SIGUSR2, handler)
    try:
        yield handler, calls
    finally:
        signal.signal(signal.SIGUSR2, old)


def test_a_signal_waits_for_deliver(usr2_handler):
    handler, calls = usr2_handler
    with DeferredSignals() as signals:
        assert signals.pending is None
        os.kill(os.getpid(), signal.SIGUSR2)
        assert calls == [] and signals.pending == signal.SIGUSR2  # recorded, not handled
        signals.deliver()
        assert calls == [signal.SIGUSR2] and signals.pending is None
        assert signal.getsignal(signal.SIGUSR2) is handler  # the original is back
    assert calls == [signal.SIGUSR2]  # delivered once, not again on leaving


def test_a_signal_after_the_last_safe_point_is_dropped(usr2_handler, capsys):
    """Only the end of the run is left then: it finishes instead of being requeued."""
    handler, calls = usr2_handler
    with DeferredSignals() as signals:
        os.kill(os.getpid(), signal.SIGUSR2)
        assert calls == []
    assert calls == [] and signals.pending is None
    assert signal.getsignal(signal.SIGUSR2) is handler
    assert "SIGUSR2 after the last iteration" in capsys.readouterr().out


def test_default_actions_are_left_alone():
    old = signal.signal(signal.SIGUSR2, signal.SIG_DFL)
    try:
        with DeferredSignals() as signals:
            assert signal.getsignal(signal.SIGUSR2) == signal.SIG_DFL
            assert signals.pending is None
    finally:
        signal.signal(signal.SIGUSR2, old)


def test_requeue_command_survives_sigterm():
    """SLURM's SIGTERM on requeue would kill ``scontrol requeue``; ignored, it finishes."""
    cmd = ["sh", "-c", "kill -TERM $$; echo alive"]
    plain = subprocess.run(cmd, capture_output=True, text=True)
    assert plain.returncode == -signal.SIGTERM and plain.stdout == ""
    run_ignoring_sigterm(cmd)  # raises CalledProcessError if it died
    with pytest.raises(subprocess.CalledProcessError):
        run_ignoring_sigterm(["sh", "-c", "exit 3"])


class _Requeued(SystemExit):
    """What submitit's handler raises after ``scontrol requeue`` (``sys.exit(-1)``)."""


def test_training_checkpoints_before_the_handler_runs(tmp_path, monkeypatch):
    """USR2 arriving inside a learner update (iteration 5, between the checkpoints of 3 and
    6): the handler runs only after a checkpoint of iteration 5 is on disk, and the resumed
    run writes the uninterrupted run's record."""
    cfg = EnvConfig.from_dict(TINY_ENV)
    profile = Profile.from_dict(dict(SMOKE, iterations=8, checkpoint_every=3, eval_every=4))
    kw = {"profile": profile, "seed": 5, "progress": False}
    whole = train(cfg, algo={"name": "frl"}, run_dir=tmp_path / "whole", **kw)
    ckpt = tmp_path / "cut" / "checkpoints" / "last.pt"
    seen: list[int] = []

    def handler(signum, frame):  # submitit's: checkpoint the call, requeue, exit
        seen.append(torch.load(ckpt, weights_only=False)["iteration"])
        raise _Requeued(-1)

    real_update = Learner.update
    calls = {"n": 0}

    def update(self, batch):
        calls["n"] += 1
        if calls["n"] == 2 * profile.updates_per_iter + 3:  # inside iteration 5's updates
            os.kill(os.getpid(), signal.SIGUSR2)
        return real_update(self, batch)

    old = signal.signal(signal.SIGUSR2, handler)
    try:
        with monkeypatch.context() as mp:
            mp.setattr(Learner, "update", update)
            with pytest.raises(_Requeued):
                train(cfg, algo={"name": "frl"}, run_dir=tmp_path / "cut", **kw)
        assert signal.getsignal(signal.SIGUSR2) is handler  # restored on the way out
    finally:
        signal.signal(signal.SIGUSR2, old)
    assert seen == [5]  # handled once, after the checkpoint of the iteration it came in
    resumed = train(cfg, algo={"name": "frl"}, run_dir=tmp_path / "cut", resume=True, **kw)
    assert _record(resumed) == _record(whole)
    assert _differing(_leaves(resumed["learner"].state_dict()),
                      _leaves(whole["learner"].state_dict())) == []


def test_without_a_handler_training_is_unchanged(tmp_path, monkeypatch):
    """A plain run installs nothing: USR1/USR2 keep their default action."""
    seen = []
    real = loop.DeferredSignals.__enter__

    def enter(self):
        out = real(self)
        seen.append(dict(self._original))
        return out

    monkeypatch.setattr(loop.DeferredSignals, "__enter__", enter)
    old = [signal.signal(s, signal.SIG_DFL) for s in (signal.SIGUSR1, signal.SIGUSR2)]
    try:
        cfg = EnvConfig.from_dict(TINY_ENV)
        profile = Profile.from_dict(dict(SMOKE, iterations=3, checkpoint_every=3, eval_every=3))
        train(cfg, algo={"name": "frl"}, profile=profile, seed=0, run_dir=tmp_path,
              progress=False)
    finally:
        for s, h in zip((signal.SIGUSR1, signal.SIGUSR2), old):
            signal.signal(s, h)
    assert seen == [{}]


def test_a_signal_in_the_final_evaluation_lets_the_run_finish(tmp_path, monkeypatch, usr2_handler,
                                                              capsys):
    handler, calls = usr2_handler
    real = loop.evaluate_policy

    def evaluate(*args, **kw):
        if kw.get("keep_trajectory"):  # the final evaluation, after the last iteration
            os.kill(os.getpid(), signal.SIGUSR2)
        return real(*args, **kw)

    monkeypatch.setattr(loop, "evaluate_policy", evaluate)
    cfg = EnvConfig.from_dict(TINY_ENV)
    profile = Profile.from_dict(dict(SMOKE, iterations=3, checkpoint_every=3, eval_every=3))
    out = train(cfg, algo={"name": "frl"}, profile=profile, seed=0, run_dir=tmp_path,
                progress=False)
    assert out["final"]["aoi_bs"] > 0 and calls == []
    assert signal.getsignal(signal.SIGUSR2) is handler
    assert "SIGUSR2 after the last iteration; the run finishes" in capsys.readouterr().out

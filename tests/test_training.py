"""End-to-end training: smoke runs of both algorithms, checkpoints, kill + resume, bad configs."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from uavmec.env.config import EnvConfig
from uavmec.training import loop
from uavmec.training.loop import Profile, train

ROOT = Path(__file__).resolve().parents[1]
TINY_ENV = {"num_devices": 4, "num_uavs": 2, "hop1_subcarriers": 2, "hop2_subcarriers": 2,
            "episode_slots": 50}
# Compute-bound variant for the learning check: every device is covered from the start and
# λC = 1.5e7 cycles takes 3 slots at full UAV CPU, 6 at half — CPU share and power are the
# levers an untrained policy (actions ≈ 0, i.e. half CPU, half power) gets wrong; slow UAVs
# (0.1 m per slot) keep an early, half-learned move bias from flying them out of coverage.
LEARN_ENV = dict(TINY_ENV, task_cycles=[3e7, 3e7], max_step_m=0.1,
                 layout={"devices": [[60, 60], [70, 60], [140, 140], [130, 140]],
                         "uavs": [[65, 65], [135, 135]]})
TINY_OVERRIDES = [f"env.{k}={v}" for k, v in TINY_ENV.items()]
SMOKE = {"name": "smoke", "net": {"actor_hidden": [32, 32], "local_critic_hidden": [32, 32],
                                  "global_critic_hidden": [32, 32], "activation": "relu"},
         "num_envs": 8, "steps_per_iter": 25, "iterations": 24, "warmup_iters": 2,
         "updates_per_iter": 8, "batch_size": 64, "buffer_size": 20000, "tau": 0.01,
         "noise": {"sigma_init": 0.3, "sigma_end": 0.05}, "eval_every": 12,
         "eval_episodes": 8, "checkpoint_every": 6}


def _cli(*args: str, timeout: float = 240) -> subprocess.CompletedProcess:
    env = dict(os.environ, WANDB_MODE="disabled", HYDRA_FULL_ERROR="0")
    return subprocess.run([sys.executable, "-m", "uavmec.train", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("algo, scenario", [
    ("frl", {}), ("maddpg", {}),
    # issue 26's scarce hop 2: one subcarrier, OFDMA (one UAV forwards per slot); measured
    # 13.99 → 10.49 (FRL) and 14.75 → 10.63 (MADDPG) seed 0, 13.21 → 10.34 and 15.26 → 10.44
    # seed 1; greedy 9.20, random 15.23 on seed 0's episodes
    ("frl", {"hop2_subcarriers": 1, "noma_users": 1}),
    ("maddpg", {"hop2_subcarriers": 1, "noma_users": 1})])
def test_smoke_training_learns_and_writes_checkpoints(tmp_path, algo, scenario):
    cfg = EnvConfig.from_dict(dict(LEARN_ENV, **scenario))
    profile = Profile.from_dict(dict(SMOKE, iterations=90, eval_every=90, checkpoint_every=30,
                                     updates_per_iter=16))
    hyper = {"name": algo, "actor_lr": 3e-4}
    out = train(cfg, algo=hyper, profile=profile, seed=0, run_dir=tmp_path, progress=False)
    hist = out["history"]
    assert [e["iteration"] for e in hist["eval"]] == [0, 90]
    untrained, trained = hist["eval"][0]["aoi_bs"], hist["eval"][-1]["aoi_bs"]
    # measured, policy delay 2 for both (equal updates): 13.6 → 10.4 slots for FRL and 13.5
    # → 10.4 for MADDPG (full CPU and power learned); at 60 iterations (464 actor updates)
    # MADDPG seed 0 ended at 16.6 (seeds 1, 2: 10.9, 10.4), at d = 1 (928) at 10.4
    assert trained < untrained - 2.0, (untrained, trained)
    assert out["frames"] == 90 * 8 * 25
    counters = out["learner"].counters()
    assert counters["critic_updates"] == (90 - 2) * 16
    assert counters["actor_updates"] == counters["critic_updates"] // 2  # the same d for both
    if algo == "frl":
        assert counters["federation_rounds"] == counters["actor_updates"] // 10
    # one record per batch of parallel episodes: 90·25 slots / 50 slots per episode
    assert len(hist["train_rewards"]) == 90 * 25 // 50
    assert all(r["bs"] < 0 for r in hist["train_rewards"])
    ckpt = torch.load(tmp_path / "checkpoints" / "last.pt", weights_only=False)
    assert ckpt["iteration"] == 90 and ckpt["algo"] == algo
    # diagnostics at every evaluation: AoI against updates and wall time, action
    # saturation per dimension, critic quality against observed returns
    first, last = hist["eval"]
    assert first["updates"] == 0 and last["updates"] == counters["critic_updates"]
    assert 0 <= first["wall_s"] < last["wall_s"]
    for key in ("action/uav/move_x/mean", "action/uav/move_x/saturated", "action/uav/cpu/saturated",
                "action/bs/bs_cpu/saturated", "critic/bs/corr", "critic/bs/bias"):
        assert key in last, key
    # more CPU learned: the mean CPU action rises (toward +1, full CPU)
    assert last["action/uav/cpu/mean"] > first["action/uav/cpu/mean"] + 0.2, (
        first["action/uav/cpu/mean"], last["action/uav/cpu/mean"])
    # critic quality is reported (with γ = 0.99 and 100-slot episodes the observed
    # return is cut by the episode end, so only its finiteness is checked here)
    assert math.isfinite(last["critic/bs/corr"]) and math.isfinite(last["critic/bs/bias"])


def test_cli_writes_metrics_and_last_line(tmp_path):
    run = _cli("algo=maddpg", "profile=smoke", "profile.iterations=4", "profile.eval_every=4",
               "profile.checkpoint_every=2", *TINY_OVERRIDES, f"run_dir={tmp_path}",
               "progress=false", "seed=3")
    assert run.returncode == 0, run.stderr[-2000:]
    last = json.loads(run.stdout.strip().splitlines()[-1])
    assert {"algo", "aoi_uav", "aoi_bs", "seed", "wall_s"} <= set(last)
    assert last["algo"] == "maddpg" and last["seed"] == 3
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["aoi_bs"] == last["aoi_bs"]
    assert metrics["frames"] == 4 * 8 * 25
    assert metrics["overhead"]["maddpg_bits_per_step"] > 0
    assert len(metrics["per_device_aoi_bs"]) == 4
    assert (tmp_path / "learning_curve.png").stat().st_size > 1000   # AoI vs wall time, written by the run
    assert metrics["updates_per_s"] > 0 and metrics["frames_per_s"] > 0
    assert (tmp_path / "checkpoints" / "last.pt").exists()


def _metrics(path: Path) -> dict:
    """A run's ``metrics.json`` without what differs between two runs of one config."""
    m = json.loads(path.read_text())
    for key in ("wall_s", "frames_per_s", "updates_per_s", "run_dir"):
        m.pop(key)
    for e in m["eval_history"]:
        e.pop("wall_s")
    return m


def test_killed_run_resumes_and_completes(tmp_path):
    args = ["algo=frl", "profile=smoke", "profile.iterations=30", "profile.checkpoint_every=5",
            "profile.eval_every=10", *TINY_OVERRIDES, "progress=false", "baselines=false"]
    run_dir = tmp_path / "killed"
    env = dict(os.environ, WANDB_MODE="disabled")
    proc = subprocess.Popen([sys.executable, "-m", "uavmec.train", *args, f"run_dir={run_dir}"],
                            cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    ckpt = run_dir / "checkpoints" / "last.pt"
    deadline = time.time() + 180
    killed_at = None
    while time.time() < deadline and proc.poll() is None:
        if ckpt.exists():
            it = torch.load(ckpt, weights_only=False)["iteration"]
            if it >= 5:
                proc.send_signal(signal.SIGKILL)
                killed_at = it
                break
        time.sleep(0.2)
    proc.wait(timeout=30)
    assert killed_at is not None and killed_at < 30, "the run was not killed mid-way"
    assert not (run_dir / "metrics.json").exists()
    # no half-written temp files are left behind by the atomic writes
    assert not [p for p in (run_dir / "checkpoints").iterdir() if p.name != "last.pt"]
    run = _cli(*args, f"run_dir={run_dir}", "resume=true")
    assert run.returncode == 0, run.stderr[-2000:]
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert metrics["frames"] == 30 * 8 * 25
    assert [e["iteration"] for e in metrics["eval_history"]] == [0, 10, 20, 30]
    episodes = [r["episodes"] for r in metrics["train_rewards"]]
    assert episodes == list(range(8, 30 * 25 // 50 * 8 + 1, 8))  # none lost to the kill
    assert metrics["critic_updates"] == (30 - 2) * 8
    # and the record is the one the same command writes uninterrupted
    whole = _cli(*args, f"run_dir={tmp_path / 'whole'}")
    assert whole.returncode == 0, whole.stderr[-2000:]
    assert _metrics(run_dir / "metrics.json") == _metrics(tmp_path / "whole" / "metrics.json")


class _Killed(Exception):
    """A test's stand-in for SIGKILL: raised right after a checkpoint is on disk."""


def _kill_after_checkpoint(monkeypatch, iteration: int) -> None:
    """Make the training loop die just after writing its checkpoint of ``iteration``."""
    real = loop.atomic_torch_save

    def save(path, obj):
        real(path, obj)
        if obj["iteration"] == iteration:
            raise _Killed(iteration)

    monkeypatch.setattr(loop, "atomic_torch_save", save)


def _record(out: dict) -> dict:
    """What a run reports (``train()``'s output as ``metrics.json`` holds it), minus wall times."""
    history = {k: v for k, v in out["history"].items() if k != "eval"}
    history["eval"] = [{k: v for k, v in e.items() if k != "wall_s"} for e in out["history"]["eval"]]
    return {"history": history, "final": out["final"], "frames": out["frames"],
            "prefill_frames": out["prefill_frames"], "counters": out["learner"].counters(),
            "selection": out["selection"]}


def _leaves(state, prefix: str = "") -> dict:
    """Every leaf of a nested state dict (tensors, optimizer steps, …) by its dotted path."""
    if isinstance(state, dict):
        items = state.items()
    elif isinstance(state, (list, tuple)):
        items = enumerate(state)
    else:
        return {prefix: state}
    out = {}
    for k, v in items:
        out.update(_leaves(v, f"{prefix}.{k}" if prefix else str(k)))
    return out


def _differing(a: dict, b: dict) -> list[str]:
    """Paths whose leaves differ (tensors compared bit for bit)."""
    assert a.keys() == b.keys()
    return [k for k in a if not (torch.equal(a[k], b[k]) if isinstance(a[k], torch.Tensor)
                                 else a[k] == b[k])]


@pytest.mark.parametrize("algo, options, kill_at", [
    ("frl", {}, 3),
    # n-step returns (frames held back across batches), a prior transform, reward
    # centering's running mean, heuristic prefill and a critic warm-up; killed later
    ("maddpg", {"n_step": 3, "prior": "greedy", "reward_centering": True, "prefill_greedy": 1,
                "critic_warmup": 20}, 6),
    # model selection by validation: the best actors so far and the validations survive
    ("frl", {"validation_every": 2, "validation_episodes": 3}, 6),
])
def test_resumed_run_equals_the_uninterrupted_one(tmp_path, monkeypatch, algo, options, kill_at):
    """Killed after a checkpoint (mid-episode: 25 of 50 slots) and resumed, a run writes the
    record of the uninterrupted run, bit for bit: every loss, episode return, evaluation and
    final metric, and the same trained networks and optimizer states."""
    cfg = EnvConfig.from_dict(TINY_ENV)
    profile = Profile.from_dict(dict(SMOKE, iterations=8, checkpoint_every=3, eval_every=4))
    kw = {"profile": profile, "seed": 5, "progress": False}
    whole = train(cfg, algo={"name": algo, **options}, run_dir=tmp_path / "whole", **kw)
    with monkeypatch.context() as mp:
        _kill_after_checkpoint(mp, kill_at)
        with pytest.raises(_Killed):
            train(cfg, algo={"name": algo, **options}, run_dir=tmp_path / "cut", **kw)
    assert torch.load(tmp_path / "cut" / "checkpoints" / "last.pt",
                      weights_only=False)["iteration"] == kill_at
    resumed = train(cfg, algo={"name": algo, **options}, run_dir=tmp_path / "cut", resume=True,
                    **kw)
    assert len(resumed["history"]["losses"]) == 8 - 2  # updates ran in the resumed part
    assert _record(resumed) == _record(whole)
    assert _differing(_leaves(resumed["learner"].state_dict()),
                      _leaves(whole["learner"].state_dict())) == []


@pytest.mark.parametrize("override, field", [
    ("env.num_devices=0", "env.num_devices"),
    ("env.noma_users=9", "env.noma_users"),
    ("env.offload_ratio=1.5", "env.offload_ratio"),
    ("env.hop2_subcarriers=-1", "env.hop2_subcarriers"),
    ("profile.batch_size=0", "profile.batch_size"),
    ("+env.num_devise=3", "env.num_devise"),
    ("+algo.tau=0.1", "algo.tau"),
    ("learning.shaping=distance", "learning.shaping"),
])
def test_bad_config_is_refused_before_work(tmp_path, override, field):
    run = _cli(override, f"run_dir={tmp_path}", timeout=60)
    assert run.returncode != 0
    assert field in run.stderr
    assert "Traceback" not in run.stderr + run.stdout
    assert not (tmp_path / "checkpoints").exists()


def test_unknown_algo_lists_choices(tmp_path):
    run = _cli("algo=nonexistent", f"run_dir={tmp_path}", timeout=60)
    assert run.returncode != 0
    err = run.stderr + run.stdout
    assert "nonexistent" in err and "frl" in err and "maddpg" in err
    assert "Traceback" not in err

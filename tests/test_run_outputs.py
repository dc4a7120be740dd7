"""Run outputs a newcomer can trust: unique run dirs, checked resume, evaluable checkpoints,
config errors before any file, and no figures from zero records."""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from uavmec.cli import UsageError, check_device, check_int, run_app, unknown_key_message
from uavmec.env.config import EnvConfig
from uavmec.sweeps import figures as XF
from uavmec.sweeps import runs as R
from uavmec.training.checkpoints import check_resume
from uavmec.training.run_dirs import claim_run_dir, default_run_dir, first_difference, run_config

ROOT = Path(__file__).resolve().parents[1]
TINY = ["env.num_devices=4", "env.num_uavs=2", "env.hop1_subcarriers=2",
        "env.hop2_subcarriers=2", "env.episode_slots=50", "profile=smoke",
        "profile.iterations=2", "profile.eval_every=2", "profile.checkpoint_every=2",
        "progress=false"]


def _subprocess(module: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    """``python -m <module> args`` in ``cwd``, this checkout's code."""
    env = dict(os.environ, WANDB_MODE="disabled", HYDRA_FULL_ERROR="0", PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


def _cli(module: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    """``python -m <module> args`` run in this process (the imports are paid once), in ``cwd``
    (default output dirs land there): the same path as the command line, from ``run_app`` on."""
    from hydra.core.global_hydra import GlobalHydra

    app = importlib.import_module(module)
    out, err, code = io.StringIO(), io.StringIO(), 0
    GlobalHydra.instance().clear()
    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(out), \
            contextlib.redirect_stderr(err):
        mp.chdir(cwd)
        mp.setattr(sys, "argv", [module, *args])
        try:
            run_app(app.main, module.rsplit(".", 1)[1])
        except SystemExit as exc:
            code = int(exc.code or 0)
        finally:
            GlobalHydra.instance().clear()
    return subprocess.CompletedProcess(args, code, out.getvalue(), err.getvalue())


def _snapshot(root: Path) -> dict[str, tuple[int, str]]:
    """Every file under ``root``: (mtime in ns, SHA-256 of its bytes)."""
    return {str(p.relative_to(root)): (p.stat().st_mtime_ns,
                                       hashlib.sha256(p.read_bytes()).hexdigest())
            for p in sorted(root.rglob("*")) if p.is_file()}


def _last(run: subprocess.CompletedProcess) -> dict:
    assert run.returncode == 0, run.stderr[-2000:]
    return json.loads(run.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def first_run(tmp_path_factory) -> tuple[Path, Path, dict]:
    """One smoke training of seed 3 with its baselines, in the default run dir of a fresh cwd."""
    cwd = tmp_path_factory.mktemp("clone")
    last = _last(_cli("uavmec.train", *TINY, "seed=3", cwd=cwd))
    run_dir = cwd / last["run_dir"]
    assert run_dir.parent == cwd / "outputs" / "train"
    assert run_dir.name.startswith("frl-smoke-seed3-")
    return cwd, run_dir, last


# ----------------------------------------------------------------------------- 1. run dirs
def test_second_run_does_not_touch_the_first(first_run):
    cwd, run_dir, _ = first_run
    before = _snapshot(run_dir)
    assert {"metrics.json", "checkpoints/last.pt", ".hydra/config.yaml"} <= set(before)
    assert any(k.startswith("logs/") and k.endswith(".csv") for k in before)
    # README's ablation: another config, so another directory, its own logs
    other = _last(_cli("uavmec.train", *TINY, "seed=3", "algo.federation_weight=1.0",
                       "baselines=false", cwd=cwd))
    assert Path(other["run_dir"]) != Path(first_run[2]["run_dir"])
    assert (cwd / other["run_dir"] / "metrics.json").exists()
    # the same command again: refused, naming run_dir, nothing written
    again = _cli("uavmec.train", *TINY, "seed=3", cwd=cwd)
    assert again.returncode == 2 and "`run_dir`" in again.stderr and "resume=true" in again.stderr
    assert "Traceback" not in again.stderr
    assert _snapshot(run_dir) == before
    assert len(list((cwd / "outputs" / "train").iterdir())) == 2


def test_run_dir_is_a_function_of_the_resolved_config():
    from uavmec.training.loop import Profile

    profile = Profile.from_dict({
        "name": "smoke", "net": {"actor_hidden": [32, 32], "local_critic_hidden": [32, 32],
                                 "global_critic_hidden": [32, 32], "activation": "relu"},
        "num_envs": 8, "steps_per_iter": 25, "iterations": 24, "warmup_iters": 2,
        "updates_per_iter": 8, "batch_size": 64, "buffer_size": 20000, "tau": 0.01,
        "noise": {"sigma_init": 0.3, "sigma_end": 0.05}, "eval_every": 12, "eval_episodes": 8,
        "checkpoint_every": 6})
    base = run_config(EnvConfig(), {"name": "frl"}, profile, seed=0, eval_seed_offset=1000003)
    same = run_config(EnvConfig(area_m=200), {"name": "frl"}, profile, seed=0,
                      eval_seed_offset=1000003)
    assert default_run_dir(base) == default_run_dir(same)
    for other in (run_config(EnvConfig(noma_users=1), {"name": "frl"}, profile, seed=0,
                             eval_seed_offset=1000003),
                  run_config(EnvConfig(), {"name": "frl", "federation_weight": 1.0}, profile,
                             seed=0, eval_seed_offset=1000003)):
        assert default_run_dir(other) != default_run_dir(base)
        assert default_run_dir(other).name.startswith("frl-smoke-seed0-")


def test_claim_run_dir_rules(tmp_path):
    assert claim_run_dir(tmp_path / "new", resume=False) == tmp_path / "new"
    assert not (tmp_path / "new").exists()  # claiming writes nothing
    busy = tmp_path / "busy"
    (busy / "logs").mkdir(parents=True)
    with pytest.raises(UsageError, match="already holds a run"):
        claim_run_dir(busy, resume=False)
    with pytest.raises(UsageError, match="no checkpoints/last.pt"):
        claim_run_dir(busy, resume=True)
    (busy / "checkpoints").mkdir()
    (busy / "checkpoints" / "last.pt").write_bytes(b"x")
    assert claim_run_dir(busy, resume=True) == busy


# ----------------------------------------------------------------------------- 2. resume
def test_mismatched_resume_is_refused_naming_the_key(first_run):
    cwd, run_dir, _ = first_run
    before = _snapshot(run_dir)
    for override, key in (("env.noma_users=1", "env.noma_users"),
                          ("env.num_devices=5", "env.num_devices")):
        run = _cli("uavmec.train", *TINY, "seed=3", override, "resume=true",
                   f"run_dir={run_dir}", cwd=cwd)
        err = run.stderr.strip()
        assert run.returncode == 2, err
        assert f"`{key}`" in err and "Traceback" not in err and len(err.splitlines()) == 1, err
    assert _snapshot(run_dir) == before


def test_check_resume_names_first_difference_and_refuses_old_checkpoints():
    saved = {"algo": {"name": "frl", "gamma": 0.95}, "env": {"num_devices": 15, "noma_users": 2},
             "profile": {"name": "quick"}, "seed": 0, "eval_seed_offset": 1000003}
    assert first_difference(saved, json.loads(json.dumps(saved))) is None
    asked = json.loads(json.dumps(saved))
    asked["env"]["noma_users"] = 1
    asked["seed"] = 2
    assert first_difference(saved, asked) == "env.noma_users"
    with pytest.raises(UsageError, match=r"`env.noma_users` = 2, this run asks for 1"):
        check_resume({"config": saved}, asked, Path("last.pt"))
    check_resume({"config": saved}, saved, Path("last.pt"))
    # a checkpoint of older code (no "config") is refused, saying why, not migrated
    old = {"algo": "frl", "profile": "quick", "env": saved["env"]}
    with pytest.raises(UsageError, match=r"`resume`: checkpoint last.pt holds no run config"):
        check_resume(old, saved, Path("last.pt"))


# ----------------------------------------------------------------------------- 3. evaluate
def test_checkpoint_policy_reproduces_the_final_evaluation(first_run):
    cwd, run_dir, last = first_run
    metrics = json.loads((run_dir / "metrics.json").read_text())
    before = _snapshot(run_dir)
    ev = _last(_cli("uavmec.evaluate", "policy=checkpoint", f"checkpoint={run_dir}", cwd=cwd))
    assert ev["aoi_bs"] == metrics["aoi_bs"] == last["aoi_bs"]
    assert ev["aoi_uav"] == metrics["aoi_uav"]
    assert ev["eval_seed"] == metrics["eval_seed"] and ev["episodes"] == metrics["eval_episodes"]
    assert ev["seed"] == 3 and ev["algo"] == "frl" and ev["policy"] == "checkpoint"
    assert _snapshot(run_dir) == before  # evaluation writes into its own directory
    # a heuristic with the run's seed plays the same episodes as the run's baselines
    greedy = _last(_cli("uavmec.evaluate", "policy=greedy", "seed=3", "eval.episodes=8",
                        *[a for a in TINY if a.startswith("env.")], cwd=cwd))
    assert greedy["aoi_bs"] == metrics["baselines"]["greedy"]["aoi_bs"]
    assert greedy["eval_seed"] == ev["eval_seed"]
    outs = sorted(p.name for p in (cwd / "outputs" / "evaluate").iterdir())
    assert len(outs) == 2 and outs[0].startswith("checkpoint-frl-seed3-")
    assert outs[1].startswith("greedy-seed3-")
    # other episodes on request: same set of keys in the JSON line
    other = _last(_cli("uavmec.evaluate", "policy=checkpoint", f"checkpoint={run_dir}",
                       "seed=4", "eval.episodes=2", cwd=cwd))
    assert other["eval_seed"] == 4 + 1000003 and other["episodes"] == 2
    assert set(greedy) <= set(other)


# ----------------------------------------------------------------------------- 4. errors
BAD = [
    ("uavmec.train", ["seed=abc"], "`seed`"),
    ("uavmec.train", ["env.num_device=9"], "did you mean `env.num_devices`"),
    ("uavmec.train", ["resume=maybe"], "`resume`"),
    ("uavmec.evaluate", ["eval.episodes=2.5"], "`eval.episodes`"),
    ("uavmec.evaluate", ["seed=abc"], "`seed`"),
    ("uavmec.evaluate", ["policy=checkpoint", "checkpoint=nowhere"], "`checkpoint`"),
]
if torch.version.cuda is None:
    BAD.append(("uavmec.train", ["device=cuda"], "has no CUDA"))
try:
    import tensorboard  # noqa: F401
except ImportError:
    BAD.append(("uavmec.train", ["logger=tensorboard"], "pip install -e '.[tensorboard]'"))


@pytest.mark.parametrize("module, args, needle", BAD, ids=[" ".join(b[1]) for b in BAD])
def test_misuse_is_one_line_before_any_file(tmp_path, module, args, needle):
    run = _cli(module, *args, "profile=smoke" if module == "uavmec.train" else "device=cpu",
               cwd=tmp_path)
    err = run.stderr.strip()
    assert run.returncode == 2, err
    assert needle in err and err.startswith("error: ") and len(err.splitlines()) == 1, err
    assert "Traceback" not in err + run.stdout
    assert list(tmp_path.iterdir()) == []  # not even an empty run directory


def test_misuse_from_the_shell_has_no_traceback(tmp_path):
    run = _subprocess("uavmec.train", "profile=smoke", "seed=abc", cwd=tmp_path)
    assert run.returncode == 2
    assert run.stderr.strip() == "error: `seed` must be an integer, got 'abc'"
    assert list(tmp_path.iterdir()) == []


def test_unknown_key_message_suggests_the_closest_key():
    assert unknown_key_message("train", ["env.num_device=9"]) == (
        "`env.num_device` is not a key of `env`; did you mean `env.num_devices`?")
    assert "did you mean `profile.iterations`" in unknown_key_message(
        "train", ["profile=smoke", "profile.iteration=3"])
    assert unknown_key_message("train", ["env.num_devices=9", "algo=maddpg", "seed=1"]) is None
    assert unknown_key_message("train", ["+env.num_devise=3"]) is None  # refused by the program
    assert unknown_key_message("train", ["-m", "algo=frl,maddpg", "seed=0,1"]) is None
    assert "valid keys" in unknown_key_message("evaluate", ["zzz=1"])


def test_strict_values():
    assert check_int("seed", 3) == 3
    for bad in (2.5, "abc", True):
        with pytest.raises(UsageError, match="`eval.episodes`"):
            check_int("eval.episodes", bad, minimum=1)
    assert check_device("cpu") == "cpu"
    with pytest.raises(UsageError, match="`device`"):
        check_device("gpu0")


# ----------------------------------------------------------------------------- figures
def test_figure_command_with_no_records_writes_nothing(tmp_path, capsys):
    figs, docs = tmp_path / "figures", tmp_path / "docs" / "results.md"
    figs.mkdir()
    (figs / "fig1_rewards.png").write_bytes(b"committed")
    rc = XF.main(["profile=quick", f"results_dir={tmp_path / 'results'}", f"figures_dir={figs}",
                  f"docs={docs}"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "no run records" in err and "nothing written" in err
    assert [p.name for p in figs.iterdir()] == ["fig1_rewards.png"]
    assert (figs / "fig1_rewards.png").read_bytes() == b"committed"
    assert not docs.exists() and not (tmp_path / "results").exists()


def test_experiment_without_records_keeps_its_figure(tmp_path):
    from uavmec.analysis.results import make_record

    def synthetic(job: R.Job):
        kw = ({"train_rewards": {"uav": [-3.0, -2.0], "bs": [-5.0, -4.0]}}
              if job.spec.learned else {})
        return make_record(algo=job.spec.algo, seed=job.spec.seed, cfg=job.spec.env, aoi_uav=5.0,
                           aoi_bs=10.0, wall_s=1.0, extra={"key": job.key}, **kw)

    store = R.ResultStore(tmp_path / "results")
    jobs = R.expand_experiment("fig1_rewards", ["profile=smoke"])
    label = jobs[0].spec.profile_name
    for j in jobs:
        store.save(j.key, synthetic(j))
        store.add_to_index(label, "fig1_rewards", j.key)
    figs = tmp_path / "figures"
    figs.mkdir()
    (figs / "fig2_trajectories.png").write_bytes(b"committed")
    out = XF.aggregate(label=label, results_dir=store.root, figures_dir=figs,
                       docs=tmp_path / "results.md",
                       experiments=["fig1_rewards", "fig2_trajectories"])
    assert out["skipped"] == ["fig2_trajectories"]
    assert (figs / "fig1_rewards.png").read_bytes()[:4] == b"\x89PNG"
    assert (figs / "fig2_trajectories.png").read_bytes() == b"committed"
    assert not (figs / "fig2_trajectories.pdf").exists()
    assert "fig2_trajectories.png)" not in (tmp_path / "results.md").read_text()  # no image link

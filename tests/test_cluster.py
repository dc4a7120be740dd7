"""The SLURM path for real: a sweep through ``hydra/launcher=slurm`` on a one-node cluster.

Marked ``cluster`` (deselected by default; ``make test-cluster`` runs it). The module
starts the local cluster of ``experiments/cluster/local_slurm.sh`` (munge, slurmctld,
slurmd on localhost; state in ``$LOCAL_SLURM_DIR``, default ``/tmp/uavmec-slurm``) unless
one is already running, and stops it afterwards if it started it. A cluster that cannot
start fails the tests with the script's reason; every wait has a timeout.

One sweep (``+experiment=fig1_rewards``, ``frl`` and ``greedy`` × seeds 0, 1, a tiny
scenario, the smoke profile) goes through ``sbatch`` as one job array. While it runs,
the ``frl`` seed-0 job gets SLURM's time-limit warning signal (``scancel --signal=USR2``,
what ``sbatch --signal=USR2@signal_delay_s`` sends before the time limit) right after its
first checkpoint (iteration 12): the training loop defers the signal to the end of the
iteration it arrives in, checkpoints there (``uavmec/training/preemption.py``), then
submitit's handler checkpoints the call, requeues it, and the requeued job resumes the
training from ``runs/<key>/checkpoints/last.pt``. The same sweep is run
locally (joblib), uninterrupted, for reference, and the tests check

* every record lands in the cache and equals the local sweep's, the requeued run's
  included: a resumed run writes the record of the uninterrupted one (the checkpoint
  holds the replay buffer, the envs mid-episode and the RNGs, docs/training.md), and
  the requeued job's log shows it continued from iteration 12 rather than restarting;
* the figure and the results page build from the SLURM records exactly as from the local
  ones (up to wall times);
* re-running the sweep calls ``sbatch`` zero times (a shim on ``PATH`` counts the calls).
"""

from __future__ import annotations

import copy
import datetime
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from uavmec.analysis.results import RunRecord
from uavmec.sweeps import figures as XF
from uavmec.sweeps import runs as R

pytestmark = pytest.mark.cluster

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "experiments" / "cluster" / "local_slurm.sh"
STATE = Path(os.environ.get("LOCAL_SLURM_DIR", "/tmp/uavmec-slurm"))
TINY = ["env.num_devices=4", "env.num_uavs=2", "env.episode_slots=12", "profile=smoke",
        "profile.eval_episodes=2", "profile.checkpoint_every=12"]  # checkpoints at 12 and 24
SWEEP = ["+experiment=fig1_rewards", "algo=frl,greedy", "seed=0,1", *TINY]
SLURM = ["hydra/launcher=slurm", "hydra.launcher.partition=debug",
         "hydra.launcher.cpus_per_task=1", "hydra.launcher.mem_gb=1",
         "hydra.launcher.timeout_min=10", "threads=1"]
CHECKPOINT_ITER = 12
# Every wait has a timeout, sized for an idle 2-core machine with room to spare; the jobs
# run at nice 19, so on a machine busy with other work scale them up, e.g.
# UAVMEC_CLUSTER_TIMEOUT_SCALE=3 make test-cluster.
SCALE = float(os.environ.get("UAVMEC_CLUSTER_TIMEOUT_SCALE", "1"))
SWEEP_TIMEOUT_S = 420 * SCALE       # the whole SLURM sweep, requeue included
CHECKPOINT_TIMEOUT_S = 240 * SCALE  # until the interrupted job's first checkpoint
RUN_TIMEOUT_S = 300 * SCALE         # the local sweep, the re-run
# fields that differ between two runs of the same config: timings and the machine
VOLATILE = ("wall_s", "job_wall_s", "machine")


def run(cmd: list[str], env: dict, timeout: float, **kw) -> subprocess.CompletedProcess:
    try:
        return subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True,
                              timeout=timeout, **kw)
    except subprocess.TimeoutExpired as err:
        pytest.fail(f"`{' '.join(map(str, cmd))}` did not finish in {timeout:.0f} s:\n"
                    f"{_text(err.stdout)[-2000:]}\n{_text(err.stderr)[-3000:]}")


def _text(out: bytes | str | None) -> str:
    return out.decode(errors="replace") if isinstance(out, bytes) else (out or "")


def script(action: str, timeout: float = 240) -> subprocess.CompletedProcess:
    env = dict(os.environ, LOCAL_SLURM_DIR=str(STATE))
    return run(["bash", str(SCRIPT), action], env, timeout)


def stripped(rec: RunRecord | dict) -> dict:
    """The record without its timings and machine."""
    d = copy.deepcopy(rec.to_dict() if isinstance(rec, RunRecord) else rec)

    def drop(node):
        if isinstance(node, dict):
            for k in VOLATILE:
                node.pop(k, None)
            for v in node.values():
                drop(v)
        elif isinstance(node, list):
            for v in node:
                drop(v)

    drop(d)
    return d


# ----------------------------------------------------------------------------- the cluster
@pytest.fixture(scope="module")
def cluster():
    """``SLURM_CONF`` of a running local cluster; started (and stopped) here if needed."""
    if shutil.which("sbatch") is None or shutil.which("slurmctld") is None:
        pytest.fail("SLURM is not installed: run `experiments/cluster/local_slurm.sh install` "
                    "(apt-get install slurm-wlm munge), or `make test-cluster`, which does")
    started = script("status", timeout=30).returncode != 0
    if started:
        out = script("start")
        if out.returncode != 0:
            pytest.fail(f"the local SLURM cluster did not start:\n{out.stdout}{out.stderr}")
    conf = STATE / "slurm.conf"
    try:
        yield conf
    finally:
        if started:
            out = script("stop", timeout=180)
            left = script("status", timeout=30)
            assert out.returncode == 0 and left.returncode == 3, (
                f"the local cluster did not stop cleanly:\n{out.stdout}{out.stderr}{left.stdout}")


@pytest.fixture(scope="module")
def env(cluster, tmp_path_factory):
    """Environment of the sweeps: the cluster, one torch thread, a shim that logs sbatch."""
    real = shutil.which("sbatch")
    bindir = tmp_path_factory.mktemp("shim")
    log = bindir / "sbatch.calls"
    shim = bindir / "sbatch"
    shim.write_text(f'#!/bin/sh\necho "$*" >> "{log}"\nexec "{real}" "$@"\n')
    shim.chmod(0o755)
    e = dict(os.environ, SLURM_CONF=str(cluster), WANDB_MODE="disabled", OMP_NUM_THREADS="1",
             HYDRA_FULL_ERROR="1", PATH=f"{bindir}{os.pathsep}{os.environ['PATH']}")
    e.pop("PYTHONPATH", None)
    e["UAVMEC_SBATCH_CALLS"] = str(log)  # where the shim logs, read back by the tests
    return e


def sbatch_calls(env: dict) -> list[str]:
    p = Path(env["UAVMEC_SBATCH_CALLS"])
    return p.read_text().splitlines() if p.exists() else []


def sweep_cmd(results: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "uavmec.sweep", "-m", *SWEEP, f"results_dir={results}", *extra]


def squeue(env: dict) -> list[str]:
    out = run(["squeue", "-h", "-r", "-o", "%i %T"], env, 30)
    assert out.returncode == 0, out.stderr
    return out.stdout.split("\n") if out.stdout.strip() else []


def signal_job(env: dict, job_id: str) -> None:
    """SLURM's time-limit warning, ``USR2``, to the running job ``job_id`` (``<array>_<task>``).

    ``scancel`` retries a signal that slurmctld answers with "try again later", and a late
    retry would hit the requeued job before submitit handles signals again; so it gets a
    few seconds, and the requeue itself is what counts (checked by the tests).
    """
    ids = dict(line.split() for line in run(["squeue", "-h", "-r", "-o", "%i %A"], env,
                                            30).stdout.splitlines() if line.strip())
    assert job_id in ids, f"job {job_id} is not in squeue: {ids}"
    proc = subprocess.Popen(["scancel", "--signal=USR2", ids[job_id]], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        out, _ = proc.communicate(timeout=4)
        assert proc.returncode == 0, out
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()


# ----------------------------------------------------------------------------- the sweeps
@pytest.fixture(scope="module")
def jobs() -> list[R.Job]:
    return R.expand(SWEEP)


@pytest.fixture(scope="module")
def sweeps(env, jobs, tmp_path_factory):
    """Runs the SLURM sweep (interrupting one job) and the same sweep locally, uninterrupted."""
    base = tmp_path_factory.mktemp("sweeps")
    slurm, local = base / "slurm", base / "local"
    target = next(i for i, j in enumerate(jobs) if j.spec.algo == "frl" and j.spec.seed == 0)
    key = jobs[target].key
    ckpt = slurm / "runs" / key / "checkpoints" / "last.pt"
    snapshot = base / "snapshot.pt"
    import torch

    t0 = time.monotonic()
    with open(base / "slurm.out", "w") as out, open(base / "slurm.err", "w") as err:
        proc = subprocess.Popen(sweep_cmd(slurm, *SLURM), cwd=ROOT, env=env, stdout=out,
                                stderr=err, text=True)
        try:
            # 1. the frl seed-0 job's first checkpoint: keep a copy, then send the signal
            deadline = time.monotonic() + CHECKPOINT_TIMEOUT_S
            while True:
                assert proc.poll() is None, (
                    f"the SLURM sweep ended (rc {proc.returncode}) before job {target}'s first "
                    f"checkpoint:\n{(base / 'slurm.err').read_text()[-3000:]}")
                assert time.monotonic() < deadline, (
                    f"no checkpoint at {ckpt} after {CHECKPOINT_TIMEOUT_S} s; squeue: "
                    f"{squeue(env)}\n{(base / 'slurm.err').read_text()[-3000:]}")
                if ckpt.exists():
                    try:
                        shutil.copyfile(ckpt, snapshot)
                        iteration = torch.load(snapshot, weights_only=False)["iteration"]
                        break
                    except (OSError, EOFError, RuntimeError):
                        pass  # replaced while copying: read it again
                time.sleep(0.1)
            assert iteration == CHECKPOINT_ITER, (
                f"first checkpoint seen at iteration {iteration}, not {CHECKPOINT_ITER}: the "
                "job ran too fast to be interrupted mid-training")
            folders = list(slurm.glob(f"sweeps/fig1_rewards/*/.submitit/*_{target}"))
            assert len(folders) == 1, folders
            job_id = folders[0].name  # <array job id>_<task id>
            signal_job(env, job_id)
            try:
                proc.wait(timeout=max(10.0, SWEEP_TIMEOUT_S - (time.monotonic() - t0)))
            except subprocess.TimeoutExpired:
                pytest.fail(f"the SLURM sweep did not finish in {SWEEP_TIMEOUT_S:.0f} s; squeue: "
                            f"{squeue(env)}\n{(base / 'slurm.err').read_text()[-3000:]}")
        except BaseException:
            proc.kill()  # its SLURM jobs are cancelled when the cluster stops
            proc.wait()
            raise
    slurm_wall = time.monotonic() - t0
    assert proc.returncode == 0, (base / "slurm.out").read_text()[-2000:] + \
        (base / "slurm.err").read_text()[-4000:]

    # 2. the same sweep on this machine (joblib), no job interrupted
    loc = run(sweep_cmd(local, "hydra.launcher.n_jobs=2"), env, RUN_TIMEOUT_S)
    assert loc.returncode == 0, loc.stdout[-2000:] + loc.stderr[-3000:]
    return {"slurm": slurm, "local": local, "target": target, "key": key,
            "job_id": job_id, "snapshot": snapshot, "base": base, "slurm_wall_s": slurm_wall}


# ----------------------------------------------------------------------------- the checks
def test_sweep_goes_through_sbatch_and_fills_the_cache(sweeps, env, jobs):
    calls = sbatch_calls(env)
    assert len(calls) == 1, calls  # one job array for the whole sweep
    store = R.ResultStore(sweeps["slurm"])
    assert store.done_keys() == {j.key for j in jobs}
    sub = next(sweeps["slurm"].glob("sweeps/fig1_rewards/*/.submitit"))
    script_text = next(sub.glob("*/*_submission.sh")).read_text()
    for option in ("--partition=debug", f"--array=0-{len(jobs) - 1}", "--signal=USR2@",
                   "--time=10", "--cpus-per-task=1"):
        assert option in script_text, option
    assert not squeue(env)  # nothing left queued or running
    label = jobs[0].spec.profile_name
    assert sorted(store.index_keys(label, "fig1_rewards")) == sorted(j.key for j in jobs)
    multirun = next(sweeps["slurm"].glob("sweeps/fig1_rewards/*/multirun.yaml")).read_text()
    assert "CachedSlurmLauncher" in multirun


def test_records_equal_the_local_sweep(sweeps, jobs):
    slurm, local = R.ResultStore(sweeps["slurm"]), R.ResultStore(sweeps["local"])
    for j in jobs:  # the interrupted and requeued run's too
        a, b = slurm.load(j.key), local.load(j.key)
        assert a is not None and b is not None, j.spec.label()
        assert stripped(a) == stripped(b), j.spec.label()


def test_interrupted_job_was_requeued_and_resumed_from_its_checkpoint(sweeps, env, jobs):
    key, job_id = sweeps["key"], sweeps["job_id"]
    # SLURM requeued it once, and it completed
    show = run(["scontrol", "show", "job", job_id], env, 30)
    assert show.returncode == 0, show.stderr
    assert re.search(r"\bRestarts=1\b", show.stdout), show.stdout
    assert "JobState=COMPLETED" in show.stdout, show.stdout
    # submitit caught the signal as a time-out, checkpointed the call and requeued it
    folder = next(sweeps["slurm"].glob(f"sweeps/fig1_rewards/*/.submitit/{job_id}"))
    log = (folder / f"{job_id}_0_log.out").read_text() + (folder / f"{job_id}_0_log.err").read_text()
    assert "Caught signal SIGUSR2" in log and "this job is timed-out" in log, log[-3000:]
    assert "Exiting gracefully after preemption/timeout" in log, log[-3000:]
    assert log.count("Starting with JobEnvironment") >= 2, log[-3000:]
    # the loop checkpointed the iteration the signal came in before submitit's handler ran
    stopped = re.search(r"preemption: SIGUSR2 during iteration (\d+); checkpointed", log)
    assert stopped, log[-3000:]
    at = int(stopped.group(1))
    assert CHECKPOINT_ITER < at < 24, log[-3000:]
    # the requeued job continued from that checkpoint (it did not retrain from scratch) ...
    assert re.search(rf"resume: continuing \S+last\.pt from iteration {at} of 24", log), \
        log[-3000:]
    # ... and wrote the record the uninterrupted run writes
    got = R.ResultStore(sweeps["slurm"]).load(key)
    whole = R.ResultStore(sweeps["local"]).load(key)
    assert got is not None and whole is not None
    assert stripped(got) == stripped(whole)
    assert not (sweeps["slurm"] / "runs" / key / "checkpoints").exists()  # cleaned up


def test_figures_and_tables_build_as_from_a_local_sweep(sweeps, jobs, tmp_path):
    label = jobs[0].spec.profile_name
    pages, pngs = {}, {}
    meta = {"date": datetime.datetime(2000, 1, 1), "machine": "m", "command": "c"}
    for name, root in (("slurm", sweeps["slurm"]), ("local", sweeps["local"])):
        store = R.ResultStore(root)
        recs, missing = XF.figure_records(store, label, "fig1_rewards")
        assert len(recs) == len(jobs) and not missing
        (png, pdf), _ = XF.write_figure("fig1_rewards", recs, tmp_path / "figures")
        assert png.read_bytes()[:4] == b"\x89PNG" and pdf.read_bytes()[:4] == b"%PDF"
        pngs[name] = png.read_bytes()
        page = XF.results_page({"fig1_rewards": recs}, label=label,
                               figure_paths={"fig1_rewards": (png, pdf)},
                               docs_path=tmp_path / "results.md", meta=meta)
        pages[name] = [line for line in page.splitlines() if "wall time" not in line]
    assert pages["slurm"] == pages["local"]
    assert any("greedy" in line for line in pages["slurm"])
    assert pngs["slurm"] == pngs["local"]  # the same figure, pixel for pixel


def test_rerun_submits_nothing(sweeps, env, jobs):
    store = R.ResultStore(sweeps["slurm"])
    stamps = {k: store.record_path(k).stat().st_mtime_ns for k in store.done_keys()}
    before = sbatch_calls(env)
    out = run(sweep_cmd(sweeps["slurm"], *SLURM), env, RUN_TIMEOUT_S)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-3000:]
    assert sbatch_calls(env) == before
    text = out.stdout + out.stderr
    assert f"{len(jobs)} of {len(jobs)} jobs have a finished record; submitting 0" in text, text[-3000:]
    assert {k: store.record_path(k).stat().st_mtime_ns for k in store.done_keys()} == stamps
    newest = max(sweeps["slurm"].glob("sweeps/fig1_rewards/*"), key=lambda p: p.name)
    assert not (newest / ".submitit").exists()
    assert not squeue(env)


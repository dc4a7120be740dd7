"""Experiment configs, the result cache, a real joblib multirun, and the figure glue."""

from __future__ import annotations

import importlib.util
import itertools
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from uavmec.analysis.results import RunRecord, make_record
from uavmec.sweeps import figures as XF
from uavmec.sweeps import runs as R

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"
ALL4 = ("frl", "maddpg", "random", "greedy")
ALL5 = (*ALL4, "static")
SEEDS = (0, 1, 2)

# experiment → (keys of the tuple, the intended set of (policy, *axes, seed))
EXPECTED = {
    "fig1_rewards": ((), set(itertools.product(ALL4, SEEDS))),
    "fig2_trajectories": (("num_devices",), set(itertools.product(("frl",), (9, 18), SEEDS))),
    "fig3_aoi_vs_k": (("num_devices", "hop1_subcarriers"),
                      set(itertools.product(("frl", "frl+prior", "random", "greedy", "static"),
                                            (9, 15, 18), (2, 4), SEEDS))),
    "fig4_uav_compute": (("num_devices", "uav_compute"),
                         set(itertools.product((*ALL5, "frl+prior", "maddpg+prior"), (9, 15, 18, 24),
                                               (True, False), SEEDS))),
    "fig4b_high_load": (("num_devices", "uav_compute"),
                        set(itertools.product(("random", "greedy", "static"),
                                              (9, 15, 18, 24, 30), (True, False),
                                              SEEDS))),
    "fig5_noma_vs_ofdma": (("hop2_subcarriers", "noma_users"),
                           set(itertools.product(("frl", "frl+prior", "random", "greedy", "static"),
                                                 (1, 2, 3), (2, 1), SEEDS))),
    "fig6_frl_vs_maddpg_l": (("hop2_subcarriers", "noma_users"),
                             set(itertools.product((*ALL5, "frl+prior", "maddpg+prior"), (1, 2, 3),
                                                   (2, 1), SEEDS))),
    "fig9_frl_vs_maddpg": ((), set(itertools.product(
        ("frl", "maddpg", "frl[paper]", "maddpg[paper]", "frl+prior", "maddpg+prior", "random",
         "greedy", "greedy_obs"),
        (100, 101, 102, 103, 104)))),
    "fig11_frl_vs_maddpg_l_fresh": (("hop2_subcarriers", "noma_users"), set(itertools.product(
        ("frl", "maddpg", "frl[paper]", "maddpg[paper]", "random", "greedy"), (1, 2, 3), (2, 1),
        (100, 101, 102, 103, 104)))),
    "fig10_frl_ablation": ((), set(itertools.product(
        ("frl", "frl/no_local_critics", "frl/one_global_critic", "frl/no_federation",
         "frl/independent_init", "frl/policy_delay_1", "random", "greedy"),
        (100, 101, 102, 103, 104)))),
    "fig12_benchmarl_baselines": ((), set(itertools.product(
        ("frl", "maddpg", "greedy", "random",
         *(f"bm_{a}{b}" for a in ("mappo", "ippo", "maddpg", "masac") for b in ("", "[5x]"))),
        SEEDS))),
    "fig8_policies_vs_k": (("num_devices",),
                           set(itertools.product(("frl", "frl+prior", "maddpg", "maddpg+prior",
                                                  "greedy", "static", "random", "bm_mappo",
                                                  "bm_ippo", "bm_maddpg", "bm_masac"),
                                                 (9, 15, 18), SEEDS))),
}
TINY = ["env.num_devices=4", "env.num_uavs=2", "env.episode_slots=12", "profile=smoke",
        "profile.eval_episodes=2"]


def tup(job: R.Job, axes: tuple[str, ...]) -> tuple:
    return (job.spec.policy, *(getattr(job.spec.env, a) for a in axes), job.spec.seed)


@pytest.fixture(scope="module")
def plan() -> dict[str, list[R.Job]]:
    return {name: R.expand_experiment(name) for name in EXPECTED}


# ----------------------------------------------------------------------------- configs
def test_experiment_list_matches_figures():
    assert R.list_experiments() == sorted(EXPECTED) == sorted(XF.EXPERIMENTS)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_experiment_composes_with_sweeper_params(name):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("sweep", overrides=[f"+experiment={name}"], return_hydra_config=True)
    assert cfg.experiment_name == name
    params = OmegaConf.to_container(cfg.hydra.sweeper.params)
    assert "seed" in params and "algo" in params
    assert cfg.hydra.launcher._target_.endswith("JoblibLauncher")
    assert cfg.hydra.launcher.n_jobs == 2


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_experiment_expands_to_intended_runs(name, plan):
    axes, want = EXPECTED[name]
    jobs = list({j.key: j for j in plan[name]}.values())  # a heuristic ignores `learning`
    assert len(jobs) == len(want)
    assert {tup(j, axes) for j in jobs} == want  # different configs, different keys
    # everything not on an axis is the default scenario
    for j in jobs:
        env = j.spec.env
        for key, default in (("num_devices", 15), ("hop1_subcarriers", 4),
                             ("hop2_subcarriers", 3), ("noma_users", 2), ("uav_compute", True)):
            if key not in axes:
                assert getattr(env, key) == default, (name, key)
        assert j.spec.profile["name"] == "quick"


def test_fast_expansion_equals_hydra_compose():
    over = ["profile=smoke", "env.noma_users=1", "seed=4"]
    fast = R.expand_experiment("fig1_rewards", over)
    exact = R.expand(["+experiment=fig1_rewards", *over], exact=True)
    assert [j.overrides for j in fast] == [j.overrides for j in exact]
    assert [j.key for j in fast] == [j.key for j in exact]


def test_identical_runs_share_a_key(plan):
    def key(name, algo, seed, **env):
        hits = [j for j in plan[name] if j.spec.policy == algo and j.spec.seed == seed
                and all(getattr(j.spec.env, k) == v for k, v in env.items())]
        assert len({j.key for j in hits}) == 1, (name, algo, env)  # fig. 8: a heuristic's
        return hits[0].key  # two jobs (one per learning track) are one run

    for algo in ("frl", "maddpg", "greedy"):
        default = key("fig1_rewards", algo, 0)
        assert default == key("fig4_uav_compute", algo, 0, num_devices=15, uav_compute=True)
        assert default == key("fig6_frl_vs_maddpg_l", algo, 0, hop2_subcarriers=3, noma_users=2)
    assert key("fig2_trajectories", "frl", 1, num_devices=18) == key(
        "fig3_aoi_vs_k", "frl", 1, num_devices=18, hop1_subcarriers=4)
    assert key("fig5_noma_vs_ofdma", "frl", 2, hop2_subcarriers=1, noma_users=1) == key(
        "fig6_frl_vs_maddpg_l", "frl", 2, hop2_subcarriers=1, noma_users=1)
    assert key("fig8_policies_vs_k", "frl", 0, num_devices=9) == key(
        "fig3_aoi_vs_k", "frl", 0, num_devices=9, hop1_subcarriers=4)
    assert key("fig8_policies_vs_k", "static", 1, num_devices=18) == key(
        "fig4_uav_compute", "static", 1, num_devices=18, uav_compute=True)
    # the union is what reproduce_figures runs
    unique = {j.key: j for js in plan.values() for j in js}
    policies = [j.spec.policy for j in unique.values() if j.spec.learned]
    assert key("fig4b_high_load", "greedy", 2, num_devices=18, uav_compute=False) == key(
        "fig4_uav_compute", "greedy", 2, num_devices=18, uav_compute=False)
    # fig. 4 at K = 24 adds 2 learned × 2 modes × 3 seeds (its heuristics are fig. 4b's);
    # fig. 4b adds K = 24, 30 × 2 modes × 3 fixed policies × 3 seeds to fig. 4's heuristic
    # runs; fig. 9 6 learned (2 algorithms × 3 tracks) × 5 fresh seeds and 3 heuristics × 5
    # seeds; fig. 10 5 ablations × the same 5 seeds (its full FRL and heuristics are fig. 9's);
    # fig. 11 fig. 6's 6 L settings less the default (fig. 9's) × 2 learned × 2 tracks and 2
    # heuristics × 5 seeds
    assert key("fig11_frl_vs_maddpg_l_fresh", "maddpg", 103, hop2_subcarriers=3,
               noma_users=2) == key("fig9_frl_vs_maddpg", "maddpg", 103)
    # fig. 12 adds 4 BenchMARL algorithms × 2 budgets × 3 seeds (its FRL, MADDPG and
    # heuristics are fig. 1's)
    assert key("fig12_benchmarl_baselines", "frl", 1) == key("fig1_rewards", "frl", 1)
    baselines = [j for j in unique.values() if j.spec.kind == "baseline"]
    # fig. 8 adds MAPPO, IPPO, MADDPG and MASAC at the profile's frames at K = 9 and 18
    # (4 × 2 × 3; K = 15: fig. 12's)
    assert key("fig8_policies_vs_k", "bm_ippo", 2, num_devices=15) == key(
        "fig12_benchmarl_baselines", "bm_ippo", 2)
    # figs. 3, 4 and 6 add the prior variants: FRL + prior at F = 2 (3 K × 3 seeds), both at
    # fig. 4's relay-only K and at K = 24 (5 settings × 2 × 3) and at fig. 6's 5 non-default L
    # settings (× 2 × 3; fig. 5's are these)
    assert len(unique) == 219 + 12 + 9 + 30 + 30 + 36 + 45 + 25 + 150 + 24 + 24
    assert len(baselines) == 48
    assert len(policies) == 93 + 12 + 9 + 30 + 30 + 30 + 25 + 100
    ablated = {f"frl/{n}": 5 for n in ("no_local_critics", "one_global_critic", "no_federation",
                                        "independent_init", "policy_delay_1")}
    assert {p: policies.count(p) for p in set(policies)} == {
        "frl": 47 + 6 + 25, "maddpg": 38 + 6 + 25, "frl+prior": 9 + 3 * 3 + 5 * 3 + 5 * 3 + 5,
        "maddpg+prior": 9 + 5 * 3 + 5 * 3 + 5,
        "frl[paper]": 5 + 25, "maddpg[paper]": 5 + 25, **ablated}


def test_profile_tracks_are_the_profiles_defaults():
    """The policy labels' default track per profile (``PROFILE_TRACK``) is what each
    ``conf/profile/<name>.yaml`` chooses in its defaults list."""
    from uavmec.analysis.results import PROFILE_TRACK

    for name, track in PROFILE_TRACK.items():
        text = (CONF / "profile" / f"{name}.yaml").read_text()
        assert f"/learning@_global_.learning: {track}" in text, name


def test_prior_tracks_are_the_learner_with_the_greedy_prior():
    over = ["profile=smoke", "seed=2"]
    for base in R.LEARNED_ALGOS:
        job = R.expand([f"algo={base}", "learning=paper_prior", *over])[0]
        assert job.spec.algo == base and job.spec.policy == f"{base}+prior"
        assert job.spec.learning == "paper_prior"
        assert job.key == R.expand([f"algo={base}", "learning.prior=greedy", *over])[0].key
        assert job.key != R.expand([f"algo={base}", *over])[0].key


def test_key_ignores_names_and_dirs_but_not_settings():
    base = R.expand(["algo=frl", *TINY])[0].key
    assert R.expand(["algo=frl", *TINY, "experiment_name=other", "results_dir=/tmp/x",
                     "device=cuda", "threads=4", "logger=csv"])[0].key == base
    assert R.expand(["algo=frl", *TINY, "env.area_m=200"])[0].key == base  # 200 == 200.0
    assert R.expand(["algo=frl", *TINY, "seed=1"])[0].key != base
    assert R.expand(["algo=maddpg", *TINY])[0].key != base
    assert R.expand(["algo=frl", *TINY, "algo.federation_weight=1.0"])[0].key != base
    assert R.expand(["algo=frl", *TINY, "profile.iterations=25"])[0].key != base
    assert R.expand(["algo=frl", *TINY, "env.fading=false"])[0].key != base
    # env=ofdma is env.noma_users=1
    assert R.expand(["env=ofdma", "seed=3"])[0].key == R.expand(["env.noma_users=1", "seed=3"])[0].key
    # heuristics do not depend on training settings: shared by the quick and paper profiles
    g = R.expand(["algo=greedy", "profile=quick"])[0].key
    assert g == R.expand(["algo=greedy", "profile=paper"])[0].key
    assert R.expand(["algo=frl", "profile=quick"])[0].key != R.expand(
        ["algo=frl", "profile=paper"])[0].key
    # index labels: name and hash of the profile node, so budgets never mix
    quick = R.expand(["profile=quick"])[0].spec.profile_name
    label = R.expand(["profile=quick", "profile.iterations=60"])[0].spec.profile_name
    assert quick.startswith("quick-") and label.startswith("quick-") and label != quick
    assert len(label) == len("quick-") + 8


def test_command_line_replaces_an_experiment_axis():
    jobs = R.expand_experiment("fig3_aoi_vs_k", ["env.hop1_subcarriers=2,4,8", "seed=0,1,2,3,4",
                                                 "algo=frl"])
    assert len(jobs) == 3 * 3 * 5 * 2  # × the experiment's two learning tracks
    jobs = R.expand_experiment("fig3_aoi_vs_k", ["env.hop1_subcarriers=2,4,8", "seed=0,1,2,3,4",
                                                 "algo=frl", "learning=cpu"])
    assert len(jobs) == 3 * 3 * 5
    assert {j.spec.env.hop1_subcarriers for j in jobs} == {2, 4, 8}


def test_slurm_launcher_composes():
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")  # the `cluster` extra
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("sweep", overrides=["+experiment=fig3_aoi_vs_k", "hydra/launcher=slurm",
                                          "hydra.launcher.partition=cpu"],
                      return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_.endswith("uavmec_slurm_launcher.cached_slurm.CachedSlurmLauncher")
    assert launcher.partition == "cpu" and launcher.timeout_min > 0 and launcher.cpus_per_task >= 1


def test_slurm_sweep_of_finished_runs_submits_nothing(tmp_path):
    """Every record cached: the SLURM launcher answers the jobs itself, no sbatch (none here:
    the shim on PATH fails and leaves a mark). The real cluster path: tests/test_cluster.py."""
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    results = tmp_path / "results"
    for algo in ("greedy", "random"):
        assert R.run_job(tiny_cfg(results, f"algo={algo}", "experiment_name=first"))["status"] == "ran"
    shim = tmp_path / "bin"
    shim.mkdir()
    (shim / "sbatch").write_text(f'#!/bin/sh\ntouch "{tmp_path}/called"\nexit 1\n')
    (shim / "sbatch").chmod(0o755)
    cmd = [sys.executable, "-m", "uavmec.sweep", "-m", "algo=greedy,random", *TINY,
           f"results_dir={results}", "experiment_name=again", "hydra/launcher=slurm"]
    env = dict(os.environ, WANDB_MODE="disabled", PATH=f"{shim}{os.pathsep}{os.environ['PATH']}")
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=env, timeout=240)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    assert "2 of 2 jobs have a finished record; submitting 0" in proc.stdout + proc.stderr
    assert not (tmp_path / "called").exists()
    store = R.ResultStore(results)
    label = R.expand(TINY)[0].spec.profile_name
    assert store.index_keys(label, "again") == store.index_keys(label, "first")
    assert len(store.index_keys(label, "again")) == 2
    assert not list(results.glob("sweeps/again/*/.submitit"))


# ----------------------------------------------------------------------------- the cache
def tiny_cfg(tmp_path: Path, *extra: str):
    with R.compose_context():
        return compose("sweep", overrides=[*TINY, f"results_dir={tmp_path}", *extra])


def test_second_run_is_a_skip(tmp_path):
    cfg = tiny_cfg(tmp_path, "algo=greedy", "experiment_name=t")
    first = R.run_job(cfg)
    path = R.ResultStore(tmp_path).record_path(first["key"])
    stamp = path.stat().st_mtime_ns
    second = R.run_job(cfg)
    assert (first["status"], second["status"]) == ("ran", "cached")
    assert second["key"] == first["key"] and second["aoi_bs"] == first["aoi_bs"]
    assert path.stat().st_mtime_ns == stamp
    rec = RunRecord.from_dict(json.loads(path.read_text()))
    assert rec.algo == "greedy" and rec.extra["key"] == first["key"] and rec.trajectory
    assert rec.lower_bound_bs is not None and rec.eval_rewards is not None
    store = R.ResultStore(tmp_path)
    label = R.spec_from_cfg(cfg).profile_name
    assert label.startswith("smoke-")
    assert store.index_keys(label, "t") == [first["key"]]


def test_partial_state_is_not_a_finished_record(tmp_path):
    cfg = tiny_cfg(tmp_path, "algo=random")
    spec = R.spec_from_cfg(cfg)
    store = R.ResultStore(tmp_path)
    path = store.record_path(spec.key)
    path.parent.mkdir(parents=True)
    (path.parent / f".{path.name}.abc123.tmp").write_text('{"algo": "ran')  # interrupted write
    assert not store.is_done(spec.key) and spec.key not in store.done_keys()
    path.write_text('{"algo": "random", "seed": 0')  # truncated
    assert store.load(spec.key) is None and not store.is_done(spec.key)
    path.write_text(json.dumps({"algo": "random"}))  # valid JSON, not a record
    assert not store.is_done(spec.key)
    assert R.run_job(cfg)["status"] == "ran"
    assert store.is_done(spec.key)


def test_unfinished_training_resumes_then_cleans_up(tmp_path, monkeypatch):
    import uavmec.training.loop as loop

    calls = []
    real_train = loop.train

    def killed(*args, **kwargs):
        calls.append(kwargs["resume"])
        ckpt = Path(kwargs["run_dir"]) / "checkpoints" / "last.pt"
        ckpt.parent.mkdir(parents=True, exist_ok=True)
        ckpt.write_bytes(b"partial")
        raise KeyboardInterrupt  # killed mid-run

    cfg = tiny_cfg(tmp_path, "algo=frl", "profile.iterations=2", "profile.warmup_iters=1",
                   "profile.updates_per_iter=1", "profile.num_envs=2",
                   "profile.checkpoint_every=1")
    store = R.ResultStore(tmp_path)
    key = R.spec_from_cfg(cfg).key
    monkeypatch.setattr(loop, "train", killed)
    with pytest.raises(KeyboardInterrupt):
        R.run_job(cfg)
    assert not store.is_done(key) and (store.run_dir(key) / "checkpoints" / "last.pt").exists()

    def resumed(*args, **kwargs):
        calls.append(kwargs["resume"])
        (Path(kwargs["run_dir"]) / "checkpoints" / "last.pt").unlink()  # the partial file is not a real checkpoint: train afresh
        return real_train(*args, **kwargs)

    monkeypatch.setattr(loop, "train", resumed)
    out = R.run_job(cfg)
    assert out["status"] == "ran" and calls == [True, True]
    rec = store.load(key)
    assert rec.algo == "frl" and rec.train_rewards and set(rec.train_rewards) == {"uav", "bs"}
    assert rec.trajectory and rec.extra["profile"] == "smoke"
    assert not (store.run_dir(key) / "checkpoints").exists()  # removed once the record exists
    assert R.run_job(cfg)["status"] == "cached"


# ----------------------------------------------------------------------------- multirun
def test_tiny_joblib_multirun_is_aggregated(tmp_path):
    cmd = [sys.executable, "-m", "uavmec.sweep", "-m", "algo=greedy,random", *TINY,
           "hydra.launcher.n_jobs=2", f"results_dir={tmp_path}", "experiment_name=tiny"]
    env = dict(os.environ, WANDB_MODE="disabled")
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=env, timeout=240)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    store = R.ResultStore(tmp_path)
    label = R.expand(TINY)[0].spec.profile_name
    keys = store.index_keys(label, "tiny")
    assert len(keys) == 2 and len(store.done_keys()) == 2
    records, missing = XF.figure_records(store, label, "tiny")
    assert not missing and sorted(r.algo for r in records) == ["greedy", "random"]
    sweeps = list((tmp_path / "sweeps" / "tiny").glob("*/multirun.yaml"))
    assert sweeps and "JoblibLauncher" in sweeps[0].read_text()


# ----------------------------------------------------------------------------- figures
def synthetic(job: R.Job) -> RunRecord:
    s, e = job.spec, job.spec.env
    name, _, track = s.policy.partition("[")  # frl[paper]: another track, worse
    name, _, ablated = name.partition("/")  # frl/no_local_critics: one part removed, worse
    base = {"frl": 6.0, "maddpg": 8.0, "frl+prior": 5.5, "maddpg+prior": 7.5, "greedy": 10.0,
            "static": 11.0, "random": 25.0, "greedy_obs": 10.0, "bm_mappo": 24.0, "bm_ippo": 23.5,
            "bm_maddpg": 30.0, "bm_masac": 27.0}[name] \
        + (12.0 if track else 0.0) + (0.5 if ablated else 0.0)
    aoi = base + 0.3 * e.num_devices - 0.5 * e.hop1_subcarriers - 0.4 * e.hop2_subcarriers \
        + (1.0 if e.noma_users == 1 else 0.0) + (0.5 if not e.uav_compute else 0.0) + 0.2 * s.seed
    kw = {}
    if s.learned:
        kw["train_rewards"] = {"uav": [-3.0 + 0.05 * i for i in range(12)],
                               "bs": [-5.0 + 0.1 * i + 0.1 * s.seed for i in range(12)]}
    kw["eval_rewards"] = {"uav": -aoi / 10, "bs": -aoi / 8}
    m, k = e.num_uavs, e.num_devices
    kw["trajectory"] = {"uav_xy": [[[30.0 + 35 * j + t, 100.0 + t] for j in range(m)]
                                   for t in range(5)],
                        "devices": [[10.0 + 10 * i, 50.0 + 5 * (i % 3)] for i in range(k)],
                        "bs": [100.0, 100.0], "coverage_radius_m": 60.0}
    # what a real record states, so that its policy label is the job's (frl[paper], ablations)
    named = {"learning": s.learning, "profile": s.profile_name.split("-")[0],
             "options": s.options(), "frames": 20_000} if s.learned else {}
    if s.kind == "baseline":
        named = {"options": s.algo_config, "frames": s.algo_config["frames"]}
    rec = make_record(algo=s.algo, seed=s.seed, cfg=e, aoi_uav=aoi / 2, aoi_bs=aoi,
                      wall_s=1.0, extra={"key": job.key, "algo_config": s.algo_config,
                                         "eval_seed": s.seed + s.eval_seed_offset, **named},
                      **kw)
    assert rec.policy == s.policy, (rec.policy, s.policy)
    return rec


def load_script(name: str):
    """``experiments/<name>.py`` as a module (the scripts are not a package)."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "experiments" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def load_reproduce():
    return load_script("reproduce_figures")


def test_every_figure_and_results_page_from_synthetic_records(tmp_path, plan):
    store = R.ResultStore(tmp_path / "results")
    for name, jobs in plan.items():
        for j in jobs:
            if not store.is_done(j.key):
                store.save(j.key, synthetic(j))
    mod = load_reproduce()
    figs, docs = tmp_path / "figs", tmp_path / "docs" / "results.md"
    rc = mod.main(["profile=quick", "aggregate_only=false", f"results_dir={store.root}",
                   f"figures_dir={figs}", f"docs={docs}"])  # everything cached: index only
    assert rc == 0
    label = plan["fig1_rewards"][0].spec.profile_name
    for name in EXPECTED:
        assert len(store.index_keys(label, name)) == len({j.key for j in plan[name]})
        png, pdf = figs / f"{name}.png", figs / f"{name}.pdf"
        assert png.read_bytes()[:4] == b"\x89PNG" and pdf.read_bytes()[:4] == b"%PDF"
    text = docs.read_text()
    for part in ("## Claims", "FRL vs MADDPG", "FRL+prior vs MADDPG+prior",
                 "UAV compute vs relay-only: crossing", "PD-NOMA vs OFDMA",
                 "Communication overhead", "How this was produced", "total wall time",
                 "Per-figure tables", "](../figs/fig3_aoi_vs_k.png)",
                 "](../figs/fig8_policies_vs_k.png)"):
        assert part in text, part
    assert "604 unique runs (377 trained" in text  # figs. 3, 4, 6, 9, 11 add 141 trainings
    # synthetic AoI: a deterministic function of the setting plus 0.2·seed: every claim row has
    # an interval and a verdict; the model claims agree (NOMA, UAV compute lower, more
    # subcarriers lower, more devices higher) except "relay-only better below 16"
    from test_claims import check_claim_rows
    rows = check_claim_rows(text)
    by = {}
    for r in rows:
        by.setdefault(r[2], set()).add(r[9].strip("*"))
    assert by["PD-NOMA vs OFDMA"] == {"agrees"}, [r for r in rows if r[2] == "PD-NOMA vs OFDMA" and "agrees" not in r[9]]
    assert by["FRL vs MADDPG"] == {"agrees"} and by["FRL+prior vs MADDPG+prior"] == {"agrees"}


def test_aggregate_reports_missing_and_refuses_empty(tmp_path):
    store = R.ResultStore(tmp_path)
    store.add_to_index("quick-00000000", "fig1_rewards", "0123456789abcdef")  # never finished
    with pytest.raises(XF.NoRecords, match="no run records"):
        XF.aggregate(label="quick-00000000", results_dir=tmp_path, figures_dir=tmp_path / "f",
                     docs=tmp_path / "r.md", experiments=["fig1_rewards", "fig2_trajectories"])
    assert not (tmp_path / "f").exists() and not (tmp_path / "r.md").exists()


def test_reproduce_refuses_bad_input_before_work(tmp_path, capsys):
    mod = load_reproduce()
    assert mod.main(["experiments=fig9", f"results_dir={tmp_path}"]) == 2
    assert mod.main(["env.num_devices=0", "experiments=fig1_rewards",
                     f"results_dir={tmp_path}"]) == 2
    assert "num_devices" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        mod.parse(["profile"])
    assert not (tmp_path / "records").exists()

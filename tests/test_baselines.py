"""Other frameworks' algorithms as sweep jobs (``algo=bm_<algorithm>``, :mod:`uavmec.registry`'s
baselines; fig. 12): their names, keys, budgets, labels and refusals, in the main venv
(training one is ``tests/test_benchmarl.py``'s, in ``.venv-benchmarl``).

* every BenchMARL baseline is a registered ``baseline``, in the one namespace of policies;
* a job's resolved options state the framework, its version, the algorithm, the frames (the
  profile's ``iterations × num_envs × steps_per_iter`` times ``budget``) and the MLP widths,
  and its key hashes exactly those: ``bm_mappo_5x`` is ``bm_mappo algo.budget=5``;
* fig. 12 shares fig. 1's FRL, MADDPG and heuristic runs (the same keys);
* a bad option is refused naming ``algo.<key>``; without the extra a job is refused naming
  how to install it, and ``reproduce_figures`` refuses before any work.
"""

from __future__ import annotations

import importlib.util
import sys

import pytest

from uavmec import registry
from uavmec.analysis.results import make_record, policy_label
from uavmec.env.config import EnvConfig
from uavmec.errors import UsageError
from uavmec.sweeps import runs as R

from test_experiments import load_script

HAS_BENCHMARL = importlib.util.find_spec("benchmarl") is not None
BASELINES = ("bm_mappo", "bm_ippo", "bm_maddpg", "bm_masac")


def test_benchmarl_algorithms_are_baselines_in_the_one_namespace():
    for name in (*BASELINES, "bm_iddpg", "bm_isac"):
        assert registry.kind_of(name) == "baseline", name
        entry = registry.BASELINES[name]
        assert entry.algorithm == name[3:] and entry.extra == "benchmarl"
        assert entry.version == registry.BENCHMARL_VERSION
    assert set(BASELINES) <= set(registry.policy_names())
    with pytest.raises(ValueError, match="already a baseline"):
        registry.register_heuristic("bm_mappo", object)


def _job(*overrides: str) -> R.Job:
    (job,) = R.expand(list(overrides))
    return job


def test_a_baseline_job_states_its_framework_frames_and_widths():
    job = _job("algo=bm_masac", "profile=quick", "seed=1")
    assert job.spec.kind == "baseline" and not job.spec.learned
    assert job.spec.algo_config == {
        "name": "bm_masac", "framework": "benchmarl", "version": registry.BENCHMARL_VERSION,
        "algorithm": "masac", "budget": 1, "frames": 50 * 16 * 25, "hidden": [128, 128]}
    smoke = _job("algo=bm_masac", "profile=smoke", "seed=1")
    assert smoke.spec.algo_config["frames"] == 24 * 8 * 25  # the profile's own frames
    assert smoke.key != job.key
    five = _job("algo=bm_masac_5x", "profile=quick", "seed=1")
    assert five.spec.algo_config["frames"] == 5 * 20_000 and five.spec.policy == "bm_masac[5x]"
    assert five.key == _job("algo=bm_masac", "algo.budget=5", "profile=quick", "seed=1").key
    assert five.key != job.key and job.spec.policy == "bm_masac"
    # the key hashes what determines the result: the training track of the learners does not
    assert job.key == _job("algo=bm_masac", "profile=quick", "seed=1", "learning=paper").key
    assert job.key != _job("algo=bm_masac", "profile=quick", "seed=2").key
    assert job.key != _job("algo=bm_masac", "algo.hidden=[64,64]", "profile=quick",
                           "seed=1").key
    assert job.key != _job("algo=bm_masac", "profile=quick", "seed=1",
                           "env.num_devices=9").key


def test_a_records_label_is_read_from_its_stated_budget():
    rec = make_record(algo="bm_ippo", seed=0, cfg=EnvConfig(), aoi_uav=1.0, aoi_bs=2.0,
                      extra={"options": {"budget": 5, "frames": 100_000}})
    assert rec.policy == "bm_ippo[5x]"
    assert policy_label("bm_ippo", options={"budget": 1}) == "bm_ippo"
    assert policy_label("bm_ippo", options={"budget": 0.5}) == "bm_ippo[0.5x]"


@pytest.mark.parametrize(("override", "needle"), [
    ("algo.budget=0", "algo.budget"), ("algo.budget=true", "algo.budget"),
    ("algo.hidden=[]", "algo.hidden"), ("algo.hidden=[16,-1]", "algo.hidden"),
    ("+algo.lr=0.1", "algo.lr")])
def test_bad_baseline_options_are_refused_naming_the_key(override, needle):
    with pytest.raises(UsageError, match=needle.replace(".", r"\.")):
        R.expand(["algo=bm_mappo", override])


def test_fig12_shares_fig1s_learner_and_heuristic_runs():
    fig12 = R.expand_experiment("fig12_benchmarl_baselines")
    assert len(fig12) == 12 * 3
    by_policy: dict[str, set[int]] = {}
    for j in fig12:
        by_policy.setdefault(j.spec.policy, set()).add(j.spec.seed)
        assert j.spec.env == EnvConfig()  # the default scenario
    assert set(by_policy) == {"frl", "maddpg", "greedy", "random", *BASELINES,
                              *(f"{b}[5x]" for b in BASELINES)}
    assert all(seeds == {0, 1, 2} for seeds in by_policy.values())
    fig1 = {j.key for j in R.expand_experiment("fig1_rewards")}
    shared = {j.key for j in fig12 if j.spec.kind != "baseline"}
    assert len(shared) == 12 and shared <= fig1


@pytest.mark.skipif(HAS_BENCHMARL, reason="checks the refusal where the extra is absent")
def test_without_the_extra_a_baseline_job_is_refused_naming_it(tmp_path):
    from hydra import compose

    with R.compose_context():
        cfg = compose("sweep", overrides=["algo=bm_mappo", "profile=smoke",
                                          f"results_dir={tmp_path}"])
    with pytest.raises(UsageError, match=r"make setup-benchmarl"):
        R.run_job(cfg)
    assert not (tmp_path / "records").exists()


def test_reproduce_figures_finds_a_python_with_the_extra_or_refuses_before_work(tmp_path,
                                                                                monkeypatch):
    mod = load_script("reproduce_figures")
    assert mod.python_for(set()) == sys.executable
    assert mod.python_for({"no_such_framework_here"}) is None
    plan = R.expand_experiment("fig12_benchmarl_baselines", ["profile=smoke", "seed=0"])
    assert mod.needed_extras(plan, set()) == {"benchmarl"}
    assert mod.needed_extras(plan, {j.key for j in plan}) == set()  # all cached: none needed
    monkeypatch.setattr(mod, "python_for", lambda extras: None)
    code = mod.main(["profile=smoke", "experiments=fig12_benchmarl_baselines", "seed=0",
                     f"results_dir={tmp_path / 'results'}", f"figures_dir={tmp_path / 'fig'}",
                     f"docs={tmp_path / 'results.md'}"])
    assert code == 2
    assert not (tmp_path / "results" / "records").exists()  # nothing ran

"""The guides' example files run, and the docs keep their size budget and their links.

* ``docs/examples/scenario.py`` + ``conf/env/dense_ofdma.yaml`` (docs/guides/add-a-scenario.md):
  the scenario composes through ``hydra.searchpath`` into an ``EnvConfig`` with its values,
  the sweep app expands it, and ``greedy`` on it stays above the analytic lower bound;
* ``docs/examples/speed_figure.py`` + ``conf/experiment/speed_vs_aoi.yaml``
  (docs/guides/add-a-figure.md): the experiment expands from outside ``conf/``, the figure
  registered from the user's module is drawn by the framework from synthetic records, and
  it plots the records' means;
* every top-level ``docs/*.md`` ≤ 40 KB, all of them together ≤ 160 KB; every relative link in
  ``docs/*.md``, ``docs/guides/*.md``, ``docs/notes/*.md`` and ``README.md`` names a file
  that exists.
"""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from uavmec.analysis.lower_bound import lower_bound_bs_aoi
from uavmec.analysis.results import make_record
from uavmec.env.config import EnvConfig
from uavmec.sweeps import figures as XF
from uavmec.sweeps import runs as R

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
EXAMPLES = DOCS / "examples"
KB = 1024  # bytes, as the project counts them (docs/model.md §3: 1 KB = 8192 bit)
PAGE_LIMIT = 40 * KB
TOTAL_LIMIT = 160 * KB  # every top-level page, docs/results.md (written by make figures) included


def load_example(name: str):
    """``docs/examples/<name>.py`` as a module (the examples are not a package)."""
    spec = importlib.util.spec_from_file_location(f"uavmec_example_{name}", EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


# ----------------------------------------------------------------------------- a scenario
def test_example_scenario_composes_and_greedy_stays_above_the_bound() -> None:
    ex = load_example("scenario")
    cfg = ex.scenario()
    want = EnvConfig().replace(num_devices=30, noma_users=1, max_step_m=1.0,
                               task_data_kb=(10.0, 30.0))
    assert cfg == want  # the file's four keys, every other key the default scenario's
    # a command-line key still overrides the file
    assert ex.scenario(overrides=("env.fading=false",)).fading is False
    out = ex.evaluate_greedy(cfg, episodes=2)
    bound = lower_bound_bs_aoi(cfg)
    assert out["lower_bound_bs"] == bound > 0.0
    assert out["aoi_uav"] <= out["aoi_bs"]
    assert out["aoi_bs"] > bound, out


def test_example_scenario_is_what_the_sweep_app_runs() -> None:
    ex = load_example("scenario")
    jobs = R.expand([ex.SEARCHPATH, "env=dense_ofdma", "algo=greedy", "seed=0,1"], exact=True)
    assert [j.spec.seed for j in jobs] == [0, 1]
    assert all(j.spec.env == ex.scenario() for j in jobs)
    assert jobs[0].key != R.expand(["algo=greedy", "seed=0"])[0].key  # a run of its own


# ----------------------------------------------------------------------------- a heuristic
def test_example_heuristic_registers_once_and_runs_in_evaluate_and_the_sweep_app(tmp_path):
    """``docs/examples/hover.py`` (docs/guides/add-an-algorithm.md): one registry entry makes
    it a policy of ``make_heuristic`` and of the sweep app (its YAML on the search path); the
    UAVs never move, and its BS AoI stays above the analytic lower bound."""
    import torch
    from hydra import compose

    from uavmec import make_env, registry
    from uavmec.policies import make_heuristic, register_heuristic

    ex = load_example("hover")
    assert registry.kind_of("hover") == "heuristic" and "hover" in registry.policy_names()
    with pytest.raises(ValueError, match="already a learned"):
        register_heuristic("frl", ex.HoverPolicy)  # one namespace for both kinds
    cfg = EnvConfig(num_devices=4, num_uavs=2, episode_slots=12)
    env = make_env(batch_size=(3,), seed=0, num_devices=4, num_uavs=2, episode_slots=12)
    td = env.rollout(12, make_heuristic("hover", cfg), break_when_any_done=False)
    pos = td.get(("next", "info", "uav_pos"))
    assert torch.equal(pos, td.get(("info", "uav_pos"))[:, :1].expand_as(pos))
    over = [f"hydra.searchpath=[file://{EXAMPLES / 'conf'}]", "algo=hover",
            f"imports=[{EXAMPLES / 'hover.py'}]", "env.num_devices=4", "env.num_uavs=2",
            "env.episode_slots=12", "profile=smoke", "profile.eval_episodes=2",
            f"results_dir={tmp_path}", "seed=0"]
    job = R.expand(over, exact=True)[0]
    assert job.spec.policy == "hover" and not job.spec.learned
    with R.compose_context():
        out = R.run_job(compose("sweep", overrides=over))
    assert out["status"] == "ran" and out["aoi_bs"] > lower_bound_bs_aoi(job.spec.env) > 0.0


# ----------------------------------------------------------------------------- a figure
def _records(jobs: list[R.Job]):
    """Synthetic records of every job, three seeds each: BS AoI falls with D, by policy."""
    base = {"greedy": 12.0, "static": 14.0, "random": 26.0}
    out = []
    for j in jobs:
        s = j.spec
        for seed in (0, 1, 2):
            aoi = base[s.policy] - 2.0 * s.env.max_step_m + 0.5 * seed
            out.append(make_record(algo=s.algo, seed=seed, cfg=s.env, aoi_uav=aoi / 2,
                                   aoi_bs=aoi, wall_s=1.0,
                                   extra={"key": f"{j.key}-{seed}"}))
    return out


def test_example_figure_from_outside_the_framework(tmp_path, monkeypatch) -> None:
    ex = load_example("speed_figure")
    # the experiment file is found through hydra.searchpath; command-line axes replace its own
    jobs = ex.jobs(["algo=greedy,random", "env.max_step_m=1.0,4.0", "seed=0"])
    assert sorted((j.spec.policy, j.spec.env.max_step_m) for j in jobs) == [
        ("greedy", 1.0), ("greedy", 4.0), ("random", 1.0), ("random", 4.0)]
    grid = OmegaConf.load(EXAMPLES / "conf" / "experiment" / f"{ex.EXPERIMENT}.yaml")
    assert grid.experiment_name == ex.EXPERIMENT
    assert dict(grid.hydra.sweeper.params) == {"algo": "greedy,static,random",
                                               "env.max_step_m": "0.5,1.0,2.0,4.0",
                                               "seed": "0,1,2"}

    monkeypatch.setitem(XF.FIGURES, ex.EXPERIMENT, None)  # restored after the test
    spec = ex.register()
    assert XF.FIGURES[ex.EXPERIMENT] is spec
    records = _records(jobs)

    # the framework's own drawing path, with the spec registered from the user's module
    (png, pdf), warnings = XF.write_figure(ex.EXPERIMENT, records, tmp_path / "figs")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and pdf.stat().st_size > 0
    assert png == tmp_path / "figs" / f"{ex.EXPERIMENT}.png"

    # what it plots: one line per policy through the seed means, and the bound
    ax = ex.figure(records).axes[0]
    lines = {line.get_label(): line for line in ax.get_lines()}
    bound = lower_bound_bs_aoi(EnvConfig())  # D does not enter the bound
    for policy, label, base in (("greedy", "greedy", 12.0), ("random", "random", 26.0)):
        line = lines[label]
        assert list(line.get_xdata()) == [1.0, 4.0]
        assert list(line.get_ydata()) == pytest.approx([base - 2.0 + 0.5, base - 8.0 + 0.5])
    assert list(lines["lower bound"].get_ydata()) == pytest.approx([bound, bound])
    assert ax.get_xlabel().startswith("largest UAV move")

    # aggregate(): the records of exactly the sweep's jobs, from a result store
    store = R.ResultStore(tmp_path / "results")
    for j in jobs:
        store.save(j.key, next(r for r in records if r.extra["key"] == f"{j.key}-0"))
    out = XF.aggregate(label=jobs[0].spec.profile_name, results_dir=store.root,
                       figures_dir=tmp_path / "agg", docs=None, experiments=[ex.EXPERIMENT],
                       expected={ex.EXPERIMENT: [(j.key, j.spec.label()) for j in jobs]})
    assert out["records"][ex.EXPERIMENT] == 4 and out["missing"][ex.EXPERIMENT] == []
    assert (tmp_path / "agg" / f"{ex.EXPERIMENT}.png").is_file()


# ----------------------------------------------------------------------------- the docs
def test_docs_pages_keep_their_size_budget() -> None:
    pages = sorted(DOCS.glob("*.md"))
    assert (DOCS / "index.md") in pages and (DOCS / "results.md") in pages
    sizes = {p.name: p.stat().st_size for p in pages}
    big = {n: s for n, s in sizes.items() if s > PAGE_LIMIT}
    assert not big, f"pages over {PAGE_LIMIT} bytes: {big}"
    assert sum(sizes.values()) <= TOTAL_LIMIT, (sum(sizes.values()), sizes)


LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def _relative_links(path: Path) -> list[str]:
    text = re.sub(r"```.*?```", "", path.read_text(), flags=re.S)  # not inside code blocks
    text = re.sub(r"`[^`\n]*`", "", text)
    return [t for t in LINK.findall(text)
            if not re.match(r"^[a-z][a-z0-9+.-]*:", t) and not t.startswith("#")]


def test_every_relative_link_names_an_existing_file() -> None:
    files = [ROOT / "README.md", *sorted(DOCS.glob("*.md")), *sorted(DOCS.glob("guides/*.md")),
             *sorted(DOCS.glob("notes/*.md"))]
    broken = []
    checked = 0
    for f in files:
        for target in _relative_links(f):
            checked += 1
            if not (f.parent / target.split("#", 1)[0]).exists():
                broken.append(f"{f.relative_to(ROOT)}: {target}")
    assert checked > 20 and not broken, broken


# ----------------------------------------------------------------------------- an algorithm
def test_an_algorithm_registered_from_outside_the_framework_trains_and_sweeps(tmp_path):
    """docs/examples/maddpg_huber.py (docs/guides/add-an-algorithm.md): one file, one YAML,
    one registry entry; make_learner builds its loss with its YAML's defaults, its TD loss is
    the Huber loss, and the sweep app trains it (imports=…, hydra.searchpath) into a record
    that states its options."""
    import torch
    from hydra import compose

    from uavmec.training.config import ALGORITHMS, import_user_modules
    from uavmec.training.learner import make_learner

    path = str(EXAMPLES / "maddpg_huber.py")
    name = import_user_modules([path])[0]
    ex = sys.modules[name]
    assert "maddpg_huber" in ALGORITHMS and ALGORITHMS["maddpg_huber"].yaml == ex.YAML
    net = {"actor_hidden": [8], "local_critic_hidden": [8], "global_critic_hidden": [8],
           "activation": "relu"}
    learner = make_learner("maddpg_huber", EnvConfig(num_devices=4, num_uavs=2), net=net, seed=0)
    assert isinstance(learner.loss, ex.MADDPGHuberLoss) and learner.loss.huber_delta == 1.0
    with pytest.raises(ValueError, match="huber_deltaa"):
        make_learner("maddpg_huber", EnvConfig(), net=net, huber_deltaa=2.0)
    q = torch.tensor([[[0.5]], [[4.0]]])  # [N=2, n=1, 1]; errors 0.5 and 4 against y = 0
    y = torch.zeros_like(q)
    assert float(learner.loss.td_loss(q, y)) == pytest.approx((0.5 * 0.5 ** 2 + (4.0 - 0.5)) / 2)
    # the sweep app: a tiny training through the job path, found through `imports`
    searchpath = f"hydra.searchpath=[file://{EXAMPLES / 'conf'}]"
    with R.compose_context():
        cfg = compose("sweep", overrides=[
            searchpath, "algo=maddpg_huber", f"imports=[{path}]", "algo.huber_delta=0.5",
            "profile=smoke", "profile.iterations=2", "profile.warmup_iters=1",
            "profile.updates_per_iter=2", "profile.num_envs=2", "profile.eval_episodes=1",
            "env.num_devices=4", "env.num_uavs=2", "env.episode_slots=12",
            f"results_dir={tmp_path}"])
    spec = R.spec_from_cfg(cfg)
    assert spec.learned and spec.options()["huber_delta"] == 0.5
    out = R.run_job(cfg)
    rec = R.ResultStore(tmp_path).load(out["key"])
    assert rec.algo == "maddpg_huber" and rec.extra["options"]["huber_delta"] == 0.5
    assert rec.extra["critic_updates"] > 0 and rec.policy == "maddpg_huber"

"""Run keys survive adding an option; `make figures` counts and names what it misses and never
overwrites a page built from more records (issue: the committed learned records orphaned)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from test_experiments import TINY, load_reproduce, synthetic
from uavmec.analysis.ablation import ablation_of, ablations
from uavmec.sweeps import figures as XF
from uavmec.sweeps import keys as K
from uavmec.sweeps import runs as R

ROOT = Path(__file__).resolve().parents[1]


def _cfg(conf: Path, results: Path, *extra: str):
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        return compose("sweep", overrides=[*TINY, f"results_dir={results}",
                                           "experiment_name=before", *extra])


LEARNED_TINY = ("algo=frl", "profile.iterations=2", "profile.warmup_iters=1",
                "profile.updates_per_iter=1", "profile.num_envs=2", "profile.checkpoint_every=1")


def test_a_new_option_at_its_neutral_value_keeps_the_records_of_a_smoke_sweep(tmp_path,
                                                                              monkeypatch):
    conf, results = tmp_path / "conf", tmp_path / "results"
    shutil.copytree(ROOT / "conf", conf)
    before = {name: R.run_job(_cfg(conf, results, *over))
              for name, over in (("greedy", ("algo=greedy",)), ("frl", LEARNED_TINY))}
    assert {b["status"] for b in before.values()} == {"ran"}
    # a new option whose default reproduces the old behaviour, added to the algo's dataclass
    # and YAML (conf/algo/frl.yaml), as docs/guides/add-an-algorithm.md says
    import dataclasses

    from uavmec.training import config as TC

    @dataclasses.dataclass
    class FRLWithTrick(TC.FRLConfig):
        new_trick: bool = False

    TC.register_algorithm("frl", FRLWithTrick)
    try:
        path = conf / "algo" / "frl.yaml"
        path.write_text(path.read_text() + "\nnew_trick: false   # added later\n")
        new = R.spec_from_cfg(_cfg(conf, results, *LEARNED_TINY))
        assert new.algo_config["new_trick"] is False
        assert K.unknown_options("options", new.options()) == ["new_trick"]  # the schema test
        assert new.key != before["frl"]["key"]  # unregistered, it would orphan the record
        monkeypatch.setitem(K.ADDED_OPTIONS, "options.new_trick", False)
        assert K.unknown_options("options", new.options()) == []
        _keys_survive(conf, results, before, monkeypatch)
    finally:
        TC.register_algorithm("frl", TC.FRLConfig)


def _keys_survive(conf, results, before, monkeypatch):
    again = {name: R.run_job(_cfg(conf, results, *over))
             for name, over in (("greedy", ("algo=greedy",)), ("frl", LEARNED_TINY))}
    for name in before:  # the records made before are found: nothing re-runs
        assert again[name]["status"] == "cached" and again[name]["key"] == before[name]["key"]
        assert again[name]["aoi_bs"] == before[name]["aoi_bs"]
    # at any other value the option is hashed: a different run, a different key
    other = R.spec_from_cfg(_cfg(conf, results, *LEARNED_TINY, "algo.new_trick=true"))
    assert other.key != before["frl"]["key"]
    assert not R.ResultStore(results).is_done(other.key)
    # a removed option is put back at the value the code now behaves as
    monkeypatch.setitem(K.REMOVED_OPTIONS, "options.twin_global", True)
    options = R.spec_from_cfg(_cfg(conf, results, *LEARNED_TINY)).options()
    assert K.stable_section("options", {k: v for k, v in options.items()
                                        if k != "twin_global"}) == K.stable_section(
        "options", options)


def test_nested_and_typed_neutral_values(monkeypatch):
    monkeypatch.setitem(K.ADDED_OPTIONS, "profile.learning.new_key", 0)
    node = {"name": "quick", "learning": {"gamma": 0.95, "new_key": 0}}
    assert K.stable_section("profile", node) == {"name": "quick", "learning": {"gamma": 0.95}}
    assert node["learning"]["new_key"] == 0  # the caller's node is not changed
    # False is not 0: a bool option at 0 is not its neutral False, and the reverse
    assert K.stable_section("profile", {"learning": {"new_key": False}}) == {
        "learning": {"new_key": False}}


@pytest.mark.parametrize("profile", ["smoke", "quick", "paper"])
def test_every_option_of_every_config_has_a_key_rule(profile):
    """A new option must get a neutral value in uavmec/sweeps/keys.py (ADDED_OPTIONS)
    before it is hashed, or every committed record would be orphaned silently."""
    for algo in (*R.LEARNED_ALGOS, *R.HEURISTIC_ALGOS):
        spec = R.expand([f"algo={algo}", f"profile={profile}"])[0].spec
        first = ("options", spec.options()) if spec.learned else ("algo", spec.algo_config)
        for section, node in (first, ("profile", spec.profile), ("env", spec.env.to_dict())):
            assert K.unknown_options(section, node) == [], (
                f"{section} options without a key rule: add each to ADDED_OPTIONS in "
                "uavmec/sweeps/keys.py with the value that reproduces the behaviour "
                "before it existed (or bump KEY_VERSION on purpose)")


def test_committed_records_cover_the_quick_plan():
    """What a fresh clone's `make figures` needs: every run the quick plan expects has its
    committed record under results/records/ (no learned record orphaned by a key change)."""
    store = R.ResultStore(ROOT / "results")
    plan = {j.key: j for n in XF.EXPERIMENTS
            for j in R.expand_experiment(n, ["profile=quick"])}
    missing = sorted(j.spec.label() for k, j in plan.items() if not store.is_done(k))
    assert not missing, f"{len(missing)} expected runs without a committed record: {missing[:5]}"


def _page_setup(tmp_path: Path):
    plan = R.expand_experiment("fig1_rewards", ["profile=quick"])
    store = R.ResultStore(tmp_path / "results")
    for j in plan:
        store.save(j.key, synthetic(j))
    figs, docs = tmp_path / "figs", tmp_path / "results.md"
    args = ["profile=quick", "aggregate_only=true", "experiments=fig1_rewards",
            f"results_dir={store.root}", f"figures_dir={figs}", f"docs={docs}"]
    return plan, store, figs, docs, args


def test_a_removed_record_is_named_missing_and_the_page_is_kept(tmp_path, capsys):
    plan, store, figs, docs, args = _page_setup(tmp_path)
    mod = load_reproduce()
    assert mod.main(args) == 0
    assert XF.page_counts(docs) == {"fig1_rewards": len(plan)}
    page, png = docs.read_bytes(), (figs / "fig1_rewards.png").read_bytes()
    gone = next(j for j in plan if j.spec.algo == "frl" and j.spec.seed == 1)
    store.record_path(gone.key).unlink()
    capsys.readouterr()
    assert mod.main(args) == 1
    err = capsys.readouterr().err
    assert f"fig1_rewards: {len(plan) - 1} records against {len(plan)}" in err
    assert gone.spec.label() in err and "force=true" in err
    assert docs.read_bytes() == page and (figs / "fig1_rewards.png").read_bytes() == png
    # asked to, it writes, and the page counts and names the missing run
    assert mod.main([*args, "force=true"]) == 0
    out, text = capsys.readouterr().out, docs.read_text()
    assert f"fig1_rewards: {len(plan) - 1} records, 1 missing: {gone.spec.label()}" in out
    assert f"| fig1_rewards | {len(plan) - 1} | 3 | 5 | 1 |" in text
    assert f"Missing from fig1_rewards (expected by its sweep, no record): `{gone.spec.label()}`" \
        in text


def test_rebuild_from_the_same_records_changes_only_date_and_command(tmp_path):
    plan, store, figs, docs, args = _page_setup(tmp_path)
    mod = load_reproduce()
    assert mod.main(args) == 0
    first, png = docs.read_text().splitlines(), (figs / "fig1_rewards.png").read_bytes()
    assert mod.main([*args, "n_jobs=1"]) == 0
    second = docs.read_text().splitlines()
    changed = [(a, b) for a, b in zip(first, second) if a != b]
    assert len(first) == len(second)
    assert all(a.startswith(("* command:", "* written:")) for a, _ in changed), changed
    assert (figs / "fig1_rewards.png").read_bytes() == png  # PNGs are byte-stable


def test_page_counts_reads_the_table(tmp_path):
    page = tmp_path / "r.md"
    assert XF.page_counts(page) == {}
    page.write_text("# R\n\n| experiment | runs | seeds | trained | missing |\n"
                    "|---|---:|---:|---:|---:|\n| a | 12 | 3 | 6 | 0 |\n| b | 7 | 3 | 0 | 2 |\n\n"
                    "| other | 1 |\n")
    assert XF.page_counts(page) == {"a": 12, "b": 7}
    assert json.dumps(XF.page_counts(page))  # plain ints


def test_every_learned_record_states_every_option_it_ran():
    """A reader of results/records/*.json sees what ran, e.g. FRL without its local critics
    in the quick profile (the algo node's nulls resolved)."""
    from uavmec.training.learner import _DEFAULTS

    store = R.ResultStore(ROOT / "results")
    learned = [j for n in XF.EXPERIMENTS for j in R.expand_experiment(n, ["profile=quick"])
               if j.spec.learned]
    assert learned
    for job in {j.key: j for j in learned}.values():
        options = store.load(job.key).extra["options"]
        want = (set(_DEFAULTS[job.spec.algo]) - {"device", "seed"}) | {
            "name", "uav_reward", "shaping", "shaping_scale"}
        assert set(options) == want, job.spec.label()
        assert options["name"] == job.spec.algo
        # SPEC §10 (fair comparison): FRL with its local critics and one common
        # initialisation in every track, the same policy delay for both algorithms; an
        # ablation (fig. 10) differs from that in its own file's options only
        name = ablation_of(options) if job.spec.algo == "frl" else None
        assert (name is not None) == ("/" in job.spec.policy), job.spec.label()
        sets = ablations()[name] if name else {}
        fair = {"policy_delay": 2, **({"use_local_critics": True, "federation_init": "common",
                                      "twin_global": True} if job.spec.algo == "frl" else {})}
        for key, value in {**fair, **sets}.items():
            assert options[key] == value, (job.spec.label(), key)
        assert extra_counts(store.load(job.key).extra, job.spec.algo, options)
        assert options["prior"] == ("greedy" if job.spec.policy.endswith("+prior") else "none")


def extra_counts(extra, algo, options) -> bool:
    """A learned record states its critic and actor updates and federation rounds: the
    quick profile's (50 − 2 warm-up iterations) × 16 = 768 critic updates give
    (768 − w) / d actor updates for both algorithms (w the critic warm-up: 500 in
    learning=cpu → 134 at d = 2; 0 in learning=paper → 384), and FRL ⌊actor / 10⌋
    federation rounds (counted at weight 1 too, where a round leaves each actor as it is)."""
    actor = (768 - options["critic_warmup"]) // options["policy_delay"]
    rounds = actor // 10 if algo == "frl" else 0
    return (extra["critic_updates"] == 768 and extra["actor_updates"] == actor
            and extra["federation_rounds"] == rounds)


def test_a_new_training_record_states_its_options(tmp_path):
    from test_experiments import tiny_cfg

    out = R.run_job(tiny_cfg(tmp_path, *LEARNED_TINY, "learning.n_step=2"))
    options = R.ResultStore(tmp_path).load(out["key"]).extra["options"]
    assert options["n_step"] == 2 and options["use_local_critics"] is True  # smoke: paper's
    assert options["policy_delay"] == 2 and options["tau"] == 0.01
    assert None not in (options[k] for k in ("gamma", "actor_lr", "critic_arch", "prior"))


def test_fast_expansion_keeps_hydra_overrides():
    """``hydra.searchpath`` (configs outside conf/, docs/guides/add-a-figure.md) composes into
    the fast expansion as into Hydra's own (exact) one."""
    example = ROOT / "docs" / "examples" / "conf"
    over = [f"hydra.searchpath=[file://{example}]", "seed=0,1"]
    fast = R.expand_experiment("speed_vs_aoi", over)
    exact = R.expand(["+experiment=speed_vs_aoi", *over], exact=True)
    assert fast and [j.key for j in fast] == [j.key for j in exact]


def test_version_1_records_migrate_to_the_keys_the_plan_computes(tmp_path):
    """Key version 2 hashes the resolved options; a version-1 learned record (its profile
    still holding the learning blocks) is renamed to the key today's plan computes for it."""
    job = R.expand(["algo=frl", "profile=quick", "seed=0"])[0]
    rec = json.loads(R.ResultStore(ROOT / "results").record_path(job.key).read_text())
    assert K.migrate_v1_record(rec) == job.key
    v1 = json.loads(json.dumps(rec))
    v1["extra"]["profile_config"]["learning"] = {"n_step": 5, "gamma": 0.95}
    v1["extra"]["key"] = "0123456789abcdef"
    (tmp_path / "0123456789abcdef.json").write_text(json.dumps(v1))
    heuristic = R.expand(["algo=greedy", "seed=0"])[0]
    (tmp_path / f"{heuristic.key}.json").write_text(
        R.ResultStore(ROOT / "results").record_path(heuristic.key).read_text())
    assert K.migrate_store(tmp_path) == {"0123456789abcdef": job.key}
    moved = json.loads((tmp_path / f"{job.key}.json").read_text())
    assert moved["extra"]["key"] == job.key and "learning" not in moved["extra"]["profile_config"]
    assert moved["extra"]["learning"] == "cpu" and moved["aoi_bs"] == rec["aoi_bs"]
    assert (tmp_path / f"{heuristic.key}.json").exists()  # heuristic keys did not change
    assert K.migrate_store(tmp_path) == {}  # idempotent

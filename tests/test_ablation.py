"""FRL's named ablations (conf/ablation/, fig. 10): what each sets, how its runs are named,
which runs fig. 10 adds, and its table worked by hand."""

from __future__ import annotations

import pytest
from hydra import compose

from uavmec.analysis.ablation import ablation_of, ablations
from uavmec.analysis.results import make_record, policy_of
from uavmec.env.config import EnvConfig
from uavmec.plotting.figures import ablation_table_markdown, fig10_frl_ablation
from uavmec.sweeps import runs as R

PARTS = {"no_local_critics": {"use_local_critics": False},
         "one_global_critic": {"twin_global": False},
         "no_federation": {"federation_weight": 1.0},
         "independent_init": {"federation_init": "independent"},
         "policy_delay_1": {"policy_delay": 1}}


def test_each_ablation_removes_one_named_part():
    assert ablations() == {"full": {}, **PARTS}


def _frl_options(**changes):
    full = {"name": "frl", "use_local_critics": True, "twin_global": True,
            "federation_weight": 0.5, "federation_init": "common", "policy_delay": 2}
    return {**full, **changes}


def test_a_run_is_named_by_the_ablation_its_options_are():
    assert ablation_of(_frl_options()) is None
    for name, sets in PARTS.items():
        assert ablation_of(_frl_options(**sets)) == name
    both = _frl_options(use_local_critics=False, federation_init="independent")
    assert ablation_of(both) == "independent_init+no_local_critics"
    # an option the run does not have never matches; a bool is not the integer 1
    assert ablation_of({"name": "maddpg", "policy_delay": 2}) is None
    assert ablation_of({"name": "maddpg", "policy_delay": 1}) == "policy_delay_1"
    assert ablation_of({"policy_delay": True}) is None
    rec = make_record(algo="frl", seed=0, cfg=EnvConfig(), aoi_uav=1.0, aoi_bs=2.0,
                      extra={"options": _frl_options(use_local_critics=False)})
    assert policy_of(rec) == "frl/no_local_critics"


def test_an_ablation_that_sets_anything_but_options_is_refused(tmp_path):
    (tmp_path / "bad.yaml").write_text("env:\n  num_devices: 9\n")
    with pytest.raises(ValueError, match="bad.yaml.*env"):
        ablations(tmp_path)


def test_the_ablation_group_sets_the_resolved_option():
    with R.compose_context():
        cfg = compose("train", overrides=["ablation=no_local_critics"])
        assert cfg.learning.use_local_critics is False
        assert compose("train", overrides=["ablation=no_federation"]).algo.federation_weight == 1.0
        assert compose("train").learning.use_local_critics is True  # ablation=full


def test_fig10_adds_one_training_per_ablation_and_seed_and_shares_the_rest():
    jobs = {j.key: j for j in R.expand_experiment("fig10_frl_ablation")}
    fig9 = {j.key for j in R.expand_experiment("fig9_frl_vs_maddpg")}
    new = [j for k, j in jobs.items() if k not in fig9]
    assert len(jobs) == 40 and len(new) == 25 and all(j.spec.learned for j in new)
    assert {j.spec.policy for j in new} == {f"frl/{n}" for n in PARTS}
    # a heuristic has no options: the algo.* an ablation sets leaves its key alone
    greedy = {j.key for j in jobs.values() if j.spec.algo == "greedy"}
    assert len(greedy) == 5 and greedy <= fig9


def _rec(policy_options, seed, aoi_bs, algo="frl"):
    extra = {"options": policy_options} if policy_options is not None else {}
    return make_record(algo=algo, seed=seed, cfg=EnvConfig(), aoi_uav=aoi_bs / 2,
                       aoi_bs=aoi_bs, extra=extra)


def test_ablation_table_worked_by_hand(tmp_path):
    full = [10.0, 12.0, 11.0]
    worse = [12.5, 15.0, 11.0 / 0.8]  # 1 − full/variant = 0.2 on every seed: the part helps
    better = [9.0, 11.0, 10.0]  # removing the part lowers AoI on every seed: it hurts
    noisy = [9.0, 14.0, 11.0]
    recs = [_rec(None, s, 10.0, algo="greedy") for s in range(3)]
    for vals, sets in ((full, {}), (worse, PARTS["no_local_critics"]),
                       (better, PARTS["one_global_critic"]), (noisy, PARTS["no_federation"])):
        recs += [_rec(_frl_options(**sets), s, v) for s, v in enumerate(vals)]
    rows = {line.split("|")[1].strip(): [c.strip() for c in line.strip("|").split("|")]
            for line in ablation_table_markdown(recs).splitlines()[2:]}
    assert list(rows) == ["FRL (full)", "no_federation", "no_local_critics",
                          "one_global_critic"]
    assert rows["FRL (full)"][1:4] == ["3", rows["FRL (full)"][2], rows["FRL (full)"][3]]
    assert rows["FRL (full)"][2].startswith("11.00 ± ")
    assert rows["FRL (full)"][3].startswith("1.10 ± ")  # 11 / 10 on every seed
    assert rows["no_local_critics"][4:] == ["+20.0 %", "[+20.0, +20.0] %", "**helps**"]
    assert rows["one_global_critic"][6] == "**hurts**"
    assert rows["no_federation"][6] == "**inconclusive**"
    png, pdf = fig10_frl_ablation(recs, tmp_path / "fig10")
    assert png.stat().st_size > 0 and pdf.stat().st_size > 0

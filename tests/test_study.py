"""Learning studies (conf/experiment/study/, uavmec/sweeps/study.py): Hydra experiments of
learner variants through the figures' result cache, tabulated by variant."""

from __future__ import annotations

import collections

from uavmec.analysis.results import make_record
from uavmec.env.config import EnvConfig
from uavmec.sweeps import runs as R
from uavmec.sweeps import study as S


def test_a_study_is_an_experiment_of_the_sweep_app_but_not_a_figure():
    assert "fair_comparison" in S.list_studies()
    assert not any(e.startswith("study") for e in R.list_experiments())
    jobs = {j.key: j for j in R.expand_experiment("study/fair_comparison")}
    count = collections.Counter(j.spec.policy for j in jobs.values())
    # FRL: local critics × delay × init, 8 variants; MADDPG has no FRL keys: 2; greedy
    assert len(jobs) == 33 and count["greedy"] == 3 and count["maddpg/policy_delay_1"] == 3
    assert sum(v for k, v in count.items() if k.startswith("frl")) == 24
    assert {j.spec.seed for j in jobs.values()} == {20, 21, 22}


def _rec(algo, seed, aoi_bs, **options):
    extra = {"options": {"name": algo, **options}} if options else {}
    return make_record(algo=algo, seed=seed, cfg=EnvConfig(), aoi_uav=aoi_bs / 2,
                       aoi_bs=aoi_bs, extra=extra)


def test_study_table_by_hand(tmp_path):
    recs = []
    for s in (0, 1):
        recs += [_rec("greedy", s, 10.0),
                 _rec("frl", s, 11.0 + s, n_step=5, gamma=0.95),
                 _rec("frl", s, 12.0 + s, n_step=1, gamma=0.95),
                 _rec("frl", s, 15.0, n_step=5, gamma=0.95, use_local_critics=False)]
    rows = {line.split("|")[1].strip(): [c.strip() for c in line.strip("|").split("|")]
            for line in S.study_table(recs).splitlines()[2:]}
    # gamma never varies: not in a label; use_local_critics is in the ablation's name
    assert set(rows) == {"`greedy`", "`frl`", "`frl{n_step=1}`", "`frl/no_local_critics`"}
    assert rows["`frl`"][1:3] == ["0, 1", "11.50 ± 6.35"]
    assert rows["`frl{n_step=1}`"][3].startswith("1.25 ± ")  # (12/10 + 13/10) / 2
    assert rows["`frl/no_local_critics`"][3] == "1.50 ± 0.00"


def test_study_cli_lists_the_runs_it_still_needs(tmp_path, capsys):
    out = tmp_path / "study.md"
    assert S.main(["fair_comparison", f"results_dir={tmp_path}", f"out={out}"]) == 0
    text = out.read_text()
    assert "_no records_" in text and "33 runs without a record" in text
    assert S.main(["no_such_study"]) == 2

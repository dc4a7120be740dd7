"""The sweep-point table of docs/results.md (issue 26): every sweep point, each learner over
greedy and random on the same seeds, tuning and fresh seeds apart — worked by hand."""

from __future__ import annotations

import math

from uavmec.analysis.results import make_record
from uavmec.analysis.scenarios import scenario_rows, scenario_table_markdown
from uavmec.env.config import EnvConfig


def rec(policy: str, seed: int, aoi_bs: float, **env):
    algo, prior, _ = policy.partition("+prior")
    extra = {"options": {"prior": "greedy"}} if prior else {}
    return make_record(algo=algo, seed=seed, cfg=EnvConfig.from_dict(env), aoi_uav=1.0,
                       aoi_bs=aoi_bs, extra=extra)


RECORDS = [
    # default scenario, tuning seeds 0 and 1: FRL 12/10 and 11/10 of greedy
    rec("greedy", 0, 10.0), rec("greedy", 1, 10.0), rec("random", 0, 20.0), rec("random", 1, 25.0),
    rec("frl", 0, 12.0), rec("frl", 1, 11.0),
    # L = 1, OFDMA, tuning seed 0: MADDPG at random's level
    rec("greedy", 0, 15.0, hop2_subcarriers=1, noma_users=1),
    rec("random", 0, 24.0, hop2_subcarriers=1, noma_users=1),
    rec("maddpg", 0, 23.0, hop2_subcarriers=1, noma_users=1),
    # default scenario, fresh seed 100: FRL + prior below greedy
    rec("greedy", 100, 12.0), rec("random", 100, 24.0), rec("frl+prior", 100, 11.28),
    # a fixed policy (not a column) and a point without greedy (not a row)
    rec("static", 0, 9.0), rec("frl", 0, 30.0, num_devices=9),
]


def test_rows_are_per_seed_ratios_by_hand() -> None:
    rows = {(r["group"], r["setting"]): r for r in scenario_rows(RECORDS)}
    assert set(rows) == {("tuning", "default scenario"), ("tuning", "L = 1, OFDMA"),
                         ("fresh", "default scenario")}
    frl = rows["tuning", "default scenario"]["learners"]["frl"]
    assert math.isclose(frl["vs_greedy"].mean, (1.2 + 1.1) / 2)
    assert math.isclose(frl["vs_random"], (12 / 20 + 11 / 25) / 2) and frl["n"] == 2
    assert set(rows["tuning", "default scenario"]["learners"]) == {"frl"}
    assert rows["fresh", "default scenario"]["seeds"] == [100]
    assert math.isclose(rows["fresh", "default scenario"]["greedy"], 12.0)


def test_table_flags_failed_learners_and_keeps_only_used_columns() -> None:
    md = scenario_table_markdown(RECORDS)
    head, _, *body = md.splitlines()
    assert head == "| seeds | setting | greedy BS AoI | FRL | MADDPG | FRL + prior |"
    assert body[0].startswith("| tuning 0, 1 | default scenario | 10.00 | 1.15 ± ")
    # 23 / 24 = 0.96 of random: above 0.9, flagged; one seed, no interval
    assert "| tuning 0 | L = 1, OFDMA | 15.00 | – | 1.53 (0.96 ⚠) | – |" in body
    assert "| fresh 100 | default scenario | 12.00 | – | – | 0.94 (0.47) |" in body
    assert body[-1].startswith("| fresh")  # tuning rows first
    assert scenario_table_markdown([rec("greedy", 0, 10.0)]) == ""

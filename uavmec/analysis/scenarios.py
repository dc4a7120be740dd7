"""Every sweep point's learners against the fixed policies (issue 26's scenario table).

One row per sweep point (the non-default env keys) and seed group (the tuning seeds below
:data:`~uavmec.analysis.claims.FRESH_SEEDS_FROM`, where the options were chosen, and the fresh
ones): greedy's BS AoI (slots) and, per learner, its BS AoI over greedy's — mean ± 95 %
Student-t half-width of the per-seed ratios on the same evaluation episodes — and over
random's (mean). A ratio to random above :data:`~uavmec.analysis.claims.FAILED_VS_RANDOM`
is flagged ⚠: the learner stayed at random's level there.
"""

from __future__ import annotations

import json
import math
from typing import Any, Mapping, Sequence

from uavmec.analysis.claims import FAILED_VS_RANDOM, FRESH_SEEDS_FROM, setting_label
from uavmec.analysis.results import RunRecord
from uavmec.analysis.stats import mean_ci

__all__ = ["LEARNERS", "scenario_rows", "scenario_table_markdown"]

LEARNERS = ("frl", "maddpg", "frl+prior", "maddpg+prior", "frl[paper]", "maddpg[paper]")
"""The learned policies of the table's columns (FRL's ablations have fig. 10's table)."""
HEADER = {"frl": "FRL", "maddpg": "MADDPG", "frl+prior": "FRL + prior",
          "maddpg+prior": "MADDPG + prior", "frl[paper]": "FRL [paper]",
          "maddpg[paper]": "MADDPG [paper]"}
_AXES = ("num_devices", "hop1_subcarriers", "hop2_subcarriers", "noma_users", "uav_compute")


def _by_seed(records: Sequence[RunRecord], policy: str) -> dict[int, float]:
    return {r.seed: r.aoi_bs for r in records if r.policy == policy}


def scenario_rows(records: Sequence[RunRecord]) -> list[dict[str, Any]]:
    """One dict per (seed group, sweep point) with greedy and a learner: ``group``,
    ``setting``, ``seeds`` (greedy's), ``greedy`` (mean BS AoI) and per learner
    ``{"vs_greedy": MeanCI, "vs_random": float | None, "n": seeds}``."""
    points: dict[tuple[str, str], tuple[dict[str, Any], list[RunRecord]]] = {}
    for r in records:
        group = "tuning" if r.seed < FRESH_SEEDS_FROM else "fresh"
        env = r.config.to_dict()
        points.setdefault((group, json.dumps(env, sort_keys=True)), (env, []))[1].append(r)
    rows = []
    for (group, _), (env, recs) in points.items():
        greedy, random = _by_seed(recs, "greedy"), _by_seed(recs, "random")
        if not greedy:
            continue
        row: dict[str, Any] = {"group": group, "env": env, "learners": {}}
        for pol in LEARNERS:
            mine = _by_seed(recs, pol)
            seeds = sorted(set(mine) & set(greedy))
            if not seeds:
                continue
            vs_random = [mine[s] / random[s] for s in seeds if s in random]
            row["learners"][pol] = {
                "vs_greedy": mean_ci([mine[s] / greedy[s] for s in seeds]),
                "vs_random": sum(vs_random) / len(vs_random) if vs_random else None,
                "n": len(seeds)}
        if not row["learners"]:
            continue
        row["setting"] = setting_label(row["env"])
        row["greedy"] = sum(greedy.values()) / len(greedy)
        row["seeds"] = sorted(greedy)
        rows.append(row)
    default = _default_env()

    def order(row: Mapping[str, Any]) -> tuple:
        diff = [k for k in _AXES if row["env"].get(k) != default.get(k)]
        return (row["group"] != "tuning", len(diff),
                tuple((k not in diff, -1 if k == "uav_compute" else 0, row["env"].get(k))
                      for k in ("uav_compute", "hop1_subcarriers", "noma_users",
                                "hop2_subcarriers", "num_devices")))

    return sorted(rows, key=order)


def _default_env() -> dict[str, Any]:
    from uavmec.env.config import EnvConfig

    return EnvConfig().to_dict()


def _span(seeds: Sequence[int]) -> str:
    if seeds == list(range(seeds[0], seeds[-1] + 1)) and len(seeds) > 2:
        return f"{seeds[0]}–{seeds[-1]}"
    return ", ".join(map(str, seeds))


def _cell(entry: Mapping[str, Any] | None, seeds: int) -> str:
    if entry is None:
        return "–"
    ci = entry["vs_greedy"]
    hw = f" ± {ci.half_width:.2f}" if math.isfinite(ci.half_width) else ""
    text = f"{ci.mean:.2f}{hw}"
    if entry["vs_random"] is not None:
        flag = " ⚠" if entry["vs_random"] > FAILED_VS_RANDOM else ""
        text += f" ({entry['vs_random']:.2f}{flag})"
    if entry["n"] != seeds:
        text += f" [{entry['n']} seed{'s' if entry['n'] != 1 else ''}]"
    return text


def scenario_table_markdown(records: Sequence[RunRecord]) -> str:
    """The table (markdown), its columns the learners that have a row; empty without one."""
    rows = scenario_rows(records)
    if not rows:
        return ""
    cols = [p for p in LEARNERS if any(p in r["learners"] for r in rows)]
    lines = ["| seeds | setting | greedy BS AoI | " + " | ".join(HEADER[c] for c in cols) + " |",
             "|---|---|---:|" + "---:|" * len(cols)]
    for r in rows:
        cells = [f"{r['group']} {_span(r['seeds'])}", r["setting"], f"{r['greedy']:.2f}"]
        cells += [_cell(r["learners"].get(c), len(r["seeds"])) for c in cols]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)

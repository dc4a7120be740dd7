"""Summarise the learning study: ``python experiments/learning_table.py [FOLDER] [--prefix P]``.

Reads the run records ``<config>_s<seed>.json`` written by
``experiments/learning_run.sh`` and prints one markdown row per config: BS and
UAV AoI (mean ± 95 % Student-t half-width over seeds), the ratios to ``random``
and ``greedy`` evaluated on the same episodes (paired by seed), the fraction of
seeds whose final evaluation beats their untrained one, and the wall time.
"""

from __future__ import annotations

import json
import re
import sys
from collections import defaultdict
from pathlib import Path

from scipy import stats


def mean_ci(values: list[float]) -> str:
    """``mean ± half-width`` (95 % Student-t; no interval from one value)."""
    n = len(values)
    mean = sum(values) / n
    if n < 2:
        return f"{mean:.2f}"
    sem = stats.sem(values)
    half = sem * stats.t.ppf(0.975, n - 1)
    return f"{mean:.2f} ± {half:.2f}"


def load(folder: Path) -> dict[str, list[dict]]:
    groups: dict[str, list[dict]] = defaultdict(list)
    for path in sorted(folder.glob("*.json")):
        rec = json.loads(path.read_text())
        if "tag" not in rec:            # e.g. trajectories.json
            continue
        match = re.fullmatch(r"(.+)_s(\d+)", rec["tag"])
        groups[match.group(1) if match else rec["tag"]].append(rec)
    return groups


def main(argv: list[str]) -> None:
    prefix = ""
    if "--prefix" in argv:
        i = argv.index("--prefix")
        prefix = argv[i + 1]
        argv = argv[:i] + argv[i + 2:]
    folder = Path(argv[0]) if argv else Path("results/learning")
    print("| config | seeds | BS AoI | UAV AoI | BS / random | BS / greedy | better than untrained | wall (s) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for config, recs in sorted(load(folder).items()):
        if not config.startswith(prefix):
            continue
        recs.sort(key=lambda r: r["seed"])
        bs = [r["aoi_bs"] for r in recs]
        uav = [r["aoi_uav"] for r in recs]
        to_random = [r["aoi_bs"] / r["random_aoi_bs"] for r in recs]
        to_greedy = [r["aoi_bs"] / r["greedy_aoi_bs"] for r in recs]
        improved = sum(r["aoi_bs"] < r["eval_history"][0]["aoi_bs"] for r in recs)
        wall = [r["wall_s"] for r in recs]
        seeds = ",".join(str(r["seed"]) for r in recs)
        print(f"| `{config}` | {seeds} | {mean_ci(bs)} | {mean_ci(uav)} | {mean_ci(to_random)} | "
              f"{mean_ci(to_greedy)} | {improved}/{len(recs)} | {sum(wall) / len(wall):.0f} |")


if __name__ == "__main__":
    main(sys.argv[1:])

"""Figures of docs/learning.md from the study records: ``python experiments/learning_figures.py``.

* ``figures/learning_curves.png``: evaluation BS AoI against wall time for the
  configurations of :data:`CONFIGS` (mean over seeds at each evaluation, band = min..max),
  with ``random`` and ``greedy`` (same episodes) and the bound as dashed lines;
* ``figures/learning_trajectories.png``: the UAV paths of evaluation episode 0 of
  the learned policies of :data:`TRAJECTORIES` (seed 0), read from
  ``results/learning/trajectories.json`` (written here from
  ``outputs/learning/<tag>/metrics.json`` when those exist).
"""

from __future__ import annotations

import json
import math
import re
import sys
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

RESULTS = Path("results/learning")
FIGURES = Path("figures")
CONFIGS = {"cell_frl": "FRL", "cell_maddpg": "MADDPG",
           "cellprior_move_frl": "FRL + greedy prior, moves only",
           "cellprior_move_maddpg": "MADDPG + greedy prior, moves only",
           "final_frl": "FRL, MLP move head (previous profile)",
           "final_maddpg": "MADDPG, MLP move head (previous profile)"}
COLORS = {"cell_frl": "C0", "cell_maddpg": "C1", "cellprior_move_frl": "C2",
          "cellprior_move_maddpg": "C3", "final_frl": "C0", "final_maddpg": "C1"}
STYLES = {"final_frl": ":", "final_maddpg": ":"}
TRAJECTORIES = {"cell_frl_s0": "FRL", "cell_maddpg_s0": "MADDPG",
                "final_frl_s0": "FRL, MLP move head (previous)"}


def _records() -> dict[str, list[dict]]:
    groups: dict[str, list[dict]] = defaultdict(list)
    for path in sorted(RESULTS.glob("*.json")):
        rec = json.loads(path.read_text())
        if "tag" not in rec:
            continue
        match = re.fullmatch(r"(.+)_s(\d+)", rec["tag"])
        if match and match.group(1) in CONFIGS:
            groups[match.group(1)].append(rec)
    return groups


def learning_curves(groups: dict[str, list[dict]]) -> Path:
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    refs = defaultdict(list)
    for config, recs in groups.items():
        n = min(len(r["eval_history"]) for r in recs)
        xs = [sum(r["eval_history"][i]["wall_s"] for r in recs) / len(recs) for i in range(n)]
        ys = [[r["eval_history"][i]["aoi_bs"] for r in recs] for i in range(n)]
        ax.plot(xs, [sum(y) / len(y) for y in ys], marker="o", color=COLORS[config],
                linestyle=STYLES.get(config, "-"),
                label=f"{CONFIGS[config]} ({len(recs)} seeds)")
        ax.fill_between(xs, [min(y) for y in ys], [max(y) for y in ys], color=COLORS[config],
                        alpha=0.12, linewidth=0)
        for r in recs:
            refs["random"].append(r["random_aoi_bs"])
            refs["greedy"].append(r["greedy_aoi_bs"])
            refs["bound"].append(r["lower_bound_bs"])
    for name, style in (("random", "0.5"), ("greedy", "g"), ("bound", "k")):
        if refs[name]:
            v = sum(refs[name]) / len(refs[name])
            ax.axhline(v, color=style, linestyle="--", linewidth=1.0, label=f"{name} ({v:.2f})")
    ax.set_xlabel("wall time (s), one core")
    ax.set_ylabel("mean AoI at the BS (slots)")
    ax.set_title("quick profile, default scenario (K = 15)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    fig.tight_layout()
    out = FIGURES / "learning_curves.png"
    fig.savefig(out, dpi=130)
    plt.close(fig)
    return out


def trajectories() -> Path | None:
    store = RESULTS / "trajectories.json"
    data = json.loads(store.read_text()) if store.exists() else {}
    for tag in TRAJECTORIES:
        metrics = Path("outputs/learning") / tag / "metrics.json"
        if metrics.exists():
            m = json.loads(metrics.read_text())
            data[tag] = {"trajectory": m["trajectory"], "aoi_bs": m["aoi_bs"]}
    if not data:
        return None
    store.write_text(json.dumps(data))
    tags = [t for t in TRAJECTORIES if t in data]
    fig, axes = plt.subplots(1, len(tags), figsize=(4.4 * len(tags), 4.6), squeeze=False)
    for ax, tag in zip(axes[0], tags):
        tr = data[tag]["trajectory"]
        dev = tr["devices"]
        ax.scatter([p[0] for p in dev], [p[1] for p in dev], marker="x", color="0.3", s=25,
                   label="devices")
        ax.scatter([tr["bs"][0]], [tr["bs"][1]], marker="^", color="k", s=60, label="BS")
        path, radius = tr["uav_xy"], float(tr["coverage_radius_m"])
        for j in range(len(path[0])):
            xs, ys = [p[j][0] for p in path], [p[j][1] for p in path]
            ax.plot(xs, ys, color=f"C{j}", linewidth=1.4)
            ax.plot(xs[0], ys[0], marker="o", color=f"C{j}", markersize=5)
            ax.plot(xs[-1], ys[-1], marker="s", color=f"C{j}", markersize=5)
            th = [2 * math.pi * i / 96 for i in range(97)]
            ax.plot([xs[-1] + radius * math.cos(t) for t in th],
                    [ys[-1] + radius * math.sin(t) for t in th], color=f"C{j}",
                    linestyle="--", linewidth=0.7, alpha=0.7)
        area = float(tr["area_m"])
        ax.set_xlim(0, area)
        ax.set_ylim(0, area)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(f"{TRAJECTORIES[tag]}, seed 0 (episode BS AoI {data[tag]['aoi_bs']:.1f})", fontsize=9)
    fig.tight_layout()
    out = FIGURES / "learning_trajectories.png"
    fig.savefig(out, dpi=130)
    plt.close(fig)
    return out


def main(argv: list[str]) -> None:
    groups = _records()
    if not groups:
        print("no study records in results/learning: nothing drawn", file=sys.stderr)
        raise SystemExit(2)
    print(learning_curves(groups))
    print(trajectories())


if __name__ == "__main__":
    main(sys.argv[1:])

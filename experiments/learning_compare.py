"""Paired comparisons of the final learning runs: ``python experiments/learning_compare.py``.

For each pair (A, B) of final configurations and each seed both ran, the relative
difference 1 − AoI_A / AoI_B of the BS AoI on the same 16 evaluation episodes;
mean over seeds, 95 % Student-t interval and a paired t-test (scipy), and a
verdict: "A better" / "B better" when the interval excludes 0, else
"inconclusive". Also each configuration against ``greedy`` and ``random``
(evaluated in the same run, on the same episodes).

``--against BASE`` (an ablation): each configuration of the prefix against the
configuration ``BASE`` (e.g. ``short50_frl``), paired on the seeds both ran, instead.
"""

from __future__ import annotations

import json
import re
import sys
from collections import defaultdict
from pathlib import Path

from scipy import stats

RESULTS = Path("results/learning")


def load(prefix: str = "final_") -> dict[str, dict[int, dict]]:
    out: dict[str, dict[int, dict]] = defaultdict(dict)
    for path in sorted(RESULTS.glob(f"{prefix}*.json")):
        rec = json.loads(path.read_text())
        m = re.fullmatch(r"(.+)_s(\d+)", rec["tag"])
        if m:
            out[m.group(1)][int(m.group(2))] = rec
    return out


def paired(a: list[float], b: list[float]) -> str:
    """``mean [lo, hi], p`` of 1 − a/b over pairs, with a verdict."""
    d = [1.0 - x / y for x, y in zip(a, b)]
    n = len(d)
    mean = sum(d) / n
    if n < 2:
        return f"{100 * mean:+.1f} % (1 seed: no verdict)"
    half = stats.sem(d) * stats.t.ppf(0.975, n - 1)
    p = stats.ttest_rel(a, b).pvalue
    lo, hi = mean - half, mean + half
    verdict = "first better" if lo > 0 else "second better" if hi < 0 else "inconclusive"
    return f"{100 * mean:+.1f} % [{100 * lo:+.1f}, {100 * hi:+.1f}], p = {p:.3f}, n = {n}: {verdict}"


def main() -> None:
    prefix = sys.argv[sys.argv.index("--prefix") + 1] if "--prefix" in sys.argv else "final_"
    runs = load(prefix)
    print("| comparison | 1 − AoI_first / AoI_second (BS), mean [95 % CI] |")
    print("|---|---|")
    if "--against" in sys.argv:
        base_name = sys.argv[sys.argv.index("--against") + 1]
        base = load(base_name)[base_name]
        for config in sorted(runs):
            seeds = sorted(set(runs[config]) & set(base))
            if seeds and config != base_name:
                print(f"| `{config}` vs `{base_name}` | "
                      f"{paired([runs[config][s]['aoi_bs'] for s in seeds], [base[s]['aoi_bs'] for s in seeds])} |")
        return
    # FRL vs MADDPG wherever both ran with the same tag otherwise
    pairs = [(a, a.replace("frl", "maddpg")) for a in sorted(runs)
             if "frl" in a and a.replace("frl", "maddpg") in runs]
    for a, b in pairs:
        seeds = sorted(set(runs.get(a, {})) & set(runs.get(b, {})))
        if seeds:
            print(f"| `{a}` vs `{b}` | "
                  f"{paired([runs[a][s]['aoi_bs'] for s in seeds], [runs[b][s]['aoi_bs'] for s in seeds])} |")
    for config in sorted(runs):
        seeds = sorted(runs[config])
        for ref in ("greedy", "random"):
            print(f"| `{config}` vs `{ref}` | "
                  f"{paired([runs[config][s]['aoi_bs'] for s in seeds], [runs[config][s][f'{ref}_aoi_bs'] for s in seeds])} |")


if __name__ == "__main__":
    main()

"""Learning studies: Hydra experiments of learner variants, tabulated from the result cache.

A study is ``conf/experiment/study/<name>.yaml``: a sweep like a figure's (the same sweep app,
result cache and record format), over learning options instead of scenario axes, e.g.
``learning.use_local_critics: true,false``. It is not a figure of ``make figures``; run it and
read it with::

    python -m uavmec.sweep -m +experiment=study/<name>          # the runs (cached, resumable)
    python -m uavmec.sweeps.study <name> [profile=quick] [out=docs/notes/studies/<name>.md]

The table has one row per variant: the policy name (:func:`~uavmec.analysis.results.policy_of`)
and, in braces, every option whose value varies among the study's runs of that algorithm
where this variant's differs from the first variant's, e.g. ``frl{policy_delay=1}``; seeds;
BS AoI (mean ± 95 % CI over seeds) and BS AoI over each heuristic's on the same seeds (per-seed
ratios, mean ± CI). Runs without a record are listed with the command that makes them.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any, Mapping, Sequence

from uavmec.analysis.ablation import ablations
from uavmec.analysis.results import RunRecord
from uavmec.analysis.stats import mean_ci
from uavmec.io import atomic_write_text
from uavmec.sweeps.runs import CONF_DIR, ResultStore, expand_experiment, resolve_path

__all__ = ["list_studies", "variant_labels", "study_table", "main"]

REFERENCES = ("greedy", "random")
"""Heuristics a study's rows are divided by, where the study ran them."""


def list_studies(config_dir: str | Path = CONF_DIR) -> list[str]:
    """Names of ``conf/experiment/study/*.yaml``."""
    return sorted(p.stem for p in (Path(config_dir) / "experiment" / "study").glob("*.yaml"))


def _options(r: RunRecord) -> dict[str, Any]:
    return dict(r.extra.get("options") or {})


def variant_labels(records: Sequence[RunRecord]) -> dict[int, str]:
    """``{id(record): label}``: the policy name, plus ``{key=value,…}`` of the options that vary
    among the learned records of its algorithm and differ from that algorithm's first
    record's (JSON values, keys sorted), but those a named ablation sets: the policy name
    carries them (``frl/no_local_critics``)."""
    named = {k for sets in ablations().values() for k in sets}  # in the policy name already
    by_algo: dict[str, list[RunRecord]] = {}
    for r in records:
        by_algo.setdefault(r.algo, []).append(r)
    out: dict[int, str] = {}
    for recs in by_algo.values():
        opts = [_options(r) for r in recs]
        keys = sorted({k for o in opts for k in o} - named)
        varying = [k for k in keys
                   if len({json.dumps(o.get(k), sort_keys=True) for o in opts}) > 1]
        first = opts[0]
        for r, o in zip(recs, opts):
            diff = [f"{k}={json.dumps(o.get(k))}" for k in varying if o.get(k) != first.get(k)]
            out[id(r)] = r.policy + (f"{{{','.join(diff)}}}" if diff else "")
    return out


def _fmt(values: Sequence[float]) -> str:
    ci = mean_ci(values)
    half = f"{ci.half_width:.2f}" if ci.n > 1 else "n/a"
    return f"{ci.mean:.2f} ± {half}"


def study_table(records: Sequence[RunRecord], *,
                references: Sequence[str] = REFERENCES) -> str:
    """The study's markdown table (module docstring)."""
    labels = variant_labels(records)
    rows: dict[str, dict[int, float]] = {}
    for r in records:
        rows.setdefault(labels[id(r)], {})[r.seed] = r.aoi_bs
    refs = {ref: rows[ref] for ref in references if ref in rows}
    header = ["variant", "seeds", "AoI BS (slots)", *(f"BS / {ref}" for ref in refs)]
    lines = ["| " + " | ".join(header) + " |", "|---|---:|---:|" + "---:|" * len(refs)]
    for label, by_seed in rows.items():
        cells = [f"`{label}`", ", ".join(map(str, sorted(by_seed))), _fmt(list(by_seed.values()))]
        for ref_vals in refs.values():
            seeds = sorted(set(by_seed) & set(ref_vals))
            cells.append(_fmt([by_seed[s] / ref_vals[s] for s in seeds]) if seeds else "–")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def study_records(name: str, overrides: Sequence[str] = (), *,
                  results_dir: str | Path = "results") -> tuple[list[RunRecord], list[str]]:
    """The records of study ``name``'s jobs and the labels of those without one."""
    jobs = {j.key: j for j in expand_experiment(f"study/{name}", overrides)}
    found, missing = ResultStore(resolve_path(results_dir)).records(list(jobs))
    return found, [jobs[k].spec.label() for k in missing]


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m uavmec.sweeps.study <name> [profile=…] [results_dir=…] [out=…]``."""
    args = list(sys.argv[1:] if argv is None else argv)
    studies = list_studies()
    if not args or "=" in args[0] or args[0] not in studies:
        print(f"usage: python -m uavmec.sweeps.study <name> [key=value …]; studies: "
              f"{', '.join(studies) or 'none'}", file=sys.stderr)
        return 2
    name, rest = args[0], args[1:]
    opts: Mapping[str, str] = dict(a.split("=", 1) for a in rest if a.split("=", 1)[0]
                                   in ("results_dir", "out"))
    overrides = [a for a in rest if a.split("=", 1)[0] not in ("results_dir", "out")]
    found, missing = study_records(name, overrides, results_dir=opts.get("results_dir",
                                                                         "results"))
    text = (f"## Study `{name}` ({len(found)} records)\n\n" + study_table(found) + "\n"
            if found else f"## Study `{name}`\n\n_no records_\n")
    if missing:
        text += (f"\n{len(missing)} runs without a record (`python -m uavmec.sweep -m "
                 f"+experiment=study/{name}` makes them): "
                 + ", ".join(f"`{m}`" for m in missing[:10]) + (" …" if len(missing) > 10 else "")
                 + "\n")
    if "out" in opts:
        atomic_write_text(resolve_path(opts["out"]), text)
    print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

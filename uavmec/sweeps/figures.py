"""Aggregation of the cached run records into every figure of SPEC §13 and ``docs/results.md``.

Each experiment (``conf/experiment/<name>.yaml``) has one figure,
``figures/<name>.png`` and ``.pdf``, drawn by :mod:`uavmec.plotting.figures` from the
records its index lists (``results/index/<profile label>/<name>/``, the label
``<profile name>-<hash>``, see :func:`~uavmec.sweeps.runs.profile_label`): every run that a
sweep of that experiment at that profile asked for, whether it ran then or was
found in the cache. Curves are means over seeds with 95 % Student-t bands
(:mod:`uavmec.analysis.stats`); random, greedy and the analytic lower bound are
reference curves. ``docs/results.md`` gets the paper's claims as rows with a measured
effect, a 95 % CI over seeds and a verdict (:mod:`uavmec.analysis.claims`), the results
and overhead tables (SPEC §7, §12), one table per figure and how the reproduction was
run.

``python -m uavmec.sweeps.figures profile=quick`` re-aggregates without running
anything (same keys as ``experiments/reproduce_figures.py``).
"""

from __future__ import annotations

import datetime as _dt
import math
import os
import platform
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from omegaconf import OmegaConf

from uavmec.analysis.results import RunRecord
from uavmec.errors import UsageError
from uavmec.env.config import EnvConfig
from uavmec.sweeps.runs import CONF_DIR, ROOT, ResultStore, resolve_path
from uavmec.io import atomic_write_text

__all__ = ["FigureSpec", "FIGURES", "EXPERIMENTS", "figure_records", "write_figure",
           "results_page", "label_for", "aggregate", "NoRecords", "FewerRecords", "page_counts",
           "missing_note", "expected_runs", "summary_lines", "actor_presets",
           "machine_description", "main"]

Paths = tuple[Path, Path]
REFS = ("random", "greedy")
FIXED = ("greedy", "static", "random")
PRIOR_NOTE = ("Absolute AoI; the learners over greedy and random, the prior variants "
              "included: the sweep-point table (\"Every sweep point\", above).")


def _plot():
    from uavmec.plotting import figures as F

    return F


@dataclass(frozen=True)
class FigureSpec:
    """One figure: its experiment, how to draw it, its caption and the table's group keys."""

    experiment: str
    caption: str
    draw: Callable[[Sequence[RunRecord], Path], Paths]
    table_by: tuple[str, ...] = ("algo",)
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    table_note: str = ""
    """Instead of a table: where the page shows this figure's numbers."""
    table: Callable[[Sequence[RunRecord]], str] | None = None
    """The figure's own table (markdown, from its records) instead of the results table."""
    table_uav: bool = True
    """The results table's UAV-tier column; off for a figure of BS AoI only."""
    table_policies: tuple[str, ...] = ()
    """Only these policies' rows (the others are another figure's table: ``table_note`` says
    which); empty = every policy."""
    table_ratios: bool = True
    """The BS / random and BS / greedy columns; off where the sweep-point table has them."""


FIGURES: dict[str, FigureSpec] = {s.experiment: s for s in (
    FigureSpec("fig1_rewards", "Fig. 1: return per training episode, FRL vs MADDPG",
               lambda r, p: _plot().fig1_rewards(r, p, algos=("frl", "maddpg"), references=REFS),
               ("policy",)),
    FigureSpec("fig2_trajectories", "Fig. 2: FRL UAV trajectories, K = 9 and K = 18",
               lambda r, p: _plot().fig2_trajectories(r, p, num_devices=(9, 18), algos=("frl",)),
               ("policy", "env.num_devices"),
               table_note="Its runs are fig. 3's FRL points at F = 4, K = 9 and 18 (its table)."),
    FigureSpec("fig3_aoi_vs_k", "Fig. 3: mean AoI at the UAVs and at the BS vs K, per F",
               lambda r, p: _plot().fig3_aoi_vs_devices(r, p, algo="frl", references=REFS),
               ("policy", "env.hop1_subcarriers", "env.num_devices"),
               table_policies=("frl", *FIXED), table_note=PRIOR_NOTE, table_ratios=False),
    FigureSpec("fig4_uav_compute", "Fig. 4: AoI vs K with UAV compute and relay-only",
               lambda r, p: _plot().fig4_uav_compute(r, p, algos=("frl", "maddpg"),
                                                     references=REFS),
               ("policy", "env.uav_compute", "env.num_devices"),
               table_policies=("frl", "maddpg", *FIXED), table_note=PRIOR_NOTE, table_ratios=False),
    FigureSpec("fig4b_high_load",
               "Fig. 4b: AoI vs K up to high load with UAV compute and relay-only, fixed policies",
               lambda r, p: _plot().fig4_uav_compute(r, p, algos=("greedy", "static"),
                                                     references=("random",)),
               ("policy", "env.uav_compute", "env.num_devices"),
               table_note="Its numbers are fig. 4's table (K ≤ 24) and the claim rows "
                          "\"UAV compute vs relay-only\" at K = 24 and 30 (greedy, static)."),
    FigureSpec("fig5_noma_vs_ofdma", "Fig. 5: AoI vs L, PD-NOMA vs OFDMA",
               lambda r, p: _plot().fig5_aoi_vs_hop2(r, p, algo="frl", references=REFS),
               ("policy", "env.noma_users", "env.hop2_subcarriers"),
               table_policies=("frl", *FIXED), table_note=PRIOR_NOTE, table_ratios=False),
    FigureSpec("fig6_frl_vs_maddpg_l", "Fig. 6: BS AoI vs L, FRL vs MADDPG (from scratch and on the "
               "greedy prior), PD-NOMA and OFDMA",
               lambda r, p: _plot().fig6_bs_aoi_vs_hop2_algos(
                   r, p, algos=("frl", "maddpg", "frl+prior", "maddpg+prior"), references=REFS),
               ("policy", "env.noma_users", "env.hop2_subcarriers"), table_uav=False,
               table_policies=("maddpg",),
               table_note="FRL, greedy, static and random at these points are fig. 5's runs "
                          "(its table), every learner over greedy the sweep-point table's; "
                          "MADDPG:"),
    FigureSpec("fig9_frl_vs_maddpg",
               "Fig. 9: FRL vs MADDPG on fresh seeds (100–104), return per training episode, "
               "learning=cpu (solid), paper (dashed) and on the greedy prior",
               lambda r, p: _plot().fig1_rewards(r, p, algos=("frl", "maddpg", "frl+prior",
                                                              "maddpg+prior", "frl[paper]",
                                                              "maddpg[paper]"),
                                                 references=(*REFS, "greedy_obs")),
               ("policy",)),
    FigureSpec("fig8_policies_vs_k",
               "Fig. 8: BS AoI vs K, every policy (FRL, FRL + prior, MADDPG, MADDPG + prior, "
               "greedy, static, random, 4 BenchMARL baselines) and the bound",
               lambda r, p: _plot().fig8_policies_vs_devices(r, p),
               ("policy", "env.num_devices"), table_uav=False),
    FigureSpec("fig11_frl_vs_maddpg_l_fresh",
               "Fig. 11: BS AoI vs L, FRL vs MADDPG on fresh seeds (100–104), PD-NOMA and OFDMA, "
               "learning=cpu (solid) and paper (dashed)",
               lambda r, p: _plot().fig6_bs_aoi_vs_hop2_algos(
                   r, p, algos=("frl", "maddpg", "frl[paper]", "maddpg[paper]"),
                   references=REFS),
               ("policy", "env.noma_users", "env.hop2_subcarriers"), table_uav=False,
               table_note="Its numbers are the fresh-seed rows of the sweep-point table "
                          "(\"Every sweep point\", above)."),
    FigureSpec("fig12_benchmarl_baselines",
               "Fig. 12: BenchMARL's MAPPO, IPPO, MADDPG, MASAC (defaults, 2×128 MLPs) at the "
               "quick budget and 5× it, beside FRL and MADDPG, default scenario, seeds 0–2",
               lambda r, p: _plot().fig12_baselines(r, p), ("policy",),
               table_note="Its numbers are the `bm_*` rows of the default-scenario table "
                          "(seeds 0–2, ratios per seed) and fig. 1's table (FRL, MADDPG, "
                          "greedy and random on the same seeds)."),
    FigureSpec("fig10_frl_ablation",
               "Fig. 10: FRL's ablations on fresh seeds (100–104), default scenario: one part "
               "removed at a time",
               lambda r, p: _plot().fig10_frl_ablation(r, p),
               ("policy",), table=lambda r: _plot().ablation_table_markdown(r)),
)}
EXPERIMENTS = tuple(FIGURES)


def figure_records(store: ResultStore, label: str, experiment: str
                   ) -> tuple[list[RunRecord], list[str]]:
    """The records indexed for ``experiment`` under the profile ``label``, and indexed keys
    without one."""
    return store.records(store.index_keys(label, experiment))


def write_figure(experiment: str, records: Sequence[RunRecord], figures_dir: str | Path
                 ) -> tuple[Paths, list[str]]:
    """Draw one experiment's figure as PNG and PDF; returns the paths and the plot warnings."""
    spec = FIGURES[experiment]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        paths = spec.draw(list(records), resolve_path(figures_dir) / experiment)
    return paths, [str(w.message) for w in caught if issubclass(w.category, UserWarning)]


def actor_presets(config_dir: str | Path = CONF_DIR) -> dict[str, tuple[int, ...]]:
    """Actor hidden widths of every ``conf/profile/*.yaml`` (for the overhead table)."""
    out = {}
    for p in sorted(Path(config_dir, "profile").glob("*.yaml")):
        node = OmegaConf.load(p)
        out[str(node.get("name", p.stem))] = tuple(int(h) for h in node.net.actor_hidden)
    order = {"smoke": 0, "quick": 1, "paper": 2}
    return dict(sorted(out.items(), key=lambda kv: (order.get(kv[0], 9), kv[0])))


def machine_description() -> str:
    """CPU model, core count, OS, Python and torch versions."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        import torch

        torch_v = torch.__version__
    except ImportError:  # pragma: no cover
        torch_v = "?"
    return (f"{cpu}, {os.cpu_count()} logical CPUs, {platform.system()} {platform.release()}, "
            f"Python {platform.python_version()}, torch {torch_v}")


def _minutes(s: float) -> str:
    return f"{s / 60:.1f} min" if s < 5400 else f"{s / 3600:.2f} h"


def _show(path: str | os.PathLike) -> str:
    p = Path(path).resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(p)


def _rel(path: Path, start: Path) -> str:
    return os.path.relpath(path, start).replace(os.sep, "/")


def _trained(record: RunRecord) -> bool:
    """Whether a record's policy was trained (here, or by another framework's baseline)."""
    from uavmec import registry

    return registry.kind_of(record.algo) in ("learned", "baseline")


def results_page(by_experiment: Mapping[str, Sequence[RunRecord]], *, label: str,
                 figure_paths: Mapping[str, Paths], docs_path: Path,
                 meta: Mapping[str, Any] | None = None,
                 notes: Mapping[str, Sequence[str]] | None = None) -> str:
    """The markdown of ``docs/results.md`` (see the module docstring)."""
    from uavmec.plotting.figures import results_markdown, results_table_markdown

    meta = dict(meta or {})
    unique: dict[str, RunRecord] = {}
    for recs in by_experiment.values():
        for r in recs:
            unique.setdefault(str(r.extra.get("key", id(r))), r)
    records = list(unique.values())
    figs = {FIGURES[e].caption: _rel(figure_paths[e][0], docs_path.parent)
            for e in by_experiment if e in figure_paths and e in FIGURES}
    profile = label.rsplit("-", 1)[0]
    page = results_markdown(records, title=f"Results (profile `{profile}`)",
                            overhead_cfg=EnvConfig(), actor_presets=actor_presets(),
                            figures=figs)
    learned = [r for r in records if _trained(r)]
    compute_s = math.fsum(r.wall_s for r in records)
    command = meta.get("command") or (f"make reproduce-figures PROFILE={profile}` "
                                      f"(`python experiments/reproduce_figures.py profile={profile}")
    lines = ["## How this was produced", "",
             f"* command: `{command}`",
             f"* profile: `{profile}` (index label `{label}`: name and hash of the resolved "
             "profile node)",
             f"* written: {meta.get('date') or _dt.datetime.now(_dt.timezone.utc):%Y-%m-%d %H:%M} UTC"]
    kept = meta.get("kept_lines") or {}
    lines.append(kept.get("machine") or f"* machine: {meta.get('machine') or machine_description()}")
    if kept.get("wall"):
        lines.append(kept["wall"])
    elif "wall_s" in meta:
        lines.append(f"* total wall time of this reproduction: {_minutes(float(meta['wall_s']))}"
                     f" ({meta.get('computed', '?')} runs computed now, "
                     f"{meta.get('cached', '?')} found in the cache)")
    lines += [f"* {len(records)} unique runs ({len(learned)} trained, "
              f"{len(records) - len(learned)} heuristic evaluations); their own wall time "
              f"summed: {_minutes(compute_s)}",
              "* every point: mean over seeds ± 95 % Student-t half-width (n/a with one seed); "
              "the lower bound is SPEC §11's long-run bound, computed, not run", ""]
    lines += ["| experiment | runs | seeds | trained | missing |", "|---|---:|---:|---:|---:|"]
    missing_all = meta.get("missing") or {}
    for e, recs in by_experiment.items():
        missing = len(missing_all.get(e, ()))
        lines.append(f"| {e} | {len(recs)} | {len({r.seed for r in recs})} | "
                     f"{sum(map(_trained, recs))} | {missing} |")
    lines.append("")
    for e, miss in missing_all.items():
        if miss:
            names = ", ".join(f"`{m}`" for m in list(miss)[:MISSING_SHOWN])
            more = f" and {len(miss) - MISSING_SHOWN} more" if len(miss) > MISSING_SHOWN else ""
            lines += [f"Missing from {e} (expected by its sweep, no record): {names}{more}.", ""]
    head, sep, tail = page.partition("\n## ")  # the block goes before the first section
    block = "\n".join(lines)
    page = f"{head.rstrip()}\n\n{block}\n## {tail}" if sep else f"{page}\n{block}"
    extra = ["", "## Per-figure tables", ""]
    for e, recs in by_experiment.items():
        spec = FIGURES.get(e)  # an ad-hoc experiment (no figure): its name, one row per policy
        extra += [f"### {spec.caption if spec else e}", ""]
        shown = recs
        if spec is not None and spec.table_note:
            extra += [spec.table_note, ""]
            if not spec.table_policies:
                continue
        if not shown:
            extra.append("_no records_")
        elif spec is not None and spec.table is not None:
            extra.append(spec.table(shown))
        else:
            extra.append(results_table_markdown(shown, by=spec.table_by if spec else ("policy",),
                                                uav=spec.table_uav if spec else True,
                                                policies=spec.table_policies if spec else None,
                                                references=(REFS if spec is None or spec.table_ratios
                                                            else ())))
        for n in (notes or {}).get(e, ()):
            extra.append(f"\n> note: {n}")
        extra.append("")
    return page.rstrip() + "\n" + "\n".join(extra).rstrip() + "\n"


def label_for(profile: str, overrides: Sequence[str] = ()) -> str:
    """The index label of ``profile=<profile> <overrides>`` (composes one sweep job)."""
    from uavmec.sweeps.runs import expand

    return expand([f"profile={profile}", *overrides])[0].spec.profile_name


class NoRecords(UsageError):
    """Nothing to aggregate: the committed figures and results page are left as they are."""


class FewerRecords(UsageError):
    """The records found are fewer than the committed results page names: nothing written."""


MISSING_SHOWN = 5
"""How many missing runs the results page and the console name per experiment."""


def page_counts(docs_path: Path) -> dict[str, int]:
    """Records per experiment that an existing results page names (its ``| experiment | runs |``
    table); empty when there is no page."""
    try:
        text = docs_path.read_text()
    except OSError:
        return {}
    head = "| experiment | runs |"
    if head not in text:
        return {}
    out = {}
    for line in text.split(head, 1)[1].splitlines()[2:]:  # past the header's rest and |---|
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 2 or not cells[1].isdigit():
            break
        out[cells[0]] = int(cells[1])
    return out


def _provenance_lines(docs_path: Path) -> dict[str, str]:
    """The ``machine`` and ``total wall time`` lines of an existing results page: they
    describe the reproduction that computed its runs, so a rebuild that computes none keeps
    them."""
    try:
        text = docs_path.read_text()
    except OSError:
        return {}
    out = {}
    for line in text.splitlines():
        if line.startswith("* machine: "):
            out.setdefault("machine", line)
        elif line.startswith("* total wall time of this reproduction: "):
            out.setdefault("wall", line)
    return out


def aggregate(*, label: str, results_dir: str | Path = "results",
              figures_dir: str | Path = "figures", docs: str | Path | None = "docs/results.md",
              experiments: Sequence[str] | None = None,
              meta: Mapping[str, Any] | None = None,
              expected: Mapping[str, Sequence[tuple[str, str]]] | None = None,
              force: bool = False) -> dict[str, Any]:
    """Write the figure (PNG + PDF) of every experiment that has records and, if ``docs``,
    the results page.

    ``label`` is the profile's index label (:func:`label_for`, e.g. ``quick-3f09a1c2``).
    An experiment without a single record keeps its existing figure files (it is
    listed under ``"skipped"``); with no record at all nothing is written and
    :class:`NoRecords` is raised, so a fresh clone cannot blank the committed
    ``figures/`` and ``docs/results.md``.

    ``expected`` (``{experiment: [(key, label), ...]}``, the jobs its sweep would run) makes
    the figures from exactly those runs and counts every expected run without a record as
    missing, by label; without it, the runs come from the experiment's index.

    With ``docs``, an existing results page is a floor: if an experiment would be drawn from
    fewer records than the page names, nothing is written and :class:`FewerRecords` says
    what would have been lost, unless ``force``.

    Returns ``{"figures": {experiment: (png, pdf)}, "records": {experiment: n},
    "missing": {experiment: [labels or keys]}, "notes": {experiment: [warnings]}, "skipped":
    [experiments], "docs": path}``.
    """
    store = ResultStore(Path(results_dir))
    names = list(experiments or EXPERIMENTS)
    by_exp, missing, paths, notes = {}, {}, {}, {}
    for e in names:
        if expected is not None and e in expected:
            want = dict(expected[e])
            found, absent = store.records(list(want))
            by_exp[e], missing[e] = found, [want[k] for k in absent]
        else:
            by_exp[e], missing[e] = figure_records(store, label, e)
    if not any(by_exp.values()):
        raise NoRecords(f"no run records for profile `{label}` under {_show(store.root)} "
                        f"(index/{label}/…): nothing written, figures and docs left as they "
                        "are; run the sweeps first (make reproduce-figures)")
    if docs and not force:
        before = page_counts(resolve_path(docs))
        lost = [(e, len(by_exp[e]), before[e]) for e in names
                if e in before and len(by_exp[e]) < before[e]]
        if lost:
            detail = "; ".join(
                f"{e}: {n} records against {b}"
                + (f" (missing: {', '.join(map(str, missing[e][:MISSING_SHOWN]))}"
                   f"{', …' if len(missing[e]) > MISSING_SHOWN else ''})" if missing[e] else "")
                for e, n, b in lost)
            raise FewerRecords(
                f"{_show(resolve_path(docs))} names more records than were found — {detail}: "
                "nothing written, figures and page left as they are (force=true overwrites)")
    meta = dict(meta or {})
    if docs and not meta.get("computed"):
        meta.setdefault("kept_lines", _provenance_lines(resolve_path(docs)))
    skipped = [e for e in names if not by_exp[e]]
    for e in names:
        if by_exp[e]:
            paths[e], notes[e] = write_figure(e, by_exp[e], figures_dir)
        else:
            notes[e] = [f"no records: {_show(resolve_path(figures_dir) / e)}.png left as it is"]
    out: dict[str, Any] = {"figures": paths, "records": {e: len(r) for e, r in by_exp.items()},
                           "missing": missing, "notes": notes, "skipped": skipped, "docs": None}
    if docs:
        docs_path = resolve_path(docs)
        page = results_page(by_exp, label=label, figure_paths=paths, docs_path=docs_path,
                            meta={**meta, "missing": missing}, notes=notes)
        out["docs"] = atomic_write_text(docs_path, page)
    return out


def missing_note(missing: Sequence[str]) -> str:
    """``", 3 missing: a, b, c"`` for the console (the first :data:`MISSING_SHOWN`), or ``""``."""
    if not missing:
        return ""
    names = ", ".join(map(str, missing[:MISSING_SHOWN]))
    return f", {len(missing)} missing: {names}{', …' if len(missing) > MISSING_SHOWN else ''}"


def expected_runs(plan: Mapping[str, Sequence[Any]]) -> dict[str, list[tuple[str, str]]]:
    """``aggregate``'s ``expected``: ``{experiment: [(key, label), ...]}`` of a plan of jobs."""
    return {e: [(j.key, j.spec.label()) for j in js] for e, js in plan.items()}


def summary_lines(out: Mapping[str, Any]) -> list[str]:
    """What a command prints of :func:`aggregate`'s result: one line per figure (records,
    missing runs, files), the skipped experiments and the results page."""
    lines = [f"{e}: {out['records'][e]} records{missing_note(out['missing'][e])} "
             f"-> {_show(png)} (+ .pdf)" for e, (png, _) in out["figures"].items()]
    lines += [f"{e}: 0 records, figure not written" for e in out["skipped"]]
    if out["docs"]:
        lines.append(f"wrote {_show(out['docs'])}")
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m uavmec.sweeps.figures profile=quick [profile.<key>=…] [figures_dir=…]
    [docs=…] [results_dir=…] [experiments=a,b]``."""
    args = {"profile": "quick", "results_dir": "results", "figures_dir": "figures",
            "docs": "docs/results.md", "experiments": "all", "force": "false"}
    profile_overrides = []
    for a in (sys.argv[1:] if argv is None else argv):
        k, eq, v = a.partition("=")
        if eq and k.startswith("profile."):
            profile_overrides.append(a)
        elif not eq or k not in args:
            print(f"error: expected key=value with key in {', '.join(args)} or profile.<key>; "
                  f"got `{a}`", file=sys.stderr)
            return 2
        else:
            args[k] = v
    exps = None if args["experiments"] == "all" else args["experiments"].split(",")
    bad = [e for e in exps or () if e not in FIGURES]
    if bad:
        print(f"error: unknown experiment `{bad[0]}`; choices: {', '.join(EXPERIMENTS)}",
              file=sys.stderr)
        return 2
    from uavmec.sweeps.runs import expand_experiment

    plan = {e: expand_experiment(e, [f"profile={args['profile']}", *profile_overrides])
            for e in exps or EXPERIMENTS}
    try:
        out = aggregate(label=label_for(args["profile"], profile_overrides),
                        results_dir=args["results_dir"], figures_dir=args["figures_dir"],
                        docs=args["docs"] or None, experiments=exps,
                        expected=expected_runs(plan), force=args["force"].lower() == "true")
    except (NoRecords, FewerRecords) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print("\n".join(summary_lines(out)))
    return 0


if __name__ == "__main__":
    sys.exit(main())

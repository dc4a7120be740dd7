"""The figures and tables of SPEC §13, drawn from run records.

Each ``figN_*`` function takes a list of :class:`~uavmec.analysis.results.RunRecord`
and an output stem (path without suffix) and writes ``<stem>.png`` and
``<stem>.pdf``; it returns both paths. Curves are means over seeds with shaded
95 % confidence bands (no band where a point has one seed). Reference curves —
``random``, ``greedy``, the lower bound — are drawn when records for them exist.

Figures are built with :class:`matplotlib.figure.Figure` and the Agg canvas, so
nothing is displayed and no global pyplot state or backend is touched.

When a directory holds several sweeps, pass ``where={"tag": "fig3"}`` (or any
:func:`~uavmec.analysis.results.filter_records` condition) so that curves do not
mix settings from other sweeps.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from uavmec.analysis.overhead import overhead_markdown
from uavmec.analysis.results import (Curve, RunRecord, aggregate_curves, env_diff,
                                     filter_records, headline_claims, reward_curves)
from uavmec.analysis.stats import group_by, mean_ci, sort_key
from uavmec.env.config import EnvConfig

__all__ = [
    "fig1_rewards",
    "fig2_trajectories",
    "fig3_aoi_vs_devices",
    "fig4_uav_compute",
    "fig5_aoi_vs_hop2",
    "fig6_bs_aoi_vs_hop2_algos",
    "fig7_tables",
    "results_table_markdown",
    "reference_setting",
    "results_markdown",
    "write_results_markdown",
    "ALGO_STYLE",
]

Paths = tuple[Path, Path]

ALGO_STYLE: dict[str, dict[str, Any]] = {
    "frl": {"color": "C0", "linestyle": "-", "marker": "o", "label": "FRL"},
    "maddpg": {"color": "C1", "linestyle": "-", "marker": "s", "label": "MADDPG"},
    "greedy": {"color": "C2", "linestyle": "--", "marker": "^", "label": "greedy"},
    "static": {"color": "C4", "linestyle": "-.", "marker": "v", "label": "static"},
    "random": {"color": "C7", "linestyle": ":", "marker": "x", "label": "random"},
}
BOUND_STYLE = {"color": "k", "linestyle": (0, (1, 1)), "marker": None, "label": "lower bound"}
TIER = {"aoi_uav": "mean AoI at the UAVs (slots)", "aoi_bs": "mean AoI at the BS (slots)"}
XLABEL = {"env.num_devices": "number of devices K",
          "env.hop1_subcarriers": "hop-1 subcarriers F",
          "env.hop2_subcarriers": "hop-2 subcarriers L"}


# ----------------------------------------------------------------------------- helpers
def _figure(ncols: int, *, width: float = 5.0, height: float = 3.8) -> tuple[Figure, list]:
    fig = Figure(figsize=(width * ncols, height), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, ncols, squeeze=False)[0]
    return fig, list(axes)


def _save(fig: Figure, out_stem: str | Path) -> Paths:
    stem = Path(out_stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    png, pdf = Path(f"{stem}.png"), Path(f"{stem}.pdf")
    fig.savefig(png, dpi=150)
    fig.savefig(pdf)
    return png, pdf


def _no_data(ax, what: str) -> None:
    warnings.warn(f"no records for {what}", stacklevel=3)
    ax.text(0.5, 0.5, f"no records\n{what}", ha="center", va="center", transform=ax.transAxes,
            color="0.4")


def _draw(ax, curve: Curve, *, color: Any, linestyle: Any = "-", marker: Any = None,
          label: str | None = None, linewidth: float = 1.6, alpha: float = 0.2) -> None:
    """Mean line and, where the half-width is finite, a shaded CI band."""
    ax.plot(curve.x, curve.mean, color=color, linestyle=linestyle, marker=marker,
            markersize=4, linewidth=linewidth, label=label)
    lo = [m - h if math.isfinite(h) else m for m, h in zip(curve.mean, curve.half_width)]
    hi = [m + h if math.isfinite(h) else m for m, h in zip(curve.mean, curve.half_width)]
    if any(math.isfinite(h) and h > 0 for h in curve.half_width):
        ax.fill_between(curve.x, lo, hi, color=color, alpha=alpha, linewidth=0)


def _bound_curves(records: Sequence[RunRecord], *, x: str,
                  curve: Sequence[str]) -> dict[tuple, Curve]:
    return aggregate_curves(records, x=x, y="lower_bound_bs", curve=curve)


def _finish(ax, *, xlabel: str, ylabel: str, title: str | None = None,
            integer_x: bool = True) -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if integer_x:
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    if title:
        ax.set_title(title)
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)


def _select(records: Sequence[RunRecord], where: Mapping[str, Any] | None) -> list[RunRecord]:
    return filter_records(records, where) if where else list(records)


def _check_pooling(records: Sequence[RunRecord], *, keys: Sequence[str], what: str) -> None:
    """Warn when one plotted point would average runs of different settings.

    Records that agree on ``keys`` (the curve keys and the x key) must agree on
    the whole environment configuration too, else the point mixes sweeps.
    """
    env_keys = {k.split(".", 1)[1] for k in keys if k.startswith("env.")}
    seen: dict[tuple, set[str]] = {}
    for r in records:
        env = {k: v for k, v in r.config.to_dict().items() if k not in env_keys}
        seen.setdefault(tuple(r.get(k) for k in keys), set()).add(
            json.dumps(env, sort_keys=True))
    mixed = [k for k, v in seen.items() if len(v) > 1]
    if mixed:
        warnings.warn(
            f"{what}: {len(mixed)} plotted point(s) average runs of different settings "
            f"(e.g. {dict(zip(keys, mixed[0]))}); pass where=... to select one sweep",
            stacklevel=3)


def _series_plot(ax, records: Sequence[RunRecord], *, x: str, y: str, series: str,
                 algos: Sequence[str], series_label: Callable[[Any], str],
                 series_color: Callable[[int, Any], Any] | None, bound: bool) -> bool:
    """Curves keyed by (algo, series value); colour by series (or algo), style by algo."""
    _check_pooling(filter_records(records, {"algo": set(algos)}), keys=("algo", series, x),
                   what=f"{y} vs {x}")
    curves = aggregate_curves(records, x=x, y=y, curve=("algo", series),
                              where={"algo": set(algos)})
    values = sorted({k[1] for k in curves}, key=sort_key)
    multi_algo = len({k[0] for k in curves}) > 1
    for (algo, sval), c in curves.items():
        st = ALGO_STYLE[algo]
        i = values.index(sval)
        color = series_color(i, sval) if series_color else st["color"]
        label = series_label(sval)
        if multi_algo or series_color is None:
            label = f"{st['label']}, {label}"
        _draw(ax, c, color=color, linestyle=st["linestyle"], marker=st["marker"], label=label,
              linewidth=1.8 if algo in ("frl", "maddpg") else 1.1)
    if bound:
        for (sval,), c in _bound_curves(records, x=x, curve=(series,)).items():
            if sval not in values:
                continue
            i = values.index(sval)
            color = series_color(i, sval) if series_color else "k"
            _draw(ax, c, color=color, linestyle=BOUND_STYLE["linestyle"], linewidth=1.0,
                  label=f"bound, {series_label(sval)}")
    return bool(curves)


# ----------------------------------------------------------------------------- figures
def fig1_rewards(records: Sequence[RunRecord], out_stem: str | Path, *,
                 algos: Sequence[str] = ("frl", "maddpg"),
                 references: Sequence[str] = ("random", "greedy"),
                 where: Mapping[str, Any] | None = None, smooth: int = 1) -> Paths:
    """Fig. 1: return per training episode, FRL vs MADDPG; (a) UAV agents (mean), (b) BS.

    Reference policies (no training) are horizontal bands at their mean evaluation
    return (``eval_rewards``). ``smooth`` > 1 applies a trailing moving average of
    that many episodes to the mean and the band.
    """
    recs = _select(records, where)
    _check_pooling([r for r in recs if r.algo in algos and r.train_rewards], keys=("algo",),
                   what="training return")
    fig, axes = _figure(2)
    for ax, group, title in zip(axes, ("uav", "bs"), ("(a) UAV agents", "(b) BS agent")):
        curves = reward_curves(recs, group=group, curve=("algo",), where={"algo": set(algos)})
        for (algo,), c in curves.items():
            if smooth > 1:
                c = _smooth(c, smooth)
            _draw(ax, c, **ALGO_STYLE[algo])
        for algo in references:
            vals = [r.get(f"eval_rewards.{group}") for r in recs if r.algo == algo]
            vals = [v for v in vals if v is not None]
            if not vals:
                continue
            ci = mean_ci(vals)
            st = ALGO_STYLE[algo]
            ax.axhline(ci.mean, color=st["color"], linestyle=st["linestyle"],
                       linewidth=1.0, label=f"{st['label']} (eval)")
            if math.isfinite(ci.half_width):
                ax.axhspan(ci.low, ci.high, color=st["color"], alpha=0.12, linewidth=0)
        if not curves:
            _no_data(ax, f"train_rewards[{group!r}] of {', '.join(algos)}")
        _finish(ax, xlabel="training episode", ylabel="return per episode", title=title)
    return _save(fig, out_stem)


def _smooth(c: Curve, window: int) -> Curve:
    def avg(xs: Sequence[float]) -> tuple[float, ...]:
        out = []
        for i in range(len(xs)):
            seg = [v for v in xs[max(0, i - window + 1): i + 1] if math.isfinite(v)]
            out.append(sum(seg) / len(seg) if seg else math.nan)
        return tuple(out)

    return Curve(c.x, avg(c.mean), avg(c.half_width), c.n)


def fig2_trajectories(records: Sequence[RunRecord], out_stem: str | Path, *,
                      num_devices: Sequence[int] = (9, 18),
                      algos: Sequence[str] = ("frl", "maddpg", "greedy", "static", "random"),
                      where: Mapping[str, Any] | None = None) -> Paths:
    """Fig. 2: UAV trajectories for K = 9 and K = 18 devices (one panel each).

    Per K the first record with a trajectory is drawn, preferring ``algos`` in
    order and then the lowest seed: devices (×), the BS (▲), each UAV's path from
    its start (○) to its end (□), and the coverage circle (radius r_max) around
    each final position.
    """
    recs = [r for r in _select(records, where) if r.trajectory is not None]
    fig, axes = _figure(len(num_devices), width=4.6, height=4.6)
    for ax, k in zip(axes, num_devices):
        cands = [r for r in recs if r.get("env.num_devices") == k and r.algo in algos]
        cands.sort(key=lambda r: (list(algos).index(r.algo), r.seed))
        if not cands:
            _no_data(ax, f"a trajectory with K = {k}")
            ax.set_title(f"K = {k}")
            continue
        r = cands[0]
        tr, area = r.trajectory, r.get("env.area_m")
        dev = tr["devices"]
        ax.scatter([p[0] for p in dev], [p[1] for p in dev], marker="x", color="0.3", s=25,
                   label="devices", zorder=3)
        ax.scatter([tr["bs"][0]], [tr["bs"][1]], marker="^", color="k", s=60, label="BS",
                   zorder=4)
        path = tr["uav_xy"]
        m = len(path[0]) if path else 0
        radius = float(tr["coverage_radius_m"])
        for j in range(m):
            xs = [step[j][0] for step in path]
            ys = [step[j][1] for step in path]
            color = f"C{j % 10}"
            ax.plot(xs, ys, color=color, linewidth=1.4, label=f"UAV {j + 1}")
            ax.plot(xs[0], ys[0], marker="o", color=color, markersize=5)
            ax.plot(xs[-1], ys[-1], marker="s", color=color, markersize=5)
            theta = [2 * math.pi * i / 96 for i in range(97)]
            ax.plot([xs[-1] + radius * math.cos(t) for t in theta],
                    [ys[-1] + radius * math.sin(t) for t in theta],
                    color=color, linestyle="--", linewidth=0.7, alpha=0.7)
        ax.set_xlim(0, area)
        ax.set_ylim(0, area)
        ax.set_aspect("equal")
        _finish(ax, xlabel="x (m)", ylabel="y (m)", integer_x=False,
                title=f"K = {k} ({ALGO_STYLE[r.algo]['label']}, seed {r.seed}, {len(path)} steps)")
    return _save(fig, out_stem)


def fig3_aoi_vs_devices(records: Sequence[RunRecord], out_stem: str | Path, *,
                        algo: str = "frl", references: Sequence[str] = ("random", "greedy"),
                        where: Mapping[str, Any] | None = None) -> Paths:
    """Fig. 3: mean AoI at the UAVs (a) and at the BS (b) vs K, one colour per F.

    ``algo`` is drawn solid; ``references`` in their own line styles with the same
    colour per F; the lower bound per F (dotted) in panel (b).
    """
    recs = _select(records, where)
    fig, axes = _figure(2)
    for ax, y, title in zip(axes, ("aoi_uav", "aoi_bs"), ("(a) UAV tier", "(b) BS tier")):
        ok = _series_plot(ax, recs, x="env.num_devices", y=y, series="env.hop1_subcarriers",
                          algos=(algo, *references), series_label=lambda v: f"F = {v}",
                          series_color=lambda i, v: f"C{i % 10}", bound=(y == "aoi_bs"))
        if not ok:
            _no_data(ax, f"{algo} vs K")
        _finish(ax, xlabel=XLABEL["env.num_devices"], ylabel=TIER[y], title=title)
    return _save(fig, out_stem)


def fig4_uav_compute(records: Sequence[RunRecord], out_stem: str | Path, *,
                     algos: Sequence[str] = ("frl", "maddpg"),
                     references: Sequence[str] = ("greedy",),
                     where: Mapping[str, Any] | None = None) -> Paths:
    """Fig. 4: AoI vs K with UAV compute (solid) and relay-only (dashed), per algorithm.

    Panels: (a) UAV tier, (b) BS tier with the lower bound of each mode.
    """
    recs = _select(records, where)
    fig, axes = _figure(2)
    for ax, y, title in zip(axes, ("aoi_uav", "aoi_bs"), ("(a) UAV tier", "(b) BS tier")):
        sel = {"algo": set(algos) | set(references)}
        if y == "aoi_uav":
            _check_pooling(filter_records(recs, sel),
                           keys=("algo", "env.uav_compute", "env.num_devices"), what="fig. 4")
        curves = aggregate_curves(recs, x="env.num_devices", y=y,
                                  curve=("algo", "env.uav_compute"), where=sel)
        for (a, compute), c in curves.items():
            st = ALGO_STYLE[a]
            _draw(ax, c, color=st["color"], marker=st["marker"],
                  linestyle="-" if compute else "--",
                  linewidth=1.8 if a in algos else 1.0,
                  label=f"{st['label']}, {'UAV compute' if compute else 'relay-only'}")
        if y == "aoi_bs":
            for (compute,), c in _bound_curves(recs, x="env.num_devices",
                                               curve=("env.uav_compute",)).items():
                _draw(ax, c, color="k", linestyle=(0, (1, 1)) if compute else (0, (3, 2)),
                      linewidth=1.0,
                      label=f"bound, {'UAV compute' if compute else 'relay-only'}")
        if not curves:
            _no_data(ax, "AoI vs K with and without UAV compute")
        _finish(ax, xlabel=XLABEL["env.num_devices"], ylabel=TIER[y], title=title)
    return _save(fig, out_stem)


def _access(n: Any) -> str:
    return "OFDMA" if n == 1 else f"PD-NOMA ({n} users)"


def fig5_aoi_vs_hop2(records: Sequence[RunRecord], out_stem: str | Path, *,
                     algo: str = "frl", references: Sequence[str] = ("greedy",),
                     where: Mapping[str, Any] | None = None) -> Paths:
    """Fig. 5: AoI vs L, PD-NOMA (noma_users = 2) vs OFDMA (noma_users = 1).

    Panels: (a) UAV tier, (b) BS tier (with the lower bound per access scheme).
    """
    recs = _select(records, where)
    fig, axes = _figure(2)
    for ax, y, title in zip(axes, ("aoi_uav", "aoi_bs"), ("(a) UAV tier", "(b) BS tier")):
        ok = _series_plot(ax, recs, x="env.hop2_subcarriers", y=y, series="env.noma_users",
                          algos=(algo, *references), series_label=_access,
                          series_color=lambda i, v: f"C{i % 10}", bound=(y == "aoi_bs"))
        if not ok:
            _no_data(ax, f"{algo} vs L")
        _finish(ax, xlabel=XLABEL["env.hop2_subcarriers"], ylabel=TIER[y], title=title)
    return _save(fig, out_stem)


def fig6_bs_aoi_vs_hop2_algos(records: Sequence[RunRecord], out_stem: str | Path, *,
                              algos: Sequence[str] = ("frl", "maddpg"),
                              references: Sequence[str] = ("random", "greedy"),
                              noma_users: Sequence[int] = (2, 1),
                              where: Mapping[str, Any] | None = None) -> Paths:
    """Fig. 6: BS AoI vs L, FRL vs MADDPG, under PD-NOMA (a) and OFDMA (b)."""
    recs = _select(records, where)
    fig, axes = _figure(len(noma_users))
    for i, (ax, n) in enumerate(zip(axes, noma_users)):
        sub = filter_records(recs, {"env.noma_users": n})
        _check_pooling(filter_records(sub, {"algo": set(algos) | set(references)}),
                       keys=("algo", "env.hop2_subcarriers"), what=f"fig. 6 ({_access(n)})")
        curves = aggregate_curves(sub, x="env.hop2_subcarriers", y="aoi_bs", curve=("algo",),
                                  where={"algo": set(algos) | set(references)})
        for (a,), c in curves.items():
            _draw(ax, c, **ALGO_STYLE[a], linewidth=1.8 if a in algos else 1.0)
        for _, c in _bound_curves(sub, x="env.hop2_subcarriers", curve=()).items():
            _draw(ax, c, **BOUND_STYLE, linewidth=1.0)
        if not curves:
            _no_data(ax, f"BS AoI vs L with noma_users = {n}")
        _finish(ax, xlabel=XLABEL["env.hop2_subcarriers"], ylabel=TIER["aoi_bs"],
                title=f"({chr(ord('a') + i)}) {_access(n)}")
    return _save(fig, out_stem)


# ----------------------------------------------------------------------------- tables
def _fmt(ci_mean: float, hw: float) -> str:
    return f"{ci_mean:.2f} ± {hw:.2f}" if math.isfinite(hw) else f"{ci_mean:.2f} ± n/a"


def results_table_markdown(records: Sequence[RunRecord], *, by: Sequence[str] = ("algo",),
                           where: Mapping[str, Any] | None = None) -> str:
    """Markdown table: per group of ``by``, seeds, AoI at UAVs and BS (mean ± 95 % CI),
    the lower bound and BS AoI / bound."""
    recs = _select(records, where)
    header = [*by, "seeds", "AoI UAV (slots)", "AoI BS (slots)", "BS bound", "BS / bound"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(by) + "---:|" * 5]
    uav = {g.key: g.ci for g in group_by(recs, by=by, value="aoi_uav")}
    bs = {g.key: g.ci for g in group_by(recs, by=by, value="aoi_bs")}
    lbs = {g.key: g.ci for g in group_by(recs, by=by, value="lower_bound_bs")}
    order = {a: i for i, a in enumerate(ALGO_STYLE)}

    def row_order(key: tuple) -> tuple:
        return tuple((order.get(v, 99), sort_key(v)) for v in key)

    for key in sorted(bs, key=row_order):
        lb = lbs.get(key)
        cells = [str(v) for v in key] + [str(bs[key].n), _fmt(uav[key].mean, uav[key].half_width),
                                         _fmt(bs[key].mean, bs[key].half_width)]
        cells += [f"{lb.mean:.2f}", f"{bs[key].mean / lb.mean:.2f}"] if lb else ["–", "–"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def reference_setting(records: Sequence[RunRecord]) -> tuple[list[RunRecord], dict[str, Any]]:
    """The records of one setting for the results table, and its non-default env keys.

    The default configuration if any record has it; otherwise the setting with the
    most algorithms (then the most records, then the first in sort order).
    """
    sig: dict[str, list[RunRecord]] = {}
    for r in records:
        sig.setdefault(json.dumps(env_diff(r.config), sort_keys=True), []).append(r)
    if not sig:
        return [], {}
    if "{}" in sig:
        chosen = sig["{}"]
    else:
        chosen = max((sig[k] for k in sorted(sig)),
                     key=lambda rs: (len({r.algo for r in rs}), len(rs)))
    return chosen, env_diff(chosen[0].config)


def fig7_tables(records: Sequence[RunRecord], *,
                overhead_cfg: EnvConfig | None = None,
                actor_presets: Mapping[str, Sequence[int]] | None = None) -> str:
    """Fig. 7 as markdown: the results table at the reference setting and the overhead table."""
    recs, diff = reference_setting(records)
    setting = ", ".join(f"{k} = {v}" for k, v in diff.items()) or "default configuration"
    cfg = overhead_cfg or (recs[0].config if recs else EnvConfig())
    presets = actor_presets or {"paper": (2048, 1024, 512)}
    parts = [
        f"### Results ({setting})",
        "",
        "Mean over seeds ± 95 % Student-t half-width; AoI in slots (1 ms).",
        "",
        results_table_markdown(recs) if recs else "_no records_",
        "",
        "### Communication overhead",
        "",
        overhead_markdown(cfg, actor_presets=presets),
    ]
    return "\n".join(parts)


def results_markdown(records: Sequence[RunRecord], *, title: str = "Results",
                     overhead_cfg: EnvConfig | None = None,
                     actor_presets: Mapping[str, Sequence[int]] | None = None,
                     algos: Sequence[str] = ("frl", "maddpg"),
                     figures: Mapping[str, str] | None = None) -> str:
    """A ``docs/results.md``-style page: the paper's claims next to the measured ratios,
    the results and overhead tables, and links to figures (caption → relative path)."""
    claims = headline_claims(records, algos=algos)
    lines = [f"# {title}", "",
             f"Measured on {len(records)} run records "
             f"({', '.join(f'{a}: {n}' for a, n in _count_algos(records))}). "
             "Ratios are 1 − AoI_a / AoI_b of the mean AoI over matched settings (same "
             "environment configuration apart from the compared key); a positive "
             "percentage means the first named is better (lower AoI). What is measured is "
             "reported, whether or not it agrees with the paper.", "",
             "## Headline claims", "",
             "| claim | paper (SPEC §13) | measured |", "|---|---|---|"]
    for c in claims:
        lines.append(f"| {c.name} | {c.paper} | {c.measured} |")
    lines += ["", fig7_tables(records, overhead_cfg=overhead_cfg, actor_presets=actor_presets)]
    if figures:
        lines += ["", "## Figures", ""]
        for caption, path in figures.items():
            lines.append(f"![{caption}]({path})")
            lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def _count_algos(records: Sequence[RunRecord]) -> list[tuple[str, int]]:
    counts: dict[str, int] = {}
    for r in records:
        counts[r.algo] = counts.get(r.algo, 0) + 1
    order = list(ALGO_STYLE)
    return sorted(counts.items(), key=lambda kv: order.index(kv[0]) if kv[0] in order else 99)


def write_results_markdown(records: Sequence[RunRecord], path: str | Path, **kwargs: Any) -> Path:
    """Write :func:`results_markdown` to ``path`` (e.g. ``docs/results.md``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(results_markdown(records, **kwargs))
    return path


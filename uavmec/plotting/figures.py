"""The figures and tables of SPEC §13, drawn from run records.

Each ``figN_*`` function takes a list of :class:`~uavmec.analysis.results.RunRecord`
and an output stem (path without suffix) and writes ``<stem>.png`` and
``<stem>.pdf``; it returns both paths. Curves are means over seeds with light
95 % confidence bands (no band where a point has one seed). Reference curves —
``random``, ``greedy``, ``static``, the lower bound — are drawn when records for
them exist.

One style per policy across every figure (:data:`POLICY_STYLE`: colour and
marker; the lower bound is black without markers); where a figure has several
settings per policy (F, the access scheme, UAV compute or relay-only) the line
style tells them apart, solid for the default scenario's value. Each figure has
one legend, outside the axes (right), so that no curve is hidden.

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
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from uavmec.analysis.overhead import overhead_markdown
from uavmec.analysis.results import (POLICIES, Curve, RunRecord, aggregate_curves, env_diff,
                                     filter_records, reward_curves)
from uavmec.analysis.stats import group_by, mean_ci, sort_key
from uavmec.env.config import EnvConfig

__all__ = [
    "fig1_rewards",
    "fig2_trajectories",
    "fig3_aoi_vs_devices",
    "fig4_uav_compute",
    "fig5_aoi_vs_hop2",
    "fig6_bs_aoi_vs_hop2_algos",
    "fig8_policies_vs_devices",
    "fig7_tables",
    "results_table_markdown",
    "reference_setting",
    "results_markdown",
    "write_results_markdown",
    "POLICY_STYLE",
    "BOUND_STYLE",
    "ALGO_STYLE",
    "style_of",
]

Paths = tuple[Path, Path]

POLICY_STYLE: dict[str, dict[str, Any]] = {
    # learned: saturated colours, filled markers; heuristics: muted colours
    "frl": {"color": "#1f77b4", "marker": "o", "label": "FRL"},
    "frl+prior": {"color": "#17becf", "marker": "D", "label": "FRL + greedy prior"},
    "maddpg": {"color": "#d62728", "marker": "s", "label": "MADDPG"},
    "maddpg+prior": {"color": "#e377c2", "marker": "P", "label": "MADDPG + greedy prior"},
    "greedy": {"color": "#2ca02c", "marker": "^", "label": "greedy"},
    "static": {"color": "#9467bd", "marker": "v", "label": "static"},
    "greedy_obs": {"color": "#bcbd22", "marker": "<", "label": "greedy (observation-only)"},
    "random": {"color": "#7f7f7f", "marker": "x", "label": "random"},
    # BenchMARL's algorithms (fig. 12): earth tones, open markers
    "bm_mappo": {"color": "#8c564b", "marker": "o", "label": "MAPPO (BenchMARL)"},
    "bm_ippo": {"color": "#c49c94", "marker": "s", "label": "IPPO (BenchMARL)"},
    "bm_maddpg": {"color": "#ff7f0e", "marker": "^", "label": "MADDPG (BenchMARL)"},
    "bm_masac": {"color": "#ffbb78", "marker": "v", "label": "MASAC (BenchMARL)"},
}
"""The one colour and marker of each policy (:func:`~uavmec.analysis.results.policy_of`),
used by every figure."""
BOUND_STYLE: dict[str, Any] = {"color": "k", "marker": None, "label": "lower bound"}
ALGO_STYLE = POLICY_STYLE  # the name before policies (algo + prior) had their own styles
LEARNED = ("frl", "frl+prior", "maddpg", "maddpg+prior")
LINESTYLES = ("-", "--", "-.", ":")
BAND_ALPHA = 0.12
TIER = {"aoi_uav": "mean AoI at the UAVs (slots)", "aoi_bs": "mean AoI at the BS (slots)"}
XLABEL = {"env.num_devices": "number of devices K",
          "env.hop1_subcarriers": "hop-1 subcarriers F (20 MHz each)",
          "env.hop2_subcarriers": "hop-2 subcarriers L (20 MHz each)"}
_DEFAULT_ENV = EnvConfig().to_dict()


def style_of(policy: str) -> dict[str, Any]:
    """Colour, marker and label of ``policy`` (a grey fallback for an unknown name); a
    policy on another learning track (``frl[paper]``) has its policy's colour and marker
    (and a dashed line, :func:`_draw_policy`)."""
    if policy not in POLICY_STYLE and "[" in policy:
        base, _, track = policy.partition("[")
        if base in POLICY_STYLE:
            st = dict(POLICY_STYLE[base])
            return {**st, "label": f"{st['label']} (learning={track.rstrip(']')})"}
    return POLICY_STYLE.get(policy, {"color": "0.4", "marker": ".", "label": policy})


# ----------------------------------------------------------------------------- helpers
def _figure(ncols: int, *, width: float = 4.6, height: float = 3.6,
            legend_width: float = 2.2) -> tuple[Figure, list]:
    fig = Figure(figsize=(width * ncols + legend_width, height), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, ncols, squeeze=False)[0]
    return fig, list(axes)


def _save(fig: Figure, out_stem: str | Path) -> Paths:
    _legend(fig)
    stem = Path(out_stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    png, pdf = Path(f"{stem}.png"), Path(f"{stem}.pdf")
    fig.savefig(png, dpi=150)
    fig.savefig(pdf)
    return png, pdf


def _legend(fig: Figure) -> None:
    """One legend for the whole figure, outside the axes on the right (duplicates merged)."""
    seen: dict[str, Any] = {}
    for ax in fig.axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if not lab.startswith("_"):
                seen.setdefault(lab, h)
    if seen:
        fig.legend(list(seen.values()), list(seen), loc="outside right upper", fontsize=7,
                   frameon=False)


def _no_data(ax, what: str) -> None:
    warnings.warn(f"no records for {what}", stacklevel=3)
    ax.text(0.5, 0.5, f"no records\n{what}", ha="center", va="center", transform=ax.transAxes,
            color="0.4")


def _draw(ax, curve: Curve, *, color: Any, linestyle: Any = "-", marker: Any = None,
          label: str | None = None, linewidth: float = 1.6, alpha: float = BAND_ALPHA) -> None:
    """Mean line and, where the half-width is finite, a light CI band under the lines."""
    ax.plot(curve.x, curve.mean, color=color, linestyle=linestyle, marker=marker,
            markersize=4.5, linewidth=linewidth, label=label, zorder=3)
    lo = [m - h if math.isfinite(h) else m for m, h in zip(curve.mean, curve.half_width)]
    hi = [m + h if math.isfinite(h) else m for m, h in zip(curve.mean, curve.half_width)]
    if any(math.isfinite(h) and h > 0 for h in curve.half_width):
        ax.fill_between(curve.x, lo, hi, color=color, alpha=alpha, linewidth=0, zorder=1)


def _draw_policy(ax, curve: Curve, policy: str, *, linestyle: Any = "-",
                 label: str | None = None) -> None:
    st = style_of(policy)
    if "[" in policy and linestyle == "-":
        linestyle = "--"  # another learning track than the profile's
    _draw(ax, curve, color=st["color"], marker=st["marker"], linestyle=linestyle,
          label=label or st["label"], linewidth=1.8 if policy in LEARNED else 1.2)


def _draw_bound(ax, curve: Curve, *, linestyle: Any = (0, (1, 1)), label: str | None = None) -> None:
    _draw(ax, curve, color=BOUND_STYLE["color"], linestyle=linestyle, linewidth=1.0,
          label=label or BOUND_STYLE["label"])


def _series_linestyles(key: str, values: Sequence[Any]) -> dict[Any, Any]:
    """Solid for the default scenario's value of ``key``, then dashed, dash-dot, dotted."""
    name = key.split(".", 1)[1] if key.startswith("env.") else key
    default = _DEFAULT_ENV.get(name)
    rest = iter(LINESTYLES[1:] * 4)
    return {v: "-" if v == default else next(rest) for v in values}


def _bound_curves(records: Sequence[RunRecord], *, x: str,
                  curve: Sequence[str]) -> dict[tuple, Curve]:
    return aggregate_curves(records, x=x, y="lower_bound_bs", curve=curve)


def _fit_to_curves(ax, margin: float = 0.15) -> None:
    """Y limits from the curves (mean lines), not the bands: a wide band (two seeds give
    t = 12.7) is cut at the axes instead of squeezing every curve into a flat strip;
    never below 0 when every curve is ≥ 0 (an AoI)."""
    ys = [float(y) for line in ax.lines for y in line.get_ydata() if math.isfinite(float(y))]
    if not ys:
        return
    lo, hi = min(ys), max(ys)
    pad = margin * (hi - lo) if hi > lo else max(abs(hi) * 0.1, 1.0)
    bottom = lo - pad
    if lo >= 0:
        bottom = max(bottom, 0.0)
    ax.set_ylim(bottom, hi + pad)


def _finish(ax, *, xlabel: str, ylabel: str, title: str | None = None,
            integer_x: bool = True, fit: bool = True) -> None:
    if fit:
        _fit_to_curves(ax)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if integer_x:
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)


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
                 policies: Sequence[str], series_label: Callable[[Any], str],
                 bound: bool) -> bool:
    """Curves keyed by (policy, series value): colour and marker by policy, line style by
    series value; the bound per series value in black."""
    _check_pooling(filter_records(records, {"policy": set(policies)}), keys=("policy", series, x),
                   what=f"{y} vs {x}")
    curves = aggregate_curves(records, x=x, y=y, curve=("policy", series),
                              where={"policy": set(policies)})
    values = sorted({k[1] for k in curves}, key=sort_key)
    ls = _series_linestyles(series, values)
    order = {p: i for i, p in enumerate(POLICIES)}
    for (pol, sval), c in sorted(curves.items(), key=lambda kv: (order.get(kv[0][0], 99),
                                                                 sort_key(kv[0][1]))):
        _draw_policy(ax, c, pol, linestyle=ls[sval],
                     label=f"{style_of(pol)['label']}, {series_label(sval)}")
    if bound:
        for (sval,), c in _bound_curves(records, x=x, curve=(series,)).items():
            if sval in values:
                _draw_bound(ax, c, linestyle=ls[sval], label=f"bound, {series_label(sval)}")
    return bool(curves)


# ----------------------------------------------------------------------------- figures
def fig1_rewards(records: Sequence[RunRecord], out_stem: str | Path, *,
                 algos: Sequence[str] = ("frl", "maddpg"),
                 references: Sequence[str] = ("random", "greedy"),
                 where: Mapping[str, Any] | None = None, smooth: int = 1) -> Paths:
    """Fig. 1: return per training episode, FRL vs MADDPG; (a) UAV agents (mean), (b) BS.

    ``algos`` and ``references`` are policy names. Reference policies (no training)
    are horizontal dashed lines at their mean evaluation return (``eval_rewards``)
    with a light band. ``smooth`` > 1 applies a trailing moving average of that many
    episodes to the mean and the band.
    """
    recs = _select(records, where)
    _check_pooling([r for r in recs if r.policy in algos and r.train_rewards], keys=("policy",),
                   what="training return")
    fig, axes = _figure(2)
    for ax, group, title in zip(axes, ("uav", "bs"), ("(a) UAV agents (mean)", "(b) BS agent")):
        curves = reward_curves(recs, group=group, curve=("policy",), where={"policy": set(algos)})
        for (pol,), c in curves.items():
            if smooth > 1:
                c = _smooth(c, smooth)
            _draw_policy(ax, c, pol)
        for pol in references:
            vals = [r.get(f"eval_rewards.{group}") for r in recs if r.policy == pol]
            vals = [v for v in vals if v is not None]
            if not vals:
                continue
            ci = mean_ci(vals)
            st = style_of(pol)
            ax.axhline(ci.mean, color=st["color"], linestyle="--", linewidth=1.0,
                       label=f"{st['label']} (evaluation)", zorder=2)
            if math.isfinite(ci.half_width):
                ax.axhspan(ci.low, ci.high, color=st["color"], alpha=BAND_ALPHA, linewidth=0,
                           zorder=1)
        if not curves:
            _no_data(ax, f"train_rewards[{group!r}] of {', '.join(algos)}")
        _finish(ax, xlabel="training episode (100 slots)",
                ylabel="return per episode (sum of slot rewards)", title=title)
    return _save(fig, out_stem)


def _smooth(c: Curve, window: int) -> Curve:
    def avg(xs: Sequence[float]) -> tuple[float, ...]:
        out = []
        for i in range(len(xs)):
            seg = [v for v in xs[max(0, i - window + 1): i + 1] if math.isfinite(v)]
            out.append(sum(seg) / len(seg) if seg else math.nan)
        return tuple(out)

    return Curve(c.x, avg(c.mean), avg(c.half_width), c.n)


UAV_COLORS = ("#8c510a", "#01665e", "#762a83", "#b35806", "#1b7837", "#c51b7d", "#4d4d4d",
              "#2166ac", "#b2182b", "#5aae61")
"""Colours of the UAVs in fig. 2 (dark, apart from the policy colours)."""


def fig2_trajectories(records: Sequence[RunRecord], out_stem: str | Path, *,
                      num_devices: Sequence[int] = (9, 18),
                      algos: Sequence[str] = ("frl", "maddpg", "greedy", "static", "random"),
                      where: Mapping[str, Any] | None = None) -> Paths:
    """Fig. 2: UAV trajectories for K = 9 and K = 18 devices (one panel each).

    Per K the first record with a trajectory is drawn, preferring the policies
    ``algos`` in order and then the lowest seed: devices (×), the BS (▲), each UAV's
    path from its start (○) to its end (□), and the coverage circle (radius r_max)
    around each final position.
    """
    recs = [r for r in _select(records, where) if r.trajectory is not None]
    fig, axes = _figure(len(num_devices), width=4.2, height=4.2, legend_width=1.4)
    for ax, k in zip(axes, num_devices):
        cands = [r for r in recs if r.get("env.num_devices") == k and r.policy in algos]
        cands.sort(key=lambda r: (list(algos).index(r.policy), r.seed))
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
            color = UAV_COLORS[j % len(UAV_COLORS)]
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
        _finish(ax, xlabel="x (m)", ylabel="y (m)", integer_x=False, fit=False,
                title=f"K = {k} ({style_of(r.policy)['label']}, seed {r.seed}, {len(path)} steps)")
    handles = [Line2D([], [], marker="o", color="0.3", linestyle="", label="start"),
               Line2D([], [], marker="s", color="0.3", linestyle="", label="end"),
               Line2D([], [], color="0.3", linestyle="--", linewidth=0.7,
                      label="coverage (r_max)")]
    for h in handles:  # empty lines: legend entries of the figure legend only
        axes[0].add_line(h)
    return _save(fig, out_stem)


def fig3_aoi_vs_devices(records: Sequence[RunRecord], out_stem: str | Path, *,
                        algo: str = "frl", references: Sequence[str] = ("random", "greedy"),
                        where: Mapping[str, Any] | None = None) -> Paths:
    """Fig. 3: mean AoI at the UAVs (a) and at the BS (b) vs K, one line style per F.

    ``algo`` and ``references`` (policy names) in their own colours; F = 4 (the
    default) solid, other F dashed; the lower bound per F (black) in panel (b).
    """
    recs = _select(records, where)
    fig, axes = _figure(2)
    for ax, y, title in zip(axes, ("aoi_uav", "aoi_bs"), ("(a) UAV tier", "(b) BS tier")):
        ok = _series_plot(ax, recs, x="env.num_devices", y=y, series="env.hop1_subcarriers",
                          policies=(algo, *references), series_label=lambda v: f"F = {v}",
                          bound=(y == "aoi_bs"))
        if not ok:
            _no_data(ax, f"{algo} vs K")
        _finish(ax, xlabel=XLABEL["env.num_devices"], ylabel=TIER[y], title=title)
    return _save(fig, out_stem)


def _mode(compute: Any) -> str:
    return "UAV compute" if compute else "relay-only"


def fig4_uav_compute(records: Sequence[RunRecord], out_stem: str | Path, *,
                     algos: Sequence[str] = ("frl", "maddpg"),
                     references: Sequence[str] = ("greedy",),
                     where: Mapping[str, Any] | None = None) -> Paths:
    """Fig. 4: AoI vs K with UAV compute (solid) and relay-only (dashed), per policy.

    Panels: (a) UAV tier, (b) BS tier with the lower bound of each mode.
    """
    recs = _select(records, where)
    fig, axes = _figure(2)
    for ax, y, title in zip(axes, ("aoi_uav", "aoi_bs"), ("(a) UAV tier", "(b) BS tier")):
        ok = _series_plot(ax, recs, x="env.num_devices", y=y, series="env.uav_compute",
                          policies=(*algos, *references), series_label=_mode,
                          bound=(y == "aoi_bs"))
        if not ok:
            _no_data(ax, "AoI vs K with and without UAV compute")
        _finish(ax, xlabel=XLABEL["env.num_devices"], ylabel=TIER[y], title=title)
    return _save(fig, out_stem)


def _access(n: Any) -> str:
    return "OFDMA" if n == 1 else f"PD-NOMA ({n} users)"


def fig5_aoi_vs_hop2(records: Sequence[RunRecord], out_stem: str | Path, *,
                     algo: str = "frl", references: Sequence[str] = ("greedy",),
                     where: Mapping[str, Any] | None = None) -> Paths:
    """Fig. 5: AoI vs L, PD-NOMA (noma_users = 2, solid) vs OFDMA (noma_users = 1, dashed).

    Panels: (a) UAV tier, (b) BS tier (with the lower bound per access scheme).
    """
    recs = _select(records, where)
    fig, axes = _figure(2)
    for ax, y, title in zip(axes, ("aoi_uav", "aoi_bs"), ("(a) UAV tier", "(b) BS tier")):
        ok = _series_plot(ax, recs, x="env.hop2_subcarriers", y=y, series="env.noma_users",
                          policies=(algo, *references), series_label=_access,
                          bound=(y == "aoi_bs"))
        if not ok:
            _no_data(ax, f"{algo} vs L")
        _finish(ax, xlabel=XLABEL["env.hop2_subcarriers"], ylabel=TIER[y], title=title)
    return _save(fig, out_stem)


def _policy_curves(ax, records: Sequence[RunRecord], *, x: str, policies: Sequence[str],
                   what: str) -> bool:
    """BS AoI vs ``x``, one curve per policy (solid), and the lower bound (black, dotted)."""
    sel = filter_records(records, {"policy": set(policies)})
    _check_pooling(sel, keys=("policy", x), what=what)
    curves = aggregate_curves(sel, x=x, y="aoi_bs", curve=("policy",))
    order = {p: i for i, p in enumerate(POLICIES)}
    for (pol,), c in sorted(curves.items(), key=lambda kv: order.get(kv[0][0], 99)):
        _draw_policy(ax, c, pol)
    for _, c in _bound_curves(sel, x=x, curve=()).items():
        _draw_bound(ax, c)
    return bool(curves)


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
        if not _policy_curves(ax, sub, x="env.hop2_subcarriers", policies=(*algos, *references),
                              what=f"fig. 6 ({_access(n)})"):
            _no_data(ax, f"BS AoI vs L with noma_users = {n}")
        _finish(ax, xlabel=XLABEL["env.hop2_subcarriers"], ylabel=TIER["aoi_bs"],
                title=f"({chr(ord('a') + i)}) {_access(n)}")
    return _save(fig, out_stem)


def fig8_policies_vs_devices(records: Sequence[RunRecord], out_stem: str | Path, *,
                             policies: Sequence[str] = ("frl", "frl+prior", "maddpg",
                                                        "maddpg+prior", "greedy", "static",
                                                        "random", "bm_mappo", "bm_ippo",
                                                        "bm_maddpg", "bm_masac"),
                             where: Mapping[str, Any] | None = None) -> Paths:
    """Fig. 8 (not in the paper): BS AoI vs K for every policy (BenchMARL's at the profile's
    frames) and the lower bound, one axis."""
    recs = _select(records, where)
    fig, axes = _figure(1, width=5.4, height=4.0)
    if not _policy_curves(axes[0], recs, x="env.num_devices", policies=policies,
                          what="fig. 8"):
        _no_data(axes[0], "BS AoI vs K")
    _finish(axes[0], xlabel=XLABEL["env.num_devices"], ylabel=TIER["aoi_bs"],
            title="BS AoI vs K, every policy")
    return _save(fig, out_stem)


def _ablation_values(records: Sequence[RunRecord], base: str
                     ) -> dict[str, dict[int, float]]:
    """BS AoI by seed of ``base`` (the full method) and of each ``base/<ablation>``."""
    out: dict[str, dict[int, float]] = {}
    for r in records:
        p = r.policy
        if p == base or p.startswith(f"{base}/"):
            out.setdefault(p, {})[r.seed] = r.aoi_bs
    return dict(sorted(out.items(), key=lambda kv: (kv[0] != base, kv[0])))


def fig10_frl_ablation(records: Sequence[RunRecord], out_stem: str | Path, *, base: str = "frl",
                       references: Sequence[str] = ("greedy",),
                       where: Mapping[str, Any] | None = None) -> Paths:
    """Fig. 10 (not in the paper): BS AoI of FRL and of each ablation of one of its parts
    (``frl/<ablation>``, conf/ablation/), mean ± 95 % CI over seeds, with the reference
    policies on the same seeds as vertical lines (random's, ≈ 2× greedy's, would hide the
    differences: it is in the table)."""
    recs = _select(records, where)
    fig, axes = _figure(1, width=5.6, height=3.6)
    ax = axes[0]
    values = _ablation_values(recs, base)
    if not values:
        _no_data(ax, "FRL and its ablations")
    names = list(values)
    color = style_of(base)["color"]
    for i, name in enumerate(names):  # a forest plot: the full method on top
        ci = mean_ci(values[name].values())
        err = ci.half_width if math.isfinite(ci.half_width) else 0.0
        ax.errorbar(ci.mean, i, xerr=err, color=color, marker="o" if name == base else "s",
                    markerfacecolor=color if name == base else "white", capsize=3, zorder=3)
    ax.set_yticks(range(len(names)),
                  ["FRL (full)" if n == base else n.split("/", 1)[1].replace("_", " ")
                   for n in names], fontsize=8)
    ax.set_ylim(len(names) - 0.5, -0.5)
    seeds = set().union(*(v.keys() for v in values.values())) if values else set()
    _forest_finish(ax, recs, seeds=seeds, references=references,
                   title="FRL with one part removed")
    return _save(fig, out_stem)


def _forest_finish(ax, recs: Sequence[RunRecord], *, seeds: set[int],
                   references: Sequence[str], title: str) -> None:
    """A forest plot's reference policies (their mean BS AoI on ``seeds``, vertical dashed
    lines), x label, title and grid."""
    for ref in references:
        vals = [r.aoi_bs for r in recs if r.policy == ref and r.seed in seeds]
        if vals:
            st = style_of(ref)
            ax.axvline(math.fsum(vals) / len(vals), color=st["color"], linestyle="--",
                       linewidth=1.2, label=f"{st['label']} (same seeds)", zorder=2)
    ax.set_xlabel(TIER["aoi_bs"])
    ax.set_title(title)
    ax.grid(True, axis="x", alpha=0.3)


BASELINE_ORDER = ("frl", "maddpg", "bm_mappo", "bm_ippo", "bm_maddpg", "bm_masac",
                  "bm_mappo[5x]", "bm_ippo[5x]", "bm_maddpg[5x]", "bm_masac[5x]")
"""Fig. 12's rows, top to bottom: the project's learners, then BenchMARL's at the profile's
frames and at 5× them."""


def fig12_baselines(records: Sequence[RunRecord], out_stem: str | Path, *,
                    policies: Sequence[str] = BASELINE_ORDER,
                    references: Sequence[str] = ("greedy", "random"),
                    where: Mapping[str, Any] | None = None) -> Paths:
    """Fig. 12 (not in the paper): BS AoI of the project's FRL and MADDPG and of BenchMARL's
    stock algorithms (``bm_*``, ``[5x]`` at five times the frames), mean ± 95 % CI over seeds,
    with the reference policies on the same seeds as vertical lines."""
    recs = _select(records, where)
    fig, axes = _figure(1, width=5.8, height=3.8)
    ax = axes[0]
    names = [p for p in policies if any(r.policy == p for r in recs)]
    if not names:
        _no_data(ax, "the learners and BenchMARL's baselines")
    for i, name in enumerate(names):
        base = name.split("[", 1)[0]
        st = style_of(base)
        ci = mean_ci([r.aoi_bs for r in recs if r.policy == name])
        err = ci.half_width if math.isfinite(ci.half_width) else 0.0
        five = name.endswith("[5x]")
        ax.errorbar(ci.mean, i, xerr=err, color=st["color"], marker=st["marker"],
                    markerfacecolor=st["color"] if five or not base.startswith("bm_") else "white",
                    capsize=3, zorder=3)
    ax.set_yticks(range(len(names)),
                  [style_of(n.split("[", 1)[0])["label"] + (" 5× frames" if n.endswith("[5x]")
                                                           else "") for n in names], fontsize=8)
    ax.set_ylim(len(names) - 0.5, -0.5)
    _forest_finish(ax, recs, seeds={r.seed for r in recs if r.policy in names},
                   references=references,
                   title="The learners and BenchMARL's algorithms, default scenario")
    return _save(fig, out_stem)


def ablation_table_markdown(records: Sequence[RunRecord], *, base: str = "frl",
                            reference: str = "greedy") -> str:
    """Markdown table of fig. 10: per variant, seeds, BS AoI (mean ± 95 % CI), BS AoI over
    ``reference``'s on the same seeds, and the full method's paired improvement over the
    variant (1 − full/variant per seed: > 0 where the removed part helps) with its CI."""
    values = _ablation_values(records, base)
    refs = {r.seed: r.aoi_bs for r in records if r.policy == reference}
    lines = [f"| FRL variant | seeds | AoI BS (slots) | BS / {reference} | full FRL vs variant "
             "(1 − full/variant) | 95 % CI | the part |",
             "|---|---:|---:|---:|---:|---|---|"]
    full = values.get(base, {})
    for name, by_seed in values.items():
        ci = mean_ci(by_seed.values())
        common = sorted(set(by_seed) & set(refs))
        ratio = mean_ci([by_seed[s] / refs[s] for s in common]) if common else None
        cells = ["FRL (full)" if name == base else name.split("/", 1)[1],
                 str(ci.n), _fmt(ci.mean, ci.half_width),
                 _fmt(ratio.mean, ratio.half_width) if ratio else "–"]
        paired = sorted(set(by_seed) & set(full))
        if name == base or len(paired) < 2:
            cells += ["–", "–", "–"]
        else:
            from uavmec.analysis.stats import compare

            e = compare([full[s] for s in paired], [by_seed[s] for s in paired], paired=True)
            word = ("helps" if e.low > 0 else "hurts" if e.high < 0 else "inconclusive")
            cells += [f"{100 * e.effect:+.1f} %", f"[{100 * e.low:+.1f}, {100 * e.high:+.1f}] %",
                      f"**{word}**"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- tables
def _fmt(ci_mean: float, hw: float) -> str:
    return f"{ci_mean:.2f} ± {hw:.2f}" if math.isfinite(hw) else f"{ci_mean:.2f} ± n/a"


def _policy_column(by: Sequence[str]) -> int | None:
    """Index of the policy (or algo) key in a table's group keys ``by``, if any."""
    return next((i for i, k in enumerate(by) if k in ("policy", "algo")), None)


def _ratio_cells(recs: Sequence[RunRecord], by: Sequence[str], key: tuple,
                 references: Sequence[str]) -> list[str]:
    """Per reference policy, the mean ± CI over seeds of BS AoI / the reference's BS AoI of
    the same seed and group (the policy column of ``by`` replaced by the reference)."""
    pcol = _policy_column(by)
    cells = []
    for ref in references:
        if pcol is None:
            cells.append("–")
            continue
        rkey = key[:pcol] + (ref,) + key[pcol + 1:]
        mine = {r.seed: r.aoi_bs for r in recs if tuple(r.get(k) for k in by) == key}
        theirs = {r.seed: r.aoi_bs for r in recs
                  if tuple(r.get(k) if i != pcol else r.policy for i, k in enumerate(by)) == rkey}
        seeds = sorted(set(mine) & set(theirs))
        if not seeds:
            cells.append("–")
            continue
        ci = mean_ci([mine[s] / theirs[s] for s in seeds])
        cells.append(_fmt(ci.mean, ci.half_width))
    return cells


def results_table_markdown(records: Sequence[RunRecord], *, by: Sequence[str] = ("policy",),
                           where: Mapping[str, Any] | None = None,
                           references: Sequence[str] = ("random", "greedy"),
                           uav: bool = True, policies: Sequence[str] | None = None) -> str:
    """Markdown table: per group of ``by``, seeds (a line above the table where every row
    has the same count), AoI at UAVs (``uav``) and BS (mean ± 95 % CI),
    the lower bound (:mod:`uavmec.analysis.bound`), and BS AoI / each reference policy's on
    the same seeds (mean ± CI of the per-seed ratios). ``policies``: only their rows (the
    references' records still give the ratios)."""
    recs = _select(records, where)
    uavs = {g.key: g.ci for g in group_by(recs, by=by, value="aoi_uav")}
    bs = {g.key: g.ci for g in group_by(recs, by=by, value="aoi_bs")}
    pcol = _policy_column(by)
    if policies and pcol is not None:
        bs = {k: v for k, v in bs.items() if k[pcol] in set(policies)}
    lbs = {g.key: g.ci for g in group_by(recs, by=by, value="lower_bound_bs")}
    counts = {ci.n for ci in bs.values()}
    bounds = {f"{lbs[k].mean:.2f}" if k in lbs else "–" for k in bs}
    # what every row shares (its seed count, its lower bound) is said once, above the table
    one_n, one_lb = len(counts) == 1, len(bounds) == 1 and "–" not in bounds
    header = [*by, *([] if one_n else ["seeds"]), *(["AoI UAV (slots)"] if uav else []),
              "AoI BS (slots)", *([] if one_lb else ["BS bound"]),
              *(f"BS / {r}" for r in references)]
    shared = ([f"every row over {next(iter(counts))} seeds"] if one_n else []) + (
        [f"lower bound on BS AoI {next(iter(bounds))} slots"] if one_lb else [])
    text = "; ".join(shared)
    lines = ([f"{text[:1].upper()}{text[1:]}.", ""] if shared else []) + [
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(by) + "---:|" * (1 + uav + (not one_n) + (not one_lb)
                                            + len(references))]
    order = {a: i for i, a in enumerate(POLICIES)}

    def row_order(key: tuple) -> tuple:
        return tuple((order.get(v, 99), sort_key(v)) for v in key)

    for key in sorted(bs, key=row_order):
        lb = lbs.get(key)
        cells = [str(v) for v in key] + ([] if one_n else [str(bs[key].n)]) + (
            [_fmt(uavs[key].mean, uavs[key].half_width)] if uav else []) + [
            _fmt(bs[key].mean, bs[key].half_width)]
        if not one_lb:
            cells.append(f"{lb.mean:.2f}" if lb else "–")
        cells += _ratio_cells(recs, by, key, references)
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def reference_setting(records: Sequence[RunRecord]) -> tuple[list[RunRecord], dict[str, Any]]:
    """The records of one setting for the results table, and its non-default env keys.

    The default configuration if any record has it; otherwise the setting with the
    most policies (then the most records, then the first in sort order).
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
                     key=lambda rs: (len({r.policy for r in rs}), len(rs)))
    return chosen, env_diff(chosen[0].config)


def fig7_tables(records: Sequence[RunRecord], *,
                overhead_cfg: EnvConfig | None = None,
                actor_presets: Mapping[str, Sequence[int]] | None = None) -> str:
    """Fig. 7 as markdown: the results table at the reference setting and the overhead table."""
    recs, diff = reference_setting(records)
    # FRL's ablations (``frl/<part>``) have their own table (fig. 10), not a row here
    ablated = sorted({r.policy for r in recs if "/" in r.policy})
    recs = [r for r in recs if "/" not in r.policy]
    setting = ", ".join(f"{k} = {v}" for k, v in diff.items()) or "default configuration"
    cfg = overhead_cfg or (recs[0].config if recs else EnvConfig())
    presets = actor_presets or {"paper": (2048, 1024, 512)}
    parts = [
        f"### Results ({setting})",
        "",
        "Every policy side by side: mean over seeds ± 95 % Student-t half-width; AoI in "
        "slots (1 ms); the ratios to `random` and `greedy` are per seed (same evaluation "
        "episodes), then averaged." + (" FRL's ablations: fig. 10's table." if ablated else ""),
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
    """A ``docs/results.md``-style page: the paper's claims with measured effects, CIs
    and verdicts (:mod:`uavmec.analysis.claims`), the results and overhead tables, and
    links to figures (caption → relative path). ``algos`` is kept for callers of the
    earlier signature; the claims cover every policy that has records."""
    from uavmec.analysis.claims import all_claims, claims_markdown

    del algos
    lines = [f"# {title}", "",
             f"Measured on {len(records)} run records of {len(_count_policies(records))} "
             "policies. "
             "Each claim row compares side a with side b on BS AoI: effect 1 − AoI_a / AoI_b "
             "(+10 % = a is 10 % lower), 95 % confidence interval over seeds — paired by "
             "seed on the same episodes (mean of per-seed ratios, paired t-test), Welch where "
             "the episodes differ (other K). Verdict: **agrees** or **disagrees** with the "
             "paper when the interval excludes 0, **inconclusive** when it straddles 0, none "
             "from one seed; reported whether or not it agrees.", "",
             "## Claims", "",
             claims_markdown(all_claims(records)).rstrip(), "",
             "## Tables", "",
             fig7_tables(records, overhead_cfg=overhead_cfg, actor_presets=actor_presets)]
    from uavmec.analysis.scenarios import scenario_table_markdown

    sweep = scenario_table_markdown(records)
    if sweep:
        lines += ["", "### Every sweep point: each learner over greedy (and random)", "",
                  "Per sweep point and seed group (tuning seeds, where the options were "
                  "chosen; fresh seeds): greedy's BS AoI (slots), then each learner's BS AoI "
                  "over greedy's on the same episodes, mean ± 95 % CI of the per-seed ratios, "
                  "and in brackets over random's; ⚠ above 0.9× random (the learner failed).",
                  "", sweep]
    if figures:
        lines += ["", "## Figures", ""]
        for caption, path in figures.items():
            lines.append(f"![{caption}]({path})")
            lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def _count_policies(records: Sequence[RunRecord]) -> list[tuple[str, int]]:
    counts: dict[str, int] = {}
    for r in records:
        counts[r.policy] = counts.get(r.policy, 0) + 1
    order = list(POLICIES)
    return sorted(counts.items(), key=lambda kv: order.index(kv[0]) if kv[0] in order else 99)


def write_results_markdown(records: Sequence[RunRecord], path: str | Path, **kwargs: Any) -> Path:
    """Write :func:`results_markdown` to ``path`` (e.g. ``docs/results.md``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(results_markdown(records, **kwargs))
    return path

"""A figure of one's own: BS AoI against the UAVs' largest move per slot, from the records.

The experiment (``docs/examples/conf/experiment/speed_vs_aoi.yaml``) and this figure live
outside the framework: the sweep finds the YAML through ``hydra.searchpath``, and
:func:`register` adds a :class:`~uavmec.sweeps.figures.FigureSpec` to the framework's
``FIGURES`` from here, so ``write_figure`` and ``aggregate`` draw it like the paper's figures.
From the repository root::

    python -m uavmec.sweep -m +experiment=speed_vs_aoi \\
        'hydra.searchpath=[file://docs/examples/conf]'      # 36 heuristic runs -> results/
    python docs/examples/speed_figure.py                    # -> figures/speed_vs_aoi.png, .pdf

See docs/guides/add-a-figure.md.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Sequence

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from uavmec.analysis.results import Curve, RunRecord, aggregate_curves
from uavmec.sweeps import figures as XF
from uavmec.sweeps.runs import Job, expand
from uavmec.plotting.figures import BOUND_STYLE, style_of

EXPERIMENT = "speed_vs_aoi"
CAPTION = "BS AoI vs the UAVs' largest move per slot D, fixed policies"
EXAMPLE_CONF = Path(__file__).resolve().parent / "conf"
SEARCHPATH = f"hydra.searchpath=[file://{EXAMPLE_CONF}]"
X = "env.max_step_m"


def jobs(overrides: Sequence[str] = ()) -> list[Job]:
    """The jobs ``python -m uavmec.sweep -m +experiment=speed_vs_aoi <overrides>`` runs.

    ``exact=True``: the faster expansion reuses one composition per group choice and drops
    the ``hydra.searchpath`` override there; composing each job keeps it.
    """
    return expand([f"+experiment={EXPERIMENT}", SEARCHPATH, *overrides], exact=True)


def curves(records: Sequence[RunRecord]) -> dict[str, Curve]:
    """BS AoI per policy against D: mean over seeds and its 95 % half-width at each D."""
    return {key[0]: c for key, c in
            aggregate_curves(records, x=X, y="aoi_bs", curve=("policy",)).items()}


def figure(records: Sequence[RunRecord]) -> Figure:
    """One axis: a line per policy (the project's colours), the lower bound in black."""
    fig = Figure(figsize=(5.4, 3.8), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for policy, c in curves(records).items():
        st = style_of(policy)
        ax.plot(c.x, c.mean, color=st["color"], marker=st["marker"], label=st["label"])
        lo = [m - h for m, h in zip(c.mean, c.half_width)]
        hi = [m + h for m, h in zip(c.mean, c.half_width)]
        ax.fill_between(c.x, lo, hi, color=st["color"], alpha=0.15, linewidth=0)
    bound = aggregate_curves(records, x=X, y="lower_bound_bs", curve=())
    for c in bound.values():
        ax.plot(c.x, c.mean, color=BOUND_STYLE["color"], linestyle=":",
                label=BOUND_STYLE["label"])
    ax.set_xscale("log", base=2)
    xs = sorted({x for c in curves(records).values() for x in c.x})
    ax.set_xticks(xs, [f"{x:g}" for x in xs])
    ax.minorticks_off()
    ax.set_xlabel("largest UAV move per slot D (m)")
    ax.set_ylabel("mean AoI at the BS (slots)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def draw(records: Sequence[RunRecord], out_stem: str | Path) -> tuple[Path, Path]:
    """The ``FigureSpec.draw`` contract: write ``<out_stem>.png`` and ``.pdf``, return both."""
    stem = Path(out_stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    png, pdf = Path(f"{stem}.png"), Path(f"{stem}.pdf")
    fig = figure(records)
    fig.savefig(png, dpi=150)
    fig.savefig(pdf)
    return png, pdf


def register() -> XF.FigureSpec:
    """Add this figure to the framework's ``FIGURES`` (for this process)."""
    spec = XF.FigureSpec(EXPERIMENT, CAPTION, draw, table_by=("policy", X))
    XF.FIGURES[EXPERIMENT] = spec
    return spec


def main(argv: Sequence[str] = ()) -> int:
    """Draw the figure from the records the sweep wrote (``results_dir=…`` and
    ``figures_dir=…`` move them; other ``key=value`` are the sweep's own overrides)."""
    opts = {"results_dir": "results", "figures_dir": "figures"}
    overrides = []
    for a in argv:
        k, _, v = a.partition("=")
        (opts.__setitem__(k, v) if k in opts else overrides.append(a))
    register()
    plan = jobs(overrides)
    out = XF.aggregate(label=plan[0].spec.profile_name, results_dir=opts["results_dir"],
                       figures_dir=opts["figures_dir"], docs=None, experiments=[EXPERIMENT],
                       expected={EXPERIMENT: [(j.key, j.spec.label()) for j in plan]})
    n, missing = out["records"][EXPERIMENT], out["missing"][EXPERIMENT]
    where = out["figures"].get(EXPERIMENT, ("not written",))[0]
    print(f"{EXPERIMENT}: {n} records{XF.missing_note(missing)} -> {where}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""Learning curve of one training run: evaluation BS AoI against wall time or updates.

``python -m uavmec.plotting.learning_curves RUN_DIR [--x wall_s|updates]`` reads
``RUN_DIR/metrics.json`` and writes ``RUN_DIR/learning_curve.png``.

The evaluation history is ``metrics["history"]["eval"]`` (the training loop's
``history``) or ``metrics["eval_history"]`` (what ``uavmec.train`` writes): a list
of records with ``aoi_bs`` (slots) and the x key (``wall_s``, ``updates``, or
``frames``/``iteration``). Reference lines are drawn where present:

* random / greedy: ``metrics["random_aoi_bs"]`` or ``metrics["baselines"]["random"]["aoi_bs"]``
  (the same for greedy);
* the SPEC §11 lower bound: ``metrics["bound_aoi_bs"]`` or ``metrics["lower_bound_bs"]``,
  else :func:`~uavmec.analysis.lower_bound.lower_bound_bs_aoi` of ``metrics["env"]``.

Drawn with :class:`matplotlib.figure.Figure` and the Agg canvas (no display, no
pyplot state); files are written atomically.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import sys
import warnings
from pathlib import Path
from typing import Any, Mapping, Sequence

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from uavmec.io import atomic_write_bytes

__all__ = ["plot_learning_curve", "eval_history", "baseline_values", "main", "XLABEL"]

XLABEL: dict[str, str] = {"wall_s": "wall time (s)", "updates": "gradient updates",
                          "frames": "environment frames", "iteration": "training iterations"}
"""x keys accepted by :func:`plot_learning_curve` and their axis labels."""

YLABEL = "mean AoI at the BS (slots)"
_FALLBACK_X = ("frames", "iteration")
_REF_STYLE = {
    "random": {"color": "C7", "linestyle": "--", "label": "random"},
    "greedy": {"color": "C2", "linestyle": "--", "label": "greedy"},
    "bound": {"color": "k", "linestyle": (0, (4, 2)), "label": "lower bound"},
}


class NoEvalHistory(ValueError):
    """``metrics`` holds no evaluation record to plot."""


def eval_history(metrics: Mapping[str, Any]) -> list[Mapping[str, Any]]:
    """The evaluation records of ``metrics`` (``history.eval`` or ``eval_history``), maybe empty."""
    hist = metrics.get("history")
    if isinstance(hist, Mapping) and hist.get("eval"):
        return list(hist["eval"])
    return list(metrics.get("eval_history") or [])


def _finite(value: Any) -> float | None:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def baseline_values(metrics: Mapping[str, Any]) -> dict[str, float]:
    """Reference BS AoI values (slots) present in ``metrics``: ``random``, ``greedy``, ``bound``."""
    out: dict[str, float] = {}
    baselines = metrics.get("baselines") if isinstance(metrics.get("baselines"), Mapping) else {}
    for name in ("random", "greedy"):
        v = _finite(metrics.get(f"{name}_aoi_bs"))
        if v is None and isinstance(baselines.get(name), Mapping):
            v = _finite(baselines[name].get("aoi_bs"))
        if v is not None:
            out[name] = v
    bound = _finite(metrics.get("bound_aoi_bs"))
    if bound is None:
        bound = _finite(metrics.get("lower_bound_bs"))
    if bound is None and isinstance(metrics.get("env"), Mapping):
        from uavmec.analysis.lower_bound import lower_bound_bs_aoi
        from uavmec.env.config import EnvConfig
        try:
            bound = _finite(lower_bound_bs_aoi(EnvConfig.from_dict(metrics["env"])))
        except (TypeError, ValueError, KeyError) as err:
            warnings.warn(f"no lower bound drawn: metrics['env'] is not a valid config ({err})",
                          stacklevel=2)
    if bound is not None:
        out["bound"] = bound
    return out


def _x_key(records: Sequence[Mapping[str, Any]], x: str) -> str:
    if all(x in r for r in records):
        return x
    for alt in _FALLBACK_X:
        if all(alt in r for r in records):
            warnings.warn(f"eval records lack {x!r}; plotting against {alt!r} instead",
                          stacklevel=3)
            return alt
    raise NoEvalHistory(f"eval records lack the x key {x!r} (and {' / '.join(_FALLBACK_X)})")


def _outputs(out_path: str | Path) -> list[tuple[Path, str]]:
    path = Path(out_path)
    suffix = path.suffix.lower()
    if suffix == ".pdf":
        return [(path.with_suffix(".png"), "png"), (path, "pdf")]
    if suffix == ".png":
        return [(path, "png")]
    if suffix == "":
        return [(path.with_suffix(".png"), "png")]
    raise ValueError(f"out_path must end with .png or .pdf, got {str(out_path)!r}")


def plot_learning_curve(metrics: Mapping[str, Any], out_path: str | Path, *,
                        x: str = "wall_s", title: str | None = None) -> list[Path]:
    """Draw evaluation BS AoI (slots) against ``x`` with dashed reference lines.

    Args:
        metrics: a run's metrics (see the module docstring for the keys read).
        out_path: ``….png`` (PNG only) or ``….pdf`` (PDF and a PNG beside it); no
            suffix means ``.png``.
        x: ``"wall_s"`` (wall time, s) or ``"updates"`` (gradient updates); also
            ``"frames"`` or ``"iteration"``. Records that lack it fall back to
            ``frames`` (then ``iteration``) with a warning.
        title: axis title; default from ``metrics["algo"]`` and ``metrics["seed"]``.

    Returns:
        The paths written (PNG first).

    Raises:
        NoEvalHistory: (a ``ValueError``) no evaluation record with ``aoi_bs``.
        ValueError: unknown ``x`` or suffix.
    """
    if x not in XLABEL:
        raise ValueError(f"x must be one of {', '.join(XLABEL)}, got {x!r}")
    outputs = _outputs(out_path)
    records = [r for r in eval_history(metrics) if _finite(r.get("aoi_bs")) is not None]
    if not records:
        raise NoEvalHistory("metrics has no evaluation history (history.eval / eval_history) "
                            "with aoi_bs")
    xk = _x_key(records, x)
    pts = sorted((float(r[xk]), float(r["aoi_bs"])) for r in records)

    fig = Figure(figsize=(6.4, 3.8), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    algo = metrics.get("algo")
    label = str(algo).upper() if algo else "policy"
    ax.plot([p[0] for p in pts], [p[1] for p in pts], color="C0", marker="o", markersize=3,
            linewidth=1.6, label=f"{label} (eval)")
    for name, value in baseline_values(metrics).items():
        style = _REF_STYLE[name]
        ax.axhline(value, color=style["color"], linestyle=style["linestyle"], linewidth=1.2,
                   label=f"{style['label']} ({value:.2f})")
    ax.set_xlabel(XLABEL[xk])
    ax.set_ylabel(YLABEL)
    if title is None and algo:
        title = f"{label}, seed {metrics['seed']}" if "seed" in metrics else label
    if title:
        ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=7)

    written = []
    for path, fmt in outputs:
        buf = io.BytesIO()
        fig.savefig(buf, format=fmt, dpi=150)
        written.append(atomic_write_bytes(path, buf.getvalue()))
    return written


def main(argv: Sequence[str] | None = None) -> int:
    """CLI: ``RUN_DIR [--x wall_s|updates]`` -> ``RUN_DIR/learning_curve.png``; 2 on bad input."""
    parser = argparse.ArgumentParser(
        prog="python -m uavmec.plotting.learning_curves",
        description="Plot evaluation BS AoI of one run from RUN_DIR/metrics.json.")
    parser.add_argument("run_dir", metavar="RUN_DIR", type=Path)
    parser.add_argument("--x", choices=sorted(XLABEL), default="wall_s",
                        help="x axis (default wall_s)")
    args = parser.parse_args(argv)
    path = args.run_dir / "metrics.json"
    if not path.is_file():
        print(f"error: {path} not found (metrics.json is written at the end of training)",
              file=sys.stderr)
        return 2
    try:
        metrics = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        print(f"error: cannot read {path}: {err}", file=sys.stderr)
        return 2
    if not isinstance(metrics, Mapping):
        print(f"error: {path} does not hold a JSON object", file=sys.stderr)
        return 2
    try:
        written = plot_learning_curve(metrics, args.run_dir / "learning_curve.png", x=args.x)
    except NoEvalHistory as err:
        print(f"error: {path}: {err}", file=sys.stderr)
        return 2
    print(f"wrote {written[0]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

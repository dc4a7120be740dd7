"""Sweeps behind the figures: run expansion, the result cache, aggregation into figures.

* :mod:`uavmec.sweeps.runs` — a job's cache key (hash of its resolved config),
  the result store under ``results/``, expanding an experiment into its jobs, running one.
* :mod:`uavmec.sweeps.figures` — every figure and ``docs/results.md`` from the records.

The Hydra entry point is ``python -m uavmec.sweep``; ``experiments/reproduce_figures.py``
runs all of it (``make reproduce-figures``). See docs/experiments.md.
"""

from __future__ import annotations

from uavmec.sweeps.runs import (HEURISTIC_ALGOS, LEARNED_ALGOS, Job, ResultStore, RunSpec,
                                expand, expand_experiment, list_experiments, run_job,
                                spec_from_cfg)

__all__ = ["HEURISTIC_ALGOS", "LEARNED_ALGOS", "Job", "ResultStore", "RunSpec", "expand",
           "expand_experiment", "list_experiments", "run_job", "spec_from_cfg"]

"""Submitting a sweep to SLURM: only the jobs without a finished record, with this code.

Used by the launcher of ``conf/hydra/launcher/slurm.yaml``
(``hydra_plugins/uavmec_slurm_launcher``, Hydra's submitit SLURM launcher plus this):

* :func:`split_cached` composes each job's config the way the job itself will, and
  answers the jobs whose ``records/<key>.json`` already holds a valid record in the
  submitting process (indexed for the asking experiment, exactly as
  :func:`uavmec.sweeps.runs.cached_job`), so re-running a
  finished sweep submits nothing; unfinished trainings are submitted and resume from
  their checkpoint.
* :func:`pin_code_path` puts the repository root first on ``PYTHONPATH``: ``sbatch``
  passes the submitting environment to the jobs (``--export=ALL``, SLURM's default),
  so a job imports the ``uavmec`` of the clone that submitted it, whatever its
  working directory. On a cluster that does not pass the environment, add
  ``export PYTHONPATH=<clone>`` to ``hydra.launcher.setup`` (docs/experiments.md).
"""

from __future__ import annotations

import logging
import os
from typing import Any, Sequence

from omegaconf import DictConfig, open_dict

from uavmec.sweeps.runs import ROOT, cached_job

__all__ = ["split_cached", "pin_code_path"]

log = logging.getLogger(__name__)


def pin_code_path(root: str | os.PathLike = ROOT) -> str:
    """Put ``root`` first on ``os.environ["PYTHONPATH"]`` (idempotent); returns the value."""
    root = str(root)
    parts = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    if not parts or parts[0] != root:
        parts = [root, *(p for p in parts if p != root)]
    os.environ["PYTHONPATH"] = os.pathsep.join(parts)
    return os.environ["PYTHONPATH"]


def split_cached(hydra_context: Any, config: DictConfig,
                 job_overrides: Sequence[Sequence[str]], initial_job_idx: int
                 ) -> tuple[list[tuple[int, list[str]]], dict[int, Any]]:
    """``(to_submit, cached)``: the ``(job number, overrides)`` of the jobs to submit, and
    the :class:`hydra.core.utils.JobReturn` of each cached job by job number.

    A job whose config cannot be composed or is refused is submitted, so that its error
    is reported by the job as in a local sweep.
    """
    from hydra.core.utils import JobReturn, JobStatus

    todo: list[tuple[int, list[str]]] = []
    cached: dict[int, Any] = {}
    for pos, overrides in enumerate(job_overrides):
        idx = initial_job_idx + pos
        overrides = list(overrides)
        try:
            cfg = hydra_context.config_loader.load_sweep_config(config, overrides)
            summary = cached_job(cfg, overrides=overrides)  # indexes it when cached
        except Exception:  # noqa: BLE001 — the job reports it
            todo.append((idx, overrides))
            continue
        if summary is None:
            todo.append((idx, overrides))
            continue
        with open_dict(cfg):
            hydra_cfg = cfg.pop("hydra", None)
        log.info(f"\t#{idx} : cached {summary['key']} ({summary['label']})")
        cached[idx] = JobReturn(overrides=overrides, cfg=cfg, hydra_cfg=hydra_cfg,
                                task_name=str(hydra_cfg.job.name) if hydra_cfg else None,
                                status=JobStatus.COMPLETED, _return_value=summary)
    log.info(f"{len(cached)} of {len(job_overrides)} jobs have a finished record; "
             f"submitting {len(todo)}")
    return todo, cached

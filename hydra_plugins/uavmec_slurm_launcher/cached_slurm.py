"""``CachedSlurmLauncher``: Hydra's submitit SLURM launcher, submitting only unfinished jobs.

Selected by ``hydra/launcher=slurm`` (``conf/hydra/launcher/slurm.yaml``). Differences
from ``hydra_plugins.hydra_submitit_launcher``'s ``SlurmLauncher``, whose parameters it
takes unchanged:

* jobs whose run record exists are answered here, without a SLURM job
  (:func:`uavmec.sweeps.cluster.split_cached`); the others are submitted as one
  array, each keeping its Hydra job number;
* the repository root is put first on ``PYTHONPATH`` before ``sbatch``
  (:func:`uavmec.sweeps.cluster.pin_code_path`), so jobs run this clone's code.

A job killed at its time limit is requeued by submitit (``SlurmLauncher.checkpoint``
resubmits the same call) and resumes from its training checkpoint.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, List, Sequence

try:
    from hydra_plugins.hydra_submitit_launcher.submitit_launcher import SlurmLauncher
except ImportError:  # the `cluster` extra is not installed: no launcher to offer
    SlurmLauncher = None

log = logging.getLogger(__name__)

if SlurmLauncher is not None:
    from hydra.core.singleton import Singleton
    from hydra.core.utils import JobReturn, filter_overrides
    from omegaconf import OmegaConf

    class CachedSlurmLauncher(SlurmLauncher):
        """``SlurmLauncher`` that skips cached jobs and pins the code path (module docstring)."""

        def launch(self, job_overrides: Sequence[Sequence[str]],
                   initial_job_idx: int) -> Sequence[JobReturn]:
            from uavmec.sweeps.cluster import split_cached

            assert self.config is not None and self.hydra_context is not None
            todo, cached = split_cached(self.hydra_context, self.config, job_overrides,
                                        initial_job_idx)
            submitted = dict(zip((i for i, _ in todo), self._submit(todo))) if todo else {}
            return [cached[i] if i in cached else submitted[i]
                    for i in range(initial_job_idx, initial_job_idx + len(job_overrides))]

        def _submit(self, todo: List[tuple[int, List[str]]]) -> List[JobReturn]:
            """``SlurmLauncher.launch`` (hydra-submitit-launcher 1.2) for ``(number,
            overrides)`` pairs: one job array, each job keeping its number."""
            import submitit
            from hydra_plugins.hydra_submitit_launcher.config import BaseQueueConf
            from uavmec.sweeps.cluster import pin_code_path

            pin_code_path()
            params = self.params
            init_keys = {"max_num_timeout", "submitit_folder"}
            executor = submitit.AutoExecutor(
                cluster=self._EXECUTOR, folder=params["submitit_folder"],
                **{f"{self._EXECUTOR}_max_num_timeout": params["max_num_timeout"]})
            baseparams = set(OmegaConf.structured(BaseQueueConf).keys())
            executor.update_parameters(**{
                k if k in baseparams else f"{self._EXECUTOR}_{k}": v
                for k, v in params.items() if k not in init_keys})
            sweep_dir = Path(str(self.config.hydra.sweep.dir))
            log.info(f"Submitit '{self._EXECUTOR}' sweep output dir : {sweep_dir}")
            sweep_dir.mkdir(parents=True, exist_ok=True)
            if "mode" in self.config.hydra.sweep:
                sweep_dir.chmod(int(str(self.config.hydra.sweep.mode), 8))
            job_params: List[Any] = []
            for idx, overrides in todo:
                log.info(f"\t#{idx} : {' '.join(filter_overrides(overrides))}")
                job_params.append((list(overrides), "hydra.sweep.dir", idx, f"job_id_for_{idx}",
                                   Singleton.get_state()))
            jobs = executor.map_array(self, *zip(*job_params))
            return [j.results()[0] for j in jobs]

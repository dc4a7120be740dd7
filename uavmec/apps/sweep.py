"""``python -m uavmec.sweep -m +experiment=<name> [profile=quick|paper] [hydra.launcher.n_jobs=2]``.

The Hydra task app behind every figure's sweep (``conf/sweep.yaml``,
``conf/experiment/*.yaml``). Each job trains (``frl``, ``maddpg``) or evaluates
(``random``, ``greedy``, ``static``) one configuration and stores its run record
under ``results/records/<key>.json``, the key a hash of the resolved config; a job
whose record exists is skipped, an unfinished training run resumes from its
checkpoint (see :mod:`uavmec.sweeps.runs` and docs/experiments.md). Each job
prints one JSON summary line (``status`` is ``ran`` or ``cached``).

Without ``-m`` it runs a single job, e.g. ``python -m uavmec.sweep algo=greedy seed=3``.
"""

from __future__ import annotations

import sys

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from uavmec.cli import CONF_DIR, UsageError, print_last_line
from uavmec.env.config import ConfigError
from uavmec.sweeps.runs import run_job


def _overrides() -> list[str]:
    try:
        return list(HydraConfig.get().overrides.task)
    except ValueError:
        return []


@hydra.main(config_path=CONF_DIR, config_name="sweep", version_base="1.3")
def main(cfg: DictConfig) -> dict:
    try:
        summary = run_job(cfg, overrides=_overrides())
    except (ConfigError, UsageError) as err:
        if HydraConfig.get().mode == RunMode.MULTIRUN:
            # Hydra reports the failed job at the end of the sweep; a plain UsageError
            # travels back from a joblib worker (ConfigError's signature does not unpickle)
            raise UsageError(str(err)) from None
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    print_last_line(summary)
    return summary


if __name__ == "__main__":
    main()

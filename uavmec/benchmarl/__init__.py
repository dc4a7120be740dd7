"""uavmec as a BenchMARL task: every stock BenchMARL algorithm as a baseline.

Needs the ``benchmarl`` extra (``pip install -e ".[benchmarl]"``, or ``make
setup-benchmarl`` for its own ``.venv-benchmarl``; docs/guides/benchmarl.md). Importing
this package installs :mod:`uavmec.benchmarl.compat` (BenchMARL 1.5.1 on torchrl 0.15)
and registers the tasks ``uavmec/paper``, ``uavmec/ofdma`` and ``uavmec/relay_only``
(:mod:`uavmec.benchmarl.task`) with BenchMARL and Hydra.

One command, any continuous-action BenchMARL algorithm (mappo, ippo, maddpg, iddpg,
masac, isac), any scenario, any ``EnvConfig`` key::

    python -m uavmec.benchmarl algorithm=mappo task=uavmec/paper task.num_devices=9 seed=0

From Python::

    from uavmec.benchmarl import AoIEvaluation, UavmecTask  # before BenchMARL: compat
    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models import MlpConfig

    task = UavmecTask.PAPER.get_task()
    task.config["num_devices"] = 9
    exp = Experiment(task=task, algorithm_config=MappoConfig.get_from_yaml(),
                     model_config=MlpConfig.get_from_yaml(), seed=0,
                     config=ExperimentConfig.get_from_yaml(), callbacks=[AoIEvaluation()])
    exp.run()   # eval/uavmec/aoi_bs on the project's evaluation episodes of seed 0
"""

from __future__ import annotations

import importlib.util

if importlib.util.find_spec("benchmarl") is None:
    raise ImportError("uavmec.benchmarl needs BenchMARL: pip install -e \".[benchmarl]\" "
                      "(docs/guides/benchmarl.md)")

from uavmec.benchmarl import compat  # noqa: E402

compat.install()  # before BenchMARL is imported: its experiment module needs the patch

from uavmec.benchmarl.evaluation import (EVAL_EPISODES, EVAL_SEED_OFFSET,  # noqa: E402
                                         AoIEvaluation, evaluate_on_project_episodes,
                                         heuristic_baselines, read_history)
from uavmec.benchmarl.task import (ENV_NAME, ENV_OPTIONS, SCENARIOS, UavmecClass,  # noqa: E402
                                   UavmecTask, env_config_of, register, scenario_config)

register()

__all__ = ["ENV_NAME", "ENV_OPTIONS", "EVAL_EPISODES", "EVAL_SEED_OFFSET", "SCENARIOS",
           "AoIEvaluation", "UavmecClass", "UavmecTask", "compat", "env_config_of",
           "evaluate_on_project_episodes", "heuristic_baselines", "read_history", "register",
           "scenario_config"]

"""``python -m uavmec.benchmarl [algorithm=ALGO] [task=uavmec/SCENARIO] [task.<key>=…] [seed=S]
[experiment.<key>=…] [model.<key>=…] [eval.episodes=N]``: one BenchMARL experiment.

Composes BenchMARL's own config groups (``experiment``, ``algorithm``, ``model``,
``critic_model``: its package's YAML, every key of theirs overridable as with BenchMARL's
``run.py``) with this package's tasks (``uavmec/paper``, ``uavmec/ofdma``,
``uavmec/relay_only``: every ``EnvConfig`` key is a ``task.*`` key), runs the experiment with
:class:`~uavmec.benchmarl.evaluation.AoIEvaluation` (``eval/uavmec/aoi_bs`` … at each
BenchMARL evaluation, on the project's evaluation episodes of ``seed``), then evaluates the
final policy and the ``eval.baselines`` heuristics on those same episodes. Writes
``metrics.json`` beside BenchMARL's experiment folder in the run directory
(``outputs/benchmarl/<algorithm>-seed<S>-<time>``) and prints one JSON object as its last
line: ``aoi_bs`` is the number ``python -m uavmec.evaluate`` prints for the same episodes.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

import uavmec.benchmarl as ub
from uavmec.cli import check_int, print_last_line, refuse_bad_input, unknown_key_message
from uavmec.errors import UsageError
from uavmec.io import atomic_write_json
from uavmec.policies import HEURISTICS
from uavmec.provenance import provenance

CONFIG_DIR = str(Path(__file__).resolve().parent / "conf")
"""This command's Hydra config directory (BenchMARL's ``conf`` joins it by ``hydra.searchpath``)."""


def build_experiment(cfg: DictConfig, task_name: str) -> tuple[Any, ub.AoIEvaluation]:
    """The BenchMARL experiment of a composed config (and its AoI callback), every value
    checked first; nothing runs."""
    from benchmarl.environments import task_config_registry
    from benchmarl.experiment import Experiment
    from benchmarl.hydra_config import (load_algorithm_config_from_hydra,
                                        load_experiment_config_from_hydra,
                                        load_model_config_from_hydra)

    if task_name not in task_config_registry or not task_name.startswith(f"{ub.ENV_NAME}/"):
        names = sorted(k for k in task_config_registry if k.startswith(f"{ub.ENV_NAME}/"))
        raise UsageError(f"`task` must be one of {', '.join(names)}, got `{task_name}`")
    task = task_config_registry[task_name].get_task(OmegaConf.to_container(cfg.task,
                                                                           resolve=True))
    task.env_config()  # ConfigError naming task.<key> before any work
    seed = check_int("seed", cfg.seed)
    episodes = check_int("eval.episodes", cfg.eval.episodes, minimum=1)
    offset = check_int("eval.seed_offset", cfg.eval.seed_offset)
    for name in cfg.eval.baselines:
        if name not in HEURISTICS:
            raise UsageError(f"`eval.baselines`: unknown heuristic `{name}`; choices: "
                             f"{', '.join(sorted(HEURISTICS))}")
    algorithm = load_algorithm_config_from_hydra(cfg.algorithm)
    if not algorithm.supports_continuous_actions():
        raise UsageError(f"`algorithm`: {type(algorithm).__name__} has discrete actions only; "
                         "the task's actions are continuous (mappo, ippo, maddpg, iddpg, masac, "
                         "isac)")
    callback = ub.AoIEvaluation(episodes=episodes, eval_seed_offset=offset)
    experiment = Experiment(
        task=task, algorithm_config=algorithm,
        model_config=load_model_config_from_hydra(cfg.model),
        critic_model_config=load_model_config_from_hydra(cfg.critic_model),
        seed=seed, config=load_experiment_config_from_hydra(cfg.experiment),
        callbacks=[callback])
    return experiment, callback


@hydra.main(config_path=CONFIG_DIR, config_name="config", version_base="1.3")
@refuse_bad_input
def main(cfg: DictConfig) -> dict[str, Any]:
    choices = HydraConfig.get().runtime.choices
    experiment, callback = build_experiment(cfg, str(choices.task))
    t0 = time.perf_counter()
    experiment.run()
    train_s = time.perf_counter() - t0
    final = callback.evaluate()
    env_cfg = experiment.task.env_config()
    baselines = ub.heuristic_baselines(env_cfg, seed=experiment.seed,
                                       episodes=callback.episodes,
                                       eval_seed_offset=callback.eval_seed_offset,
                                       names=tuple(cfg.eval.baselines))
    summary = {
        "algorithm": str(choices.algorithm), "task": str(choices.task), "seed": experiment.seed,
        "eval_seed": final["eval_seed"], "episodes": callback.episodes,
        "frames": experiment.total_frames, "iterations": experiment.n_iters_performed,
        "aoi_bs": final["aoi_bs"], "aoi_uav": final["aoi_uav"],
        "delivered_per_episode": final["delivered_per_episode"],
        "baselines_aoi_bs": baselines, "experiment_dir": str(experiment.folder_name),
    }
    metrics = dict(summary, evaluations=callback.history, env=env_cfg.to_dict(),
                   task_options=experiment.task.env_options(), train_s=train_s,
                   config=OmegaConf.to_container(cfg, resolve=True),
                   provenance=provenance(experiment.config.sampling_device))
    atomic_write_json(Path(HydraConfig.get().runtime.output_dir) / "metrics.json", metrics)
    print_last_line(summary)
    return summary


def run() -> Any:
    """The command: a misspelt key is refused in one line before Hydra composes."""
    import sys

    message = unknown_key_message("config", sys.argv[1:], config_dir=CONFIG_DIR)
    if message is not None:
        print(f"error: {message}", file=sys.stderr)
        sys.exit(2)
    return main()


if __name__ == "__main__":
    run()

"""One BenchMARL algorithm trained and evaluated as a sweep job (``algo=bm_<algorithm>``).

The runner of the ``bm_*`` baselines of :mod:`uavmec.registry`: a sweep job
(:func:`uavmec.sweeps.runs.run_job`) calls :func:`train_and_evaluate`, which trains BenchMARL's
``algorithm`` with its own defaults (``base_experiment.yaml``, the algorithm's YAML) but for
the frame budget and MLP widths the job names, then evaluates the final policy on the
project's evaluation episodes of ``seed`` (:func:`~uavmec.benchmarl.evaluation.
evaluate_on_project_episodes`: what ``python -m uavmec.evaluate`` and every training run
report), so the record sits beside FRL, MADDPG, ``random`` and ``greedy`` on the same
episodes. BenchMARL collects whole batches: ``frames`` is rounded up to its batch (6,000
frames), and the record states the frames collected.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import uavmec.benchmarl as ub
from uavmec.env.config import EnvConfig

__all__ = ["build", "train_and_evaluate"]

_ALGORITHMS = {"mappo": "MappoConfig", "ippo": "IppoConfig", "maddpg": "MaddpgConfig",
               "masac": "MasacConfig", "iddpg": "IddpgConfig", "isac": "IsacConfig"}


def build(cfg: EnvConfig, *, algorithm: str, frames: int, hidden: tuple[int, ...], seed: int,
          eval_episodes: int, eval_seed_offset: int, run_dir: str | Path,
          device: str = "cpu") -> tuple[Any, ub.AoIEvaluation]:
    """The BenchMARL experiment (and its :class:`~uavmec.benchmarl.AoIEvaluation`) of one job;
    nothing runs. BenchMARL's defaults throughout, but: ``max_n_frames = frames``, actor and
    critic MLPs of widths ``hidden``, no logger, no checkpoint, its folder under ``run_dir``."""
    import benchmarl.algorithms as algorithms
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models import MlpConfig

    if algorithm not in _ALGORITHMS:
        raise ValueError(f"`algorithm` must be one of {', '.join(_ALGORITHMS)}, got {algorithm!r}")
    task = ub.UavmecTask.PAPER.get_task({**cfg.to_dict(), **ub.ENV_OPTIONS})
    experiment_cfg = ExperimentConfig.get_from_yaml()
    experiment_cfg.max_n_frames = int(frames)
    experiment_cfg.loggers = []
    experiment_cfg.render = False
    experiment_cfg.checkpoint_interval = 0
    experiment_cfg.checkpoint_at_end = False
    experiment_cfg.create_json = False
    experiment_cfg.sampling_device = experiment_cfg.train_device = str(device)
    experiment_cfg.buffer_device = str(device)
    experiment_cfg.save_folder = str(Path(run_dir))
    model = MlpConfig.get_from_yaml()
    model.num_cells = list(hidden)
    critic_model = MlpConfig.get_from_yaml()
    critic_model.num_cells = list(hidden)
    callback = ub.AoIEvaluation(episodes=eval_episodes, eval_seed_offset=eval_seed_offset)
    experiment = Experiment(
        task=task, algorithm_config=getattr(algorithms, _ALGORITHMS[algorithm]).get_from_yaml(),
        model_config=model, critic_model_config=critic_model, seed=int(seed),
        config=experiment_cfg, callbacks=[callback])
    return experiment, callback


def train_and_evaluate(cfg: EnvConfig, *, algorithm: str, frames: int, hidden: tuple[int, ...],
                       seed: int, eval_episodes: int, eval_seed_offset: int,
                       run_dir: str | Path, device: str = "cpu") -> dict[str, Any]:
    """Train BenchMARL's ``algorithm`` on ``cfg`` for ``frames`` (rounded up to its batch),
    then evaluate it on the project's evaluation episodes of ``seed``.

    Returns ``final`` (:func:`~uavmec.benchmarl.evaluation.evaluate_on_project_episodes`'s
    result, with the trajectory of episode 0), ``history`` (the callback's evaluations during training),
    ``frames`` and ``iterations`` done, ``wall_s`` (training and final evaluation, s) and
    ``config`` (BenchMARL's resolved algorithm and experiment settings that differ from
    nothing the job sets: what the record states)."""
    import dataclasses

    t0 = time.perf_counter()
    experiment, callback = build(cfg, algorithm=algorithm, frames=frames, hidden=hidden,
                                 seed=seed, eval_episodes=eval_episodes,
                                 eval_seed_offset=eval_seed_offset, run_dir=run_dir,
                                 device=device)
    experiment.run()
    final = ub.evaluate_on_project_episodes(experiment.policy, cfg, seed=seed,
                                            episodes=eval_episodes,
                                            eval_seed_offset=eval_seed_offset,
                                            device=str(device), keep_trajectory=True)

    def plain(obj: Any) -> dict[str, Any]:
        return {k: v for k, v in dataclasses.asdict(obj).items()
                if isinstance(v, (int, float, str, bool, list, type(None)))}

    from importlib.metadata import version

    config = {"benchmarl": version("benchmarl"), "algorithm": plain(experiment.algorithm_config),
              "experiment": plain(experiment.config),
              "model": {"name": "mlp", "num_cells": list(hidden)}}
    return {"final": final, "history": list(callback.history),
            "frames": int(experiment.total_frames),
            "iterations": int(experiment.n_iters_performed),
            "wall_s": time.perf_counter() - t0, "config": config}

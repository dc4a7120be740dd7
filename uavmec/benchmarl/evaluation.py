"""A BenchMARL policy on the project's evaluation episodes, and the callback that logs it.

:func:`evaluate_on_project_episodes` is :func:`uavmec.training.evaluation.evaluate_policy`
(what ``python -m uavmec.evaluate`` and every training run report) on the episodes a
training run of ``seed`` is evaluated on: ``episodes`` envs of one batch seeded with
``seed + eval_seed_offset``, one full episode each, deterministic actions. Its ``aoi_bs``
for a policy is therefore the number ``uavmec.evaluate`` prints for that policy with the
same ``seed``, ``eval.episodes`` and scenario, and sits beside ``random``, ``greedy``, FRL
and MADDPG on the same episodes (``tests/test_benchmarl.py`` checks it for ``random``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from benchmarl.experiment.callback import Callback
from tensordict.nn import TensorDictModuleBase

from uavmec.env.config import EnvConfig
from uavmec.io import atomic_write_json
from uavmec.policies import make_heuristic
from uavmec.training.evaluation import evaluate_policy

EVAL_EPISODES = 16
"""Evaluation episodes: ``uavmec.evaluate``'s default for a heuristic, the quick and paper
profiles' ``eval_episodes``."""
EVAL_SEED_OFFSET = 1000003
"""``eval_seed_offset`` of ``uavmec.train`` and ``uavmec.evaluate``: env seed = seed + this."""
SUMMARY_KEYS = ("aoi_bs", "aoi_uav", "delivered_per_episode", "collisions_per_episode",
                "reward_uav", "reward_bs")
"""What is logged (``eval/uavmec/<key>``) and kept of each evaluation."""


def evaluate_on_project_episodes(policy: TensorDictModuleBase, cfg: EnvConfig, *, seed: int,
                                 episodes: int = EVAL_EPISODES,
                                 eval_seed_offset: int = EVAL_SEED_OFFSET,
                                 device: str = "cpu",
                                 keep_trajectory: bool = False) -> dict[str, Any]:
    """``policy`` (any TensorDictModule writing ``("uav","action")`` and ``("bs","action")``,
    e.g. a BenchMARL experiment's ``experiment.policy``) on the project's evaluation
    episodes of ``seed``: :func:`~uavmec.training.evaluation.evaluate_policy`'s result (with
    episode 0's trajectory where ``keep_trajectory``) plus ``seed`` and ``eval_seed``."""
    eval_seed = int(seed) + int(eval_seed_offset)
    out = evaluate_policy(policy, cfg, episodes=episodes, seed=eval_seed, device=str(device),
                          keep_trajectory=keep_trajectory)
    return {**out, "seed": int(seed), "eval_seed": eval_seed}


def heuristic_baselines(cfg: EnvConfig, *, seed: int, episodes: int = EVAL_EPISODES,
                        eval_seed_offset: int = EVAL_SEED_OFFSET,
                        names: tuple[str, ...] = ("random", "greedy")) -> dict[str, float]:
    """``aoi_bs`` of the named heuristics on the same episodes (each built with the
    evaluation seed, as ``uavmec.evaluate`` builds it)."""
    eval_seed = int(seed) + int(eval_seed_offset)
    return {name: evaluate_policy(make_heuristic(name, cfg, seed=eval_seed), cfg,
                                  episodes=episodes, seed=eval_seed)["aoi_bs"]
            for name in names}


class AoIEvaluation(Callback):
    """After each BenchMARL evaluation, the experiment's policy on the project's evaluation
    episodes of the experiment's seed (:func:`evaluate_on_project_episodes`).

    Logs ``eval/uavmec/aoi_bs``, ``eval/uavmec/aoi_uav``, … (:data:`SUMMARY_KEYS`) to the
    experiment's loggers and keeps every evaluation in :attr:`history` and in
    ``uavmec_eval.json`` in the experiment folder (``total_frames``, ``iteration`` and the
    summary keys of each). BenchMARL's own ``eval/*/episode_reward`` stays on its own test
    env (seeded with the experiment's seed).

    Args:
        episodes: evaluation episodes (``eval.episodes``).
        eval_seed_offset: env seed = experiment seed + this.
    """

    def __init__(self, episodes: int = EVAL_EPISODES,
                 eval_seed_offset: int = EVAL_SEED_OFFSET) -> None:
        super().__init__()
        self.episodes = int(episodes)
        self.eval_seed_offset = int(eval_seed_offset)
        self.history: list[dict[str, Any]] = []

    def evaluate(self) -> dict[str, Any]:
        """The experiment's policy now, on the project's episodes (the full result)."""
        exp = self.experiment
        return evaluate_on_project_episodes(
            exp.policy, exp.task.env_config(), seed=exp.seed, episodes=self.episodes,
            eval_seed_offset=self.eval_seed_offset, device=exp.config.sampling_device)

    def on_evaluation_end(self, rollouts: list) -> None:
        exp = self.experiment
        result = self.evaluate()
        summary = {key: result[key] for key in SUMMARY_KEYS}
        exp.logger.log({f"eval/uavmec/{k}": v for k, v in summary.items()},
                       step=exp.n_iters_performed)
        self.history.append({"total_frames": exp.total_frames,
                             "iteration": exp.n_iters_performed, **summary})
        atomic_write_json(Path(exp.folder_name) / "uavmec_eval.json",
                          {"seed": exp.seed, "eval_seed": result["eval_seed"],
                           "episodes": self.episodes, "env": exp.task.env_config().to_dict(),
                           "evaluations": self.history})

    def __getstate__(self) -> dict[str, Any]:
        # BenchMARL pickles its callbacks into config.pkl: without the experiment
        state = dict(self.__dict__)
        state["experiment"] = None
        return state


def read_history(folder: str | Path) -> list[dict[str, Any]]:
    """The evaluations an :class:`AoIEvaluation` wrote into an experiment folder."""
    return json.loads((Path(folder) / "uavmec_eval.json").read_text())["evaluations"]

"""``python -m uavmec.evaluate policy=random|greedy|static|checkpoint [checkpoint=RUN]
[env.<key>=…] [eval.episodes=N] [seed=S]``.

Runs deterministic evaluation episodes of a heuristic or of a trained policy in one
batched env, writes ``metrics.json`` in a new ``outputs/evaluate/<policy>-seed<S>-<time>``
(or ``out_dir``) and prints one JSON object as its last line.

Which episodes: the env seed is ``seed + eval_seed_offset`` (default offset 1000003,
as in ``uavmec.train``), so ``seed=S`` plays exactly the episodes on which a training
run of seed S is evaluated — its final evaluation and its ``random``/``greedy``
baselines. ``policy=checkpoint`` restores the run's learner from its checkpoint and,
without ``seed``/``eval.episodes``, replays the run's own evaluation, reproducing its
``aoi_bs`` exactly; it always uses the run's scenario (``env.*`` overrides are refused).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from uavmec.analysis.lower_bound import lower_bound_bs_aoi
from uavmec.cli import (CONF_DIR, UsageError, check_device, check_int, env_config_from,
                        print_last_line, refuse_bad_input, run_app)
from uavmec.training.evaluation import evaluate_policy
from uavmec.io import atomic_write_json
from uavmec.policies import HEURISTICS, make_heuristic  # HEURISTICS: the registry's heuristics
from uavmec.provenance import provenance
from uavmec.training.config import import_user_modules
from uavmec.training.selection import selected_actors
from uavmec.training.run_dirs import claim_run_dir, fresh_dir

DEFAULT_EPISODES = 16
"""Evaluation episodes of a heuristic when ``eval.episodes`` is null (a profile's default)."""


def _env_overridden() -> bool:
    """Whether the command line sets the env group or any ``env.*`` key."""
    if not HydraConfig.initialized():
        return False
    for line in HydraConfig.get().overrides.task:
        key = line.lstrip("+~").split("=", 1)[0]
        if key == "env" or key.startswith("env."):
            return True
    return False


def _trained(cfg: DictConfig, device: str, seed: int | None, episodes: int | None,
             offset: int) -> tuple[Any, Any, dict[str, Any]]:
    """(policy, env config, facts) of ``policy=checkpoint``."""
    from uavmec.training.checkpoints import load_checkpoint, restore_learner

    if cfg.checkpoint is None:
        raise UsageError("`checkpoint` is required with policy=checkpoint: a run directory "
                         "or its checkpoints/last.pt")
    if _env_overridden():
        raise UsageError("`env`: policy=checkpoint evaluates in the run's own scenario (from "
                         "its checkpoint); drop the env overrides")
    ckpt, run_cfg, file = load_checkpoint(str(cfg.checkpoint))
    learner, env_cfg = restore_learner(run_cfg, ckpt["learner"], device=device)
    actors = selected_actors(ckpt)
    if actors is not None:  # the run's final evaluation used its validation-best actors
        learner.load_actor_state(actors)
    run_seed = int(run_cfg["seed"])
    eval_seed = (run_seed + int(run_cfg["eval_seed_offset"]) if seed is None
                 else seed + offset)
    facts = {"seed": run_seed if seed is None else seed, "eval_seed": eval_seed,
             "episodes": episodes or int(run_cfg["profile"]["eval_episodes"]),
             "algo": str(run_cfg["algo"]["name"]), "checkpoint": str(file),
             "iteration": int(ckpt.get("iteration", 0)), "prior": learner.prior}
    return learner.policy, env_cfg, facts


@hydra.main(config_path=CONF_DIR, config_name="evaluate", version_base="1.3")
@refuse_bad_input
def main(cfg: DictConfig) -> dict:
    import_user_modules(cfg.get("imports"))  # an algorithm of the user's registers itself
    names = sorted(HEURISTICS) + ["checkpoint"]
    if cfg.policy not in names:
        raise UsageError(f"`policy` must be one of {', '.join(names)}, got `{cfg.policy}`")
    seed = check_int("seed", cfg.seed, allow_none=True)
    episodes = check_int("eval.episodes", cfg.eval.episodes, minimum=1, allow_none=True)
    offset = check_int("eval_seed_offset", cfg.eval_seed_offset)
    device = check_device(cfg.device)
    if cfg.policy == "checkpoint":
        policy, env_cfg, facts = _trained(cfg, device, seed, episodes, offset)
    else:
        if cfg.checkpoint is not None:
            raise UsageError(f"`checkpoint` is read only with policy=checkpoint, not "
                             f"policy={cfg.policy}")
        env_cfg = env_config_from(cfg)
        seed = 0 if seed is None else seed
        facts = {"seed": seed, "eval_seed": seed + offset,
                 "episodes": episodes or DEFAULT_EPISODES, "prior": "none"}
        policy = make_heuristic(cfg.policy, env_cfg, seed=facts["eval_seed"])
    out_dir = (claim_run_dir(cfg.out_dir, resume=False) if cfg.out_dir is not None else None)
    t0 = time.perf_counter()
    result = evaluate_policy(policy, env_cfg, episodes=facts["episodes"], seed=facts["eval_seed"],
                             device=device, prior=facts.pop("prior"))
    summary = {
        "policy": cfg.policy, **facts,
        "aoi_uav": result["aoi_uav"], "aoi_bs": result["aoi_bs"],
        "lower_bound_bs": lower_bound_bs_aoi(env_cfg),
        "delivered_per_episode": result["delivered_per_episode"],
    }
    kind = f"checkpoint-{facts['algo']}" if "algo" in facts else str(cfg.policy)
    label = f"{kind}-seed{facts['seed']}"
    out_dir = out_dir or fresh_dir("outputs/evaluate", label)
    metrics = dict(result, **summary, env=env_cfg.to_dict(), wall_s=time.perf_counter() - t0,
                   provenance=provenance(device))
    atomic_write_json(Path(out_dir) / "metrics.json", metrics)
    print_last_line(summary)
    return summary


if __name__ == "__main__":
    run_app(main, "evaluate")

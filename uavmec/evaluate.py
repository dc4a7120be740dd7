"""``python -m uavmec.evaluate policy=random|greedy|static [env.<key>=…] eval.episodes=N seed=S``.

Runs deterministic evaluation episodes of a heuristic in one batched env,
writes ``metrics.json`` in the Hydra run directory and prints one JSON object
as its last line.
"""

from __future__ import annotations

import time
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from uavmec.analysis.lower_bound import lower_bound_bs_aoi
from uavmec.cli import UsageError, env_config_from, print_last_line, refuse_bad_input
from uavmec.evaluation import evaluate_policy
from uavmec.io import atomic_write_json
from uavmec.policies import HEURISTICS, make_heuristic


@hydra.main(config_path="../conf", config_name="evaluate", version_base="1.3")
@refuse_bad_input
def main(cfg: DictConfig) -> dict:
    env_cfg = env_config_from(cfg)
    if cfg.policy not in HEURISTICS:
        raise UsageError(f"`policy` must be one of {', '.join(sorted(HEURISTICS))}, "
                         f"got `{cfg.policy}`")
    episodes = int(cfg.eval.episodes)
    if episodes < 1:
        raise UsageError(f"`eval.episodes` must be an integer ≥ 1, got {episodes}")
    t0 = time.perf_counter()
    policy = make_heuristic(cfg.policy, env_cfg, seed=int(cfg.seed))
    result = evaluate_policy(policy, env_cfg, episodes=episodes, seed=int(cfg.seed),
                             device=str(cfg.device))
    summary = {
        "policy": cfg.policy, "seed": int(cfg.seed), "episodes": episodes,
        "aoi_uav": result["aoi_uav"], "aoi_bs": result["aoi_bs"],
        "lower_bound_bs": lower_bound_bs_aoi(env_cfg),
        "delivered_per_episode": result["delivered_per_episode"],
    }
    metrics = dict(result, **summary, env=env_cfg.to_dict(), wall_s=time.perf_counter() - t0)
    atomic_write_json(Path(HydraConfig.get().runtime.output_dir) / "metrics.json", metrics)
    print_last_line(summary)
    return summary


if __name__ == "__main__":
    main()

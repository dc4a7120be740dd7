"""``python -m uavmec.train algo=frl|maddpg [profile=smoke|quick|paper] [env.<key>=…] seed=S``.

Trains on the batched env, evaluates on fixed evaluation seeds (distinct from
training seeds), writes ``metrics.json`` and checkpoints under ``run_dir`` and
prints as its last line one JSON object with ``algo``, ``aoi_uav``, ``aoi_bs``,
``seed``, ``wall_s``. ``resume=true`` continues from the last checkpoint.
"""

from __future__ import annotations

from pathlib import Path

import hydra
import torch
from omegaconf import DictConfig, OmegaConf

from uavmec.analysis.lower_bound import lower_bound_bs_aoi
from uavmec.cli import UsageError, env_config_from, print_last_line, refuse_bad_input
from uavmec.evaluation import evaluate_policy
from uavmec.policies import make_heuristic
from uavmec.analysis.overhead import overhead_bits
from uavmec.training.loop import (Profile, resolve_learning, train, training_env_config,
                                  write_metrics)


@hydra.main(config_path="../conf", config_name="train", version_base="1.3")
@refuse_bad_input
def main(cfg: DictConfig) -> dict:
    env_cfg = env_config_from(cfg)
    if not isinstance(cfg.threads, int) or cfg.threads < 1:
        raise UsageError(f"`threads` must be an integer ≥ 1, got {cfg.threads!r}")
    torch.set_num_threads(int(cfg.threads))
    profile = Profile.from_dict(OmegaConf.to_container(cfg.profile, resolve=True))
    algo = resolve_learning(OmegaConf.to_container(cfg.algo, resolve=True), profile)
    env_cfg = training_env_config(env_cfg, algo)
    if not isinstance(cfg.seed, int) or isinstance(cfg.seed, bool):
        raise UsageError(f"`seed` must be an integer, got {cfg.seed!r}")
    out = train(env_cfg, algo=algo, profile=profile, seed=int(cfg.seed), run_dir=cfg.run_dir,
                device=str(cfg.device), resume=bool(cfg.resume),
                logger_cfg=OmegaConf.to_container(cfg.logger, resolve=True),
                eval_seed_offset=int(cfg.eval_seed_offset), progress=bool(cfg.progress))
    final, learner = out["final"], out["learner"]
    bound = lower_bound_bs_aoi(env_cfg)
    baselines = {}
    if cfg.baselines:
        for name in ("random", "greedy"):
            res = evaluate_policy(make_heuristic(name, env_cfg, seed=out["eval_seed"]), env_cfg,
                                  episodes=profile.eval_episodes, seed=out["eval_seed"],
                                  device=str(cfg.device))
            baselines[name] = {"aoi_uav": res["aoi_uav"], "aoi_bs": res["aoi_bs"]}
    summary = {"algo": algo["name"], "profile": profile.name, "seed": int(cfg.seed),
               "aoi_uav": final["aoi_uav"], "aoi_bs": final["aoi_bs"],
               "lower_bound_bs": bound, "wall_s": out["wall_s"]}
    for name, res in baselines.items():
        summary[f"{name}_aoi_bs"] = res["aoi_bs"]
    metrics = {
        **summary,
        "env": env_cfg.to_dict(), "algo_config": algo,
        "profile_config": OmegaConf.to_container(cfg.profile, resolve=True),
        "train_rewards": out["history"]["train_rewards"],
        "eval_history": out["history"]["eval"],
        "losses": out["history"]["losses"][-200:],
        "per_device_aoi_uav": final["per_device_aoi_uav"],
        "per_device_aoi_bs": final["per_device_aoi_bs"],
        "delivered_per_episode": final["delivered_per_episode"],
        "trajectory": final["trajectory"],
        "baselines": baselines,
        "overhead": overhead_bits(env_cfg, actor_hidden=tuple(profile.net["actor_hidden"])),
        "frames": out["frames"], "prefill_frames": out["prefill_frames"], **learner.counters(),
        "frames_per_s": out["frames"] / max(out["wall_s"], 1e-9),
        "updates_per_s": learner.critic_updates / max(out["wall_s"], 1e-9),
        "eval_seed": out["eval_seed"], "eval_episodes": profile.eval_episodes,
    }
    write_metrics(cfg.run_dir, metrics)
    from uavmec.plotting.learning_curves import plot_learning_curve

    plot_learning_curve(metrics, Path(cfg.run_dir) / "learning_curve.png", x="wall_s")
    print(f"\nevaluation on {profile.eval_episodes} episodes (seed {out['eval_seed']}), "
          f"mean AoI in slots:")
    print(f"  {'policy':<10}{'UAV tier':>10}{'BS tier':>10}")
    print(f"  {algo['name']:<10}{final['aoi_uav']:>10.3f}{final['aoi_bs']:>10.3f}")
    for name, res in baselines.items():
        print(f"  {name:<10}{res['aoi_uav']:>10.3f}{res['aoi_bs']:>10.3f}")
    print(f"  {'bound':<10}{'':>10}{bound:>10.3f}")
    print_last_line(summary)
    return summary


if __name__ == "__main__":
    main()

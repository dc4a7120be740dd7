"""``python -m uavmec.train algo=frl|maddpg [profile=smoke|quick|paper] [env.<key>=…] seed=S``.

Trains on the batched env, evaluates on fixed evaluation seeds (distinct from
training seeds), writes ``metrics.json`` and checkpoints under ``run_dir`` and
prints as its last line one JSON object with ``algo``, ``aoi_uav``, ``aoi_bs``,
``seed``, ``run_dir``, ``wall_s``. ``run_dir`` defaults to
``outputs/train/<algo>-<profile>-seed<S>-<hash of the resolved config>``
(:mod:`uavmec.training.run_dirs`); a directory holding another run is refused, and
``resume=true`` continues only a checkpoint of the same resolved config
(:mod:`uavmec.training.checkpoints`). Every value is checked before any file is written.
"""

from __future__ import annotations

from pathlib import Path

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from uavmec.analysis.lower_bound import lower_bound_bs_aoi
from uavmec.cli import (CONF_DIR, check_bool, check_device, check_int, check_logger,
                        env_config_from, print_last_line, refuse_bad_input, run_app)
from uavmec.training.evaluation import evaluate_policy
from uavmec.io import atomic_write_text
from uavmec.policies import make_heuristic
from uavmec.provenance import provenance
from uavmec.analysis.overhead import overhead_bits
from uavmec.training.run_dirs import claim_run_dir, default_run_dir, run_config
from uavmec.errors import UsageError
from uavmec.training.config import import_user_modules, options_of
from uavmec.training.loop import Profile, train, training_env_config, write_metrics


def write_config_files(run_dir: Path, cfg: DictConfig) -> None:
    """``<run_dir>/.hydra/config.yaml`` (the composed config, resolved, ``run_dir`` filled in)
    and ``overrides.yaml``: written by the program once every value is checked, not by Hydra."""
    resolved = OmegaConf.to_container(cfg, resolve=True)
    resolved["run_dir"] = str(run_dir)
    atomic_write_text(run_dir / ".hydra" / "config.yaml", OmegaConf.to_yaml(resolved))
    overrides = list(HydraConfig.get().overrides.task) if HydraConfig.initialized() else []
    atomic_write_text(run_dir / ".hydra" / "overrides.yaml", OmegaConf.to_yaml(overrides))


@hydra.main(config_path=CONF_DIR, config_name="train", version_base="1.3")
@refuse_bad_input
def main(cfg: DictConfig) -> dict:
    import_user_modules(cfg.get("imports"))  # an algorithm of the user's registers itself
    seed = check_int("seed", cfg.seed)
    threads = check_int("threads", cfg.threads, minimum=1)
    eval_seed_offset = check_int("eval_seed_offset", cfg.eval_seed_offset)
    resume, use_baselines, progress = (check_bool(k, cfg[k])
                                       for k in ("resume", "baselines", "progress"))
    device = check_device(cfg.device)
    logger_cfg = OmegaConf.to_container(cfg.logger, resolve=True)
    check_logger(logger_cfg)
    env_cfg = env_config_from(cfg)
    torch.set_num_threads(threads)
    profile = Profile.from_dict(OmegaConf.to_container(cfg.profile, resolve=True))
    try:
        algo = options_of(OmegaConf.to_container(cfg.algo, resolve=True),
                          OmegaConf.to_container(cfg.learning, resolve=True))
    except ValueError as err:
        raise UsageError(str(err)) from None
    env_cfg = training_env_config(env_cfg, algo)
    run_cfg = run_config(env_cfg, algo, profile, seed=seed, eval_seed_offset=eval_seed_offset)
    run_dir = Path(cfg.run_dir) if cfg.run_dir is not None else default_run_dir(run_cfg)
    claim_run_dir(run_dir, resume=resume)
    out = train(env_cfg, algo=algo, profile=profile, seed=seed, run_dir=run_dir,
                device=device, resume=resume, logger_cfg=logger_cfg,
                eval_seed_offset=eval_seed_offset, progress=progress,
                on_start=lambda d: write_config_files(d, cfg))
    final, learner = out["final"], out["learner"]
    bound = lower_bound_bs_aoi(env_cfg)
    baselines = {}
    if use_baselines:
        for name in ("random", "greedy"):
            res = evaluate_policy(make_heuristic(name, env_cfg, seed=out["eval_seed"]), env_cfg,
                                  episodes=profile.eval_episodes, seed=out["eval_seed"],
                                  device=device)
            baselines[name] = {"aoi_uav": res["aoi_uav"], "aoi_bs": res["aoi_bs"]}
    summary = {"algo": algo["name"], "profile": profile.name, "seed": seed, "run_dir": str(run_dir),
               "aoi_uav": final["aoi_uav"], "aoi_bs": final["aoi_bs"],
               "lower_bound_bs": bound, "wall_s": out["wall_s"]}
    for name, res in baselines.items():
        summary[f"{name}_aoi_bs"] = res["aoi_bs"]
    metrics = {
        **summary,
        "env": env_cfg.to_dict(), "algo_config": algo, "options": out["options"],
        "learning": OmegaConf.to_container(cfg.learning, resolve=True).get("name"),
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
        "selection": out["selection"],
        "provenance": provenance(device),
    }
    write_metrics(run_dir, metrics)
    from uavmec.plotting.learning_curves import plot_learning_curve

    plot_learning_curve(metrics, run_dir / "learning_curve.png", x="wall_s")
    print(f"\nrun directory: {run_dir}")
    print(f"evaluation on {profile.eval_episodes} episodes (seed {out['eval_seed']}), "
          f"mean AoI in slots:")
    print(f"  {'policy':<10}{'UAV tier':>10}{'BS tier':>10}")
    print(f"  {algo['name']:<10}{final['aoi_uav']:>10.3f}{final['aoi_bs']:>10.3f}")
    for name, res in baselines.items():
        print(f"  {name:<10}{res['aoi_uav']:>10.3f}{res['aoi_bs']:>10.3f}")
    print(f"  {'bound':<10}{'':>10}{bound:>10.3f}")
    print_last_line(summary)
    return summary


if __name__ == "__main__":
    run_app(main, "train")

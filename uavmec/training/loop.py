"""The training loop: Collector → replay buffer → Learner, with evaluation, logging, checkpoints.

One iteration collects ``num_envs × steps_per_iter`` frames from the batched env
with the joint actor plus annealed Gaussian noise (σ stepped once per
iteration), stores them in a ``TensorDictReplayBuffer`` (``LazyTensorStorage``),
then runs ``updates_per_iter`` learner updates on sampled minibatches. Every
``checkpoint_every`` iterations everything the rest of the run depends on is
written atomically to ``<run_dir>/checkpoints/last.pt``: the learner, history and
counters, and under ``"collection"`` the replay buffer, the envs mid-episode, the
collector's carrier, n-step frames, noise, episode tracker and RNGs
(:mod:`uavmec.training.resume`). ``resume=True`` picks up from there and, on CPU,
writes the uninterrupted run's record bit for bit (docs/training.md).
"""

from __future__ import annotations

import dataclasses
import math
import signal
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictSequential
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs import EnvBase, TransformedEnv
from torchrl.envs.transforms import MultiStepTransform
from torchrl.modules import AdditiveGaussianModule

from uavmec.env.config import EnvConfig
from uavmec.env.shaping import SHAPINGS, with_shaping
from uavmec.env.two_hop import TwoHopAoIEnv
from uavmec.errors import UsageError
from uavmec.io import atomic_torch_save, atomic_write_json
from uavmec.policies import make_heuristic
from uavmec.policies.prior import with_prior
from uavmec.training.checkpoints import LEARNER_ENV_KEYS, check_resume
from uavmec.training.diagnostics import rollout_diagnostics
from uavmec.training.evaluation import evaluate_policy
from uavmec.training.learner import Learner, make_learner
from uavmec.training.preemption import DeferredSignals
from uavmec.training.resume import (collector_state, load_collector_state, load_multistep_state,
                                    load_replay_state, load_rng_state, multistep_state,
                                    replay_state, rng_state)
from uavmec.training.run_dirs import CHECKPOINT, run_config
from uavmec.training.selection import ModelSelection, validation_seed


def training_env_config(env_cfg: EnvConfig, algo: Mapping[str, Any]) -> EnvConfig:
    """The env the agents learn in: ``env_cfg`` with the run's ``uav_reward`` where that is
    not ``env`` (= as ``env_cfg`` says).

    The UAV reward is the training signal of the UAV agents; the AoI metrics do not
    depend on it, so a learning track may pick it (``team``: the Voronoi reward rewards
    shedding stale devices, see docs/notes/learning-study.md). The reward shaping is no env
    key but a transform of the training env (:func:`shaping_options`, :func:`learning_env`).
    """
    value = algo.get("uav_reward")
    if value is None or value == "env":
        return env_cfg
    try:
        return env_cfg.replace(uav_reward=str(value))
    except ValueError as err:
        raise UsageError(f"`learning.uav_reward`: {err}") from None


SHAPING_DEFAULTS: dict[str, Any] = {"shaping": "none", "shaping_scale": 1.0}
"""``shaping`` and ``shaping_scale`` of a run whose options leave them out (or null)."""


def shaping_options(algo: Mapping[str, Any]) -> dict[str, Any]:
    """The run's ``shaping`` and ``shaping_scale`` (learning options), resolved and checked:
    :data:`SHAPING_DEFAULTS` where not given; a bad value is a :class:`UsageError` naming
    ``learning.shaping`` or ``learning.shaping_scale``."""
    out = {k: default if algo.get(k) is None else algo[k] for k, default in
           SHAPING_DEFAULTS.items()}
    if not isinstance(out["shaping"], str) or out["shaping"] not in SHAPINGS:
        raise UsageError(f"`learning.shaping` must be one of {', '.join(SHAPINGS)}, "
                         f"got {out['shaping']!r}")
    scale = out["shaping_scale"]
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) \
            or not math.isfinite(scale) or scale < 0:
        raise UsageError(f"`learning.shaping_scale` must be a finite number ≥ 0, got {scale!r}")
    out["shaping_scale"] = float(scale)
    return out


def learning_env(env_cfg: EnvConfig, prior: str, options: Mapping[str, Any], *, num_envs: int,
                 seed: int, device: str) -> EnvBase:
    """The batched env the agents learn from: :class:`TwoHopAoIEnv` with the learner's
    ``prior`` (:func:`~uavmec.policies.prior.with_prior`) and the reward shaping of the run's
    resolved ``options`` (:func:`run_options`; :func:`~uavmec.env.shaping.with_shaping`
    with the run's γ). Evaluation uses the env without shaping."""
    env = with_prior(TwoHopAoIEnv(env_cfg, batch_size=(num_envs,), seed=seed, device=device),
                     prior)
    return with_shaping(env, options["shaping"], scale=float(options["shaping_scale"]),
                        gamma=float(options["gamma"]))


def effective_options(algo: Mapping[str, Any], env_cfg: EnvConfig,
                      profile: "Profile") -> dict[str, Any]:
    """:func:`run_options` of a run's merged ``algo`` and ``learning`` options
    (:func:`uavmec.training.config.options_of`) on the env it is evaluated in."""
    name, keywords = learner_keywords(algo)
    return run_options(str(name), keywords, training_env_config(env_cfg, algo), profile,
                       shaping=shaping_options(algo))


def learner_keywords(algo: Mapping[str, Any]) -> tuple[str | None, dict[str, Any]]:
    """``(name, make_learner keywords)`` of a resolved algo config: the config without its
    ``name`` and without the keys that are not the learner's (``LEARNER_ENV_KEYS``)."""
    keywords = {k: v for k, v in algo.items() if k not in LEARNER_ENV_KEYS}
    return keywords.pop("name", None), keywords


def run_options(name: str, keywords: Mapping[str, Any], env_cfg: EnvConfig,
                profile: "Profile", *, shaping: Mapping[str, Any]) -> dict[str, Any]:
    """Every option a training run ran with, resolved, as records and ``metrics.json``
    state it and run keys hash it: the algorithm's and learning options over the learner's
    defaults (:data:`~uavmec.training.learner._DEFAULTS`), the profile's τ, the training
    env's ``uav_reward`` and the reward shaping (``shaping``: :func:`shaping_options`).
    Unknown keys are kept here (the learner refuses them when it is built)."""
    from uavmec.training.learner import _DEFAULTS

    hp = {**_DEFAULTS.get(name, {}), **{k: v for k, v in keywords.items()}}
    hp.pop("device", None)
    hp.pop("seed", None)
    hp["tau"] = float(profile.tau)
    if isinstance(hp.get("learn"), (tuple, list)):
        hp["learn"] = [str(x) for x in hp["learn"]]
    env = {"uav_reward": env_cfg.uav_reward, **shaping_options(shaping)}
    return {"name": name, **dict(sorted({**hp, **env}.items()))}


@dataclass
class Profile:
    """Training schedule and network sizes (``conf/profile/*.yaml``)."""

    name: str
    net: dict[str, Any]
    num_envs: int
    steps_per_iter: int
    iterations: int
    warmup_iters: int
    updates_per_iter: int
    batch_size: int
    buffer_size: int
    tau: float
    noise: dict[str, float]
    eval_every: int
    eval_episodes: int
    checkpoint_every: int

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> "Profile":
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - names)
        if unknown:
            raise UsageError(f"`profile.{unknown[0]}` is not a profile key; valid keys: "
                             f"{', '.join(sorted(names))}")
        missing = sorted(names - set(values))
        if missing:
            raise UsageError(f"`profile.{missing[0]}` is missing")
        p = cls(**dict(values))
        p.validate()
        return p

    def validate(self) -> None:
        for key in ("num_envs", "steps_per_iter", "iterations", "updates_per_iter", "batch_size",
                    "buffer_size", "eval_every", "eval_episodes", "checkpoint_every"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise UsageError(f"`profile.{key}` must be an integer ≥ 1, got {v!r}")
        if isinstance(self.warmup_iters, bool) or not isinstance(self.warmup_iters, int) \
                or self.warmup_iters < 0:
            raise UsageError(f"`profile.warmup_iters` must be an integer ≥ 0, got "
                             f"{self.warmup_iters!r}")
        if not 0.0 < float(self.tau) <= 1.0:
            raise UsageError(f"`profile.tau` must be in (0, 1], got {self.tau}")
        s0, s1 = float(self.noise.get("sigma_init", -1)), float(self.noise.get("sigma_end", -1))
        if not (0.0 <= s1 <= s0):
            raise UsageError(f"`profile.noise` needs 0 ≤ sigma_end ≤ sigma_init, got {self.noise}")


GROUP_DONE_KEYS = ["done", "terminated", "truncated",
                   *[(g, k) for g in ("uav", "bs") for k in ("done", "terminated", "truncated")]]
"""Every done flag of the env: left as they are by the n-step transform."""


def make_multistep(learner: Learner) -> MultiStepTransform | None:
    """TorchRL's ``MultiStepTransform`` for the learner's ``n_step`` (``None`` when 1).

    Applied to each collected ``[num_envs, T]`` batch before it is flattened into
    the replay buffer: ``("next", group, "reward")`` becomes the discounted sum of
    up to n rewards (stopping at the end of an episode), ``"next"`` observations are
    those n steps ahead, and ``"steps_to_next_obs"`` holds how many steps were
    summed (the loss bootstraps with γ^k). The last n frames of each batch are
    held back until the next batch arrives.
    """
    if learner.n_step <= 1:
        return None
    return MultiStepTransform(learner.n_step, learner.loss.gamma,
                              reward_keys=[("uav", "reward"), ("bs", "reward")],
                              done_key="done", done_keys=list(GROUP_DONE_KEYS))


def _to_replay(batch: TensorDictBase, multistep: MultiStepTransform | None
               ) -> TensorDictBase | None:
    """``[B, T]`` collected frames -> flat ``[N]`` replay entries (n-step if asked)."""
    batch = batch.exclude("info", ("next", "info"), ("collector",))
    if multistep is not None:
        batch = multistep.inv(batch)
        if batch is None:
            return None
    return batch.reshape(-1)


def prefill_replay(buffer: TensorDictReplayBuffer, env_cfg: EnvConfig, learner: Learner,
                   profile: Profile, *, options: Mapping[str, Any], seed: int,
                   device: str = "cpu") -> int:
    """Put ``learner.prefill[name]`` iterations of heuristic episodes into the replay (SPEC §10b).

    Each heuristic (``greedy``, ``random``) plays ``num_envs`` envs for
    ``iterations × steps_per_iter`` slots with the exploration noise at
    ``sigma_init`` on top, on seeds of its own, in the env the agents learn from
    (:func:`learning_env`: the shaping of the run's resolved ``options``), through the
    same n-step transform.
    Returns the number of frames added.
    """
    added = 0
    for index, name in enumerate(("greedy", "random")):
        iters = int(learner.prefill.get(name, 0))
        if iters <= 0:
            continue
        env = learning_env(env_cfg, learner.prior, options, num_envs=profile.num_envs,
                           seed=seed + 104_729 * (index + 1), device=device)
        policy, _ = _explorer(env, make_heuristic(name, env_cfg, seed=seed + index), profile)
        with torch.no_grad():
            batch = env.rollout(iters * profile.steps_per_iter, policy,
                                break_when_any_done=False)
        flat = _to_replay(batch, make_multistep(learner))
        if flat is not None:
            buffer.extend(flat)
            added += flat.numel()
    return added


def env_base(env: EnvBase) -> TwoHopAoIEnv:
    """The :class:`TwoHopAoIEnv` under ``env``'s transforms (the prior), or ``env`` itself."""
    return env.base_env if isinstance(env, TransformedEnv) else env


def _explorer(env: TwoHopAoIEnv, policy: TensorDictSequential, profile: Profile
              ) -> tuple[TensorDictSequential, list[AdditiveGaussianModule]]:
    noises = [AdditiveGaussianModule(spec=env.full_action_spec_unbatched[group, "action"],
                                     sigma_init=float(profile.noise["sigma_init"]),
                                     sigma_end=float(profile.noise["sigma_end"]),
                                     annealing_num_steps=profile.iterations,
                                     action_key=(group, "action"))
              for group in ("uav", "bs")]
    return TensorDictSequential(policy, *noises), noises


class EpisodeTracker:
    """Per-env running returns; one record per completed batch of parallel episodes."""

    def __init__(self, num_envs: int) -> None:
        self.uav = torch.zeros(num_envs)
        self.bs = torch.zeros(num_envs)
        self.completed = 0

    def update(self, batch: TensorDictBase, frames: int) -> list[dict[str, float]]:
        r_uav = batch["next", "uav", "reward"].mean((-2, -1)).cpu()  # [B, T], mean over UAVs
        r_bs = batch["next", "bs", "reward"].reshape(r_uav.shape).cpu()
        done = batch["next", "done"].reshape(r_uav.shape).cpu()
        out = []
        for t in range(r_uav.shape[1]):
            self.uav += r_uav[:, t]
            self.bs += r_bs[:, t]
            d = done[:, t]
            if d.any():
                self.completed += int(d.sum())
                out.append({"episodes": self.completed, "frames": frames,
                            "uav": float(self.uav[d].mean()), "bs": float(self.bs[d].mean())})
                self.uav[d] = 0.0
                self.bs[d] = 0.0
        return out

    def state_dict(self) -> dict[str, Any]:
        return {"uav": self.uav.clone(), "bs": self.bs.clone(), "completed": self.completed}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.uav, self.bs = state["uav"].clone(), state["bs"].clone()
        self.completed = int(state["completed"])


def _make_logger(logger_cfg: Mapping[str, Any], run_dir: Path, exp_name: str):
    from torchrl.record.loggers import get_logger

    backend = str(logger_cfg.get("backend", "csv"))
    if backend in ("none", ""):
        return None
    if backend not in ("csv", "wandb", "tensorboard"):
        raise UsageError(f"`logger.backend` must be one of csv, wandb, tensorboard, none; "
                         f"got `{backend}`")
    kwargs: dict[str, Any] = {}
    if backend == "wandb":
        mode = str(logger_cfg.get("mode", "offline"))
        if mode not in ("offline", "online", "disabled"):
            raise UsageError(f"`logger.mode` must be offline, online or disabled; got `{mode}`")
        kwargs = {"project": logger_cfg.get("project", "uavmec"), "mode": mode,
                  "save_dir": str(run_dir / "wandb")}
    return get_logger(backend, logger_name=str(run_dir / "logs"), experiment_name=exp_name,
                      **kwargs)


def train(env_cfg: EnvConfig, *, algo: Mapping[str, Any], profile: Profile, seed: int,
          run_dir: str | Path, device: str = "cpu", resume: bool = False,
          logger_cfg: Mapping[str, Any] | None = None, eval_seed_offset: int = 1_000_003,
          progress: bool = True, on_start: Callable[[Path], None] | None = None
          ) -> dict[str, Any]:
    """Train ``algo`` (``{"name": "frl"|"maddpg", **hyper}``) and return the metrics dict.

    Writes ``<run_dir>/metrics.json`` at the end and checkpoints on the way.
    ``on_start(run_dir)`` is called once every value is checked, before anything is
    written (the CLI writes the run's config there).
    """
    run_dir = Path(run_dir)
    env_cfg = training_env_config(env_cfg, algo)
    shaping = shaping_options(algo)
    run_cfg = run_config(env_cfg, algo, profile, seed=seed, eval_seed_offset=eval_seed_offset)
    name, algo = learner_keywords(algo)
    from uavmec.training.config import ALGORITHMS

    if name not in ALGORITHMS:
        raise UsageError(f"`algo` must be one of {', '.join(ALGORITHMS)}; got `{name}`")
    for key, where in (("tau", "profile.tau"), ("seed", "seed"), ("device", "device")):
        if key in algo:
            raise UsageError(f"`algo.{key}` is not an algorithm key: set `{where}` instead")
    try:
        learner = make_learner(name, env_cfg, net=dict(profile.net), tau=float(profile.tau),
                               seed=seed, device=device, **algo)
    except ValueError as err:
        raise UsageError(f"algo/profile: {err}") from None
    torch.manual_seed(seed)
    options = run_options(name, algo, env_cfg, profile, shaping=shaping)

    history: dict[str, Any] = {"train_rewards": [], "eval": [], "losses": []}
    start_iter, frames, wall_before = 0, 0, 0.0
    ckpt_path = run_dir / CHECKPOINT
    saved: dict[str, Any] | None = None  # the checkpoint's collection state (exact resume)
    saved_selection: dict[str, Any] | None = None  # and its model-selection state
    if resume and ckpt_path.exists():
        ckpt = torch.load(ckpt_path, weights_only=False, map_location="cpu")  # any device's run
        check_resume(ckpt, run_cfg, ckpt_path)
        learner.load_state_dict(ckpt["learner"])
        history, start_iter = ckpt["history"], int(ckpt["iteration"])
        frames, wall_before = int(ckpt["frames"]), float(ckpt["wall_s"])
        saved = ckpt.get("collection")
        saved_selection = ckpt.get("selection")
        if saved is None:
            raise UsageError(f"`resume`: {ckpt_path} holds no collection state (replay buffer, "
                             "envs, RNGs: written by an older uavmec), so it cannot be resumed "
                             "exactly; drop `resume=true` or pick another `run_dir`")
        print(f"resume: continuing {ckpt_path} from iteration {start_iter} of "
              f"{profile.iterations}")
    elif resume:
        print(f"resume: no checkpoint at {ckpt_path}; starting a new run")
    if on_start is not None:
        on_start(run_dir)

    eval_seed = seed + eval_seed_offset
    selection = ModelSelection(learner, every=learner.validation["every"],
                               episodes=learner.validation["episodes"],
                               seed=(validation_seed(seed, eval_seed_offset=eval_seed_offset)
                                     if learner.validation["every"] else 0),
                               last_iteration=profile.iterations)
    selection.load_state_dict(saved_selection)
    t0 = time.perf_counter()
    env_seed = seed
    env = learning_env(env_cfg, learner.prior, options, num_envs=profile.num_envs,
                       seed=env_seed, device=device)
    explore, noises = _explorer(env, learner.policy, profile)
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(profile.buffer_size, device=device),
                                    batch_size=profile.batch_size)
    multistep = make_multistep(learner)
    tracker = EpisodeTracker(profile.num_envs)
    if saved is None:  # a new run
        prefill_frames = prefill_replay(buffer, env_cfg, learner, profile, options=options,
                                        seed=env_seed, device=device)
    else:
        for noise, state in zip(noises, saved["noise"]):
            noise.load_state_dict(state)
        load_replay_state(buffer, saved["replay"], device=device)
        prefill_frames = int(saved["prefill_frames"])
        load_multistep_state(multistep, saved["multistep"], device=device)
        tracker.load_state_dict(saved["tracker"])
    remaining = profile.iterations - start_iter
    logger = _make_logger(logger_cfg or {"backend": "none"}, run_dir,
                          f"{name}-{profile.name}-seed{seed}")

    def evaluate(iteration: int) -> dict[str, Any]:
        res = evaluate_policy(learner.policy, env_cfg, episodes=profile.eval_episodes,
                              seed=eval_seed, device=device, return_rollout=True,
                              prior=learner.prior)
        rollout = res.pop("rollout")
        rec = {"iteration": iteration, "frames": frames, "updates": learner.critic_updates,
               "actor_updates": learner.actor_updates,
               "wall_s": wall_before + time.perf_counter() - t0, "aoi_uav": res["aoi_uav"],
               "aoi_bs": res["aoi_bs"], "reward_bs": res["reward_bs"]}
        rec.update(rollout_diagnostics(learner.loss, rollout, env_cfg))
        history["eval"].append(rec)
        if logger is not None:
            for key, value in rec.items():
                if key.startswith(("aoi_", "action/", "critic/")):
                    logger.log_scalar(f"eval/{key}", value, step=frames)
        return res

    if start_iter == 0:
        evaluate(0)
    bar = None
    if progress and remaining > 0:
        from tqdm.auto import tqdm
        bar = tqdm(total=profile.iterations, initial=start_iter, desc=f"{name}", unit="it")
    # a time-limit signal (SLURM via submitit) waits for the end of its iteration, which is
    # checkpointed before the handler requeues the job; after the last one it is dropped
    with DeferredSignals() as signals:
        if remaining > 0:
            per_iter = profile.num_envs * profile.steps_per_iter
            total = profile.iterations * per_iter
            collector = Collector(env, explore, frames_per_batch=per_iter, total_frames=total,
                                  device=device, auto_register_policy_transforms=False)
            if saved is not None:  # the envs mid-episode, as the checkpoint left them
                env_base(env).load_runtime_state(saved["env"])
                load_collector_state(collector, saved["collector"], device=device)
                load_rng_state(saved["rng"])  # last: building the collector drew from them
            it = start_iter
            for batch in collector:
                frames += batch.numel()
                for rec in tracker.update(batch, frames):
                    history["train_rewards"].append(rec)
                    if logger is not None:
                        logger.log_scalar("train/uav/episode_reward", rec["uav"], step=frames)
                        logger.log_scalar("train/bs/episode_reward", rec["bs"], step=frames)
                flat = _to_replay(batch, multistep)
                if flat is not None:
                    buffer.extend(flat)
                logs: dict[str, float] = {}
                if it >= profile.warmup_iters:
                    for _ in range(profile.updates_per_iter):
                        logs = learner.update(buffer.sample())
                for noise in noises:
                    noise.step(1)
                it += 1
                running_aoi = float(batch["next", "info", "aoi_bs"].mean())
                if logs:
                    history["losses"].append({"iteration": it, **{k: v for k, v in logs.items()
                                                                   if k.startswith("loss")}})
                if logger is not None:
                    logger.log_scalar("collection/aoi_bs", running_aoi, step=frames)
                    for k, v in logs.items():
                        if k.startswith("loss"):
                            logger.log_scalar(f"train/{k}", v, step=frames)
                if it % profile.eval_every == 0 or it == profile.iterations:
                    evaluate(it)
                if selection.due(it):
                    selection.validate(it, lambda n, s: evaluate_policy(
                        learner.policy, env_cfg, episodes=n, seed=s, device=device,
                        prior=learner.prior))
                stop = signals.pending is not None  # a later signal waits for the next iteration
                if it % profile.checkpoint_every == 0 or it == profile.iterations or stop:
                    atomic_torch_save(ckpt_path, {
                        "iteration": it, "algo": name, "profile": profile.name,
                        "learner": learner.state_dict(), "history": history, "frames": frames,
                        "wall_s": wall_before + time.perf_counter() - t0,
                        "torch_rng": torch.get_rng_state(), "env": env_cfg.to_dict(),
                        "config": run_cfg, "selection": selection.state_dict(),
                        "collection": {
                            "replay": replay_state(buffer), "prefill_frames": prefill_frames,
                            "env": env_base(env).runtime_state(),
                            "collector": collector_state(collector),
                            "multistep": multistep_state(multistep),
                            "noise": [noise.state_dict() for noise in noises],
                            "tracker": tracker.state_dict(), "rng": rng_state(device)}})
                if bar is not None:
                    last_eval = history["eval"][-1]["aoi_bs"]
                    bar.set_postfix(aoi_bs=f"{running_aoi:.2f}", eval_bs=f"{last_eval:.2f}",
                                    sigma=f"{float(noises[0].sigma):.3f}")
                    bar.update(1)
                if stop:  # checkpointed above: now requeue and exit (submitit's handler)
                    print(f"preemption: {signal.Signals(signals.pending).name} during iteration "
                          f"{it}; checkpointed {ckpt_path} at iteration {it}")
                    signals.deliver()
            collector.shutdown()
        elif saved is not None:  # resumed from the last checkpoint: only the final evaluation is left
            load_rng_state(saved["rng"])
        if bar is not None:
            bar.close()
        selection.select()  # the validation-best actors (off: the last ones)
        wall = wall_before + time.perf_counter() - t0
        final = evaluate_policy(learner.policy, env_cfg, episodes=profile.eval_episodes,
                                seed=eval_seed, device=device, keep_trajectory=True,
                                prior=learner.prior)
    return {"history": history, "final": final, "learner": learner, "wall_s": wall,
            "frames": frames, "eval_seed": eval_seed, "prefill_frames": prefill_frames,
            "options": options, "selection": selection.summary() if selection.enabled else None}


def write_metrics(run_dir: str | Path, metrics: Mapping[str, Any]) -> Path:
    """``<run_dir>/metrics.json``, atomically."""
    return atomic_write_json(Path(run_dir) / "metrics.json", dict(metrics))

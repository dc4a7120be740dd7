"""Checkpoints as a run's record: the resume check and restoring a trained policy.

Every checkpoint (``<run_dir>/checkpoints/last.pt``, written by
:func:`uavmec.training.loop.train`) holds ``"config"``, the run's
:func:`~uavmec.training.run_dirs.run_config`. Resuming compares it with the requested one
(:func:`check_resume`), and :func:`restore_learner` rebuilds the learner from it,
so ``python -m uavmec.evaluate policy=checkpoint checkpoint=RUN_DIR`` needs nothing
but the checkpoint. A checkpoint without ``"config"`` (older code) is refused, naming why.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping

from uavmec.errors import UsageError
from uavmec.training.run_dirs import CHECKPOINT, first_difference, lookup

__all__ = ["checkpoint_file", "load_checkpoint", "check_resume", "restore_learner",
           "LEARNER_ENV_KEYS"]

LEARNER_ENV_KEYS = ("uav_reward", "shaping", "shaping_scale")
"""Algo keys that act on the training env, not on the learner: its reward
(``training_env_config``) and its reward-shaping transform (``learning_env``)."""


def checkpoint_file(path: str | os.PathLike) -> Path:
    """``path`` itself if it is a file, else ``<path>/checkpoints/last.pt``; refused if absent."""
    p = Path(path)
    if p.is_dir():
        p = p / CHECKPOINT
    if not p.is_file():
        raise UsageError(f"`checkpoint`: no checkpoint at {p} (give a run directory or its "
                         f"{CHECKPOINT})")
    return p


def load_checkpoint(path: str | os.PathLike) -> tuple[dict[str, Any], dict[str, Any], Path]:
    """The checkpoint dict, its run config and its file (``path``: a run dir or a ``.pt``)."""
    import torch

    file = checkpoint_file(path)
    try:
        ckpt = torch.load(file, weights_only=False, map_location="cpu")
    except Exception as err:  # a torn or foreign file: one line, not a pickle traceback
        raise UsageError(f"`checkpoint`: {file} is not a readable checkpoint ({err})") from None
    if not isinstance(ckpt, dict) or "learner" not in ckpt:
        raise UsageError(f"`checkpoint`: {file} is not a uavmec training checkpoint")
    cfg = ckpt.get("config")
    if not cfg:
        raise UsageError(f"`checkpoint`: {file} holds no run config (written by an older "
                         "uavmec); it cannot be rebuilt")
    return ckpt, dict(cfg), file


def check_resume(ckpt: Mapping[str, Any], requested: Mapping[str, Any], path: Path) -> None:
    """Refuse to resume ``ckpt`` with a config other than its own, naming the first differing key.

    ``requested`` is the :func:`~uavmec.training.run_dirs.run_config` of the resuming run; a
    checkpoint without ``"config"`` (older code) is refused.
    """
    saved = ckpt.get("config")
    if saved is None:
        raise UsageError(f"`resume`: checkpoint {path} holds no run config (written by an older "
                         "uavmec); drop `resume=true` or pick another `run_dir`")
    key = first_difference(saved, requested)
    if key is not None:
        raise UsageError(f"`resume`: checkpoint {path} was trained with `{key}` = "
                         f"{lookup(saved, key)!r}, this run asks for {lookup(requested, key)!r}; "
                         "drop `resume=true` or pick another `run_dir`")


def restore_learner(cfg: Mapping[str, Any], state: Mapping[str, Any] | None, *,
                    device: str = "cpu"):
    """The :class:`~uavmec.training.learner.Learner` of a run config with ``state`` loaded.

    Built exactly as :func:`uavmec.training.loop.train` builds it (same algo keys,
    networks, τ and seed), so its deterministic policy is the trained one; with
    ``state=None`` it is the run's untrained learner (its initialisation).
    """
    from uavmec.env.config import REMOVED_KEYS, EnvConfig
    from uavmec.training.learner import make_learner

    algo = dict(cfg["algo"])
    name = algo.pop("name")
    for key in LEARNER_ENV_KEYS:
        algo.pop(key, None)
    # the env without an older checkpoint's shaping keys (its training env held the
    # shaping its algo node states, now a transform of the training env only)
    env_cfg = EnvConfig.from_dict({k: v for k, v in cfg["env"].items() if k not in REMOVED_KEYS})
    profile = cfg["profile"]
    try:
        learner = make_learner(name, env_cfg, net=dict(profile["net"]), tau=float(profile["tau"]),
                               seed=int(cfg["seed"]), device=device, **algo)
        if state is not None:
            learner.load_state_dict(state)
    except (ValueError, RuntimeError, KeyError) as err:
        raise UsageError(f"`checkpoint`: its networks do not match its recorded config "
                         f"({str(err).splitlines()[0]})") from None
    return learner, env_cfg

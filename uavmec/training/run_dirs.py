"""Run directories: one per resolved config, never shared, never overwritten by another run.

A training run's directory is named after what determines its result (its *run
config*, :func:`run_config`): ``outputs/train/<algo>-<profile>-seed<S>-<hash>``,
``<hash>`` the first 8 hex digits of the SHA-256 of the canonical JSON of the
resolved env, algo and profile, the seed and ``eval_seed_offset``. Two commands
that differ in anything that changes the result (``algo.federation_weight=1.0``,
``env.noma_users=1``) get different directories; the same command twice gets the
same one, which :func:`claim_run_dir` then refuses unless ``resume=true``.
Evaluations get a fresh timestamped directory each (:func:`fresh_dir`).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import json
import os
from pathlib import Path
from typing import Any, Mapping

from uavmec.errors import UsageError
from uavmec.io import canonical

CHECKPOINT = Path("checkpoints") / "last.pt"
"""The checkpoint of a run, relative to its directory."""

__all__ = ["CHECKPOINT", "run_config", "config_hash", "default_run_dir", "claim_run_dir",
           "fresh_dir", "first_difference", "plain"]


def plain(obj: Any) -> Any:
    """``obj`` with tuples as lists and dataclasses as dicts (JSON/YAML ready, types kept)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return plain(dataclasses.asdict(obj))
    if isinstance(obj, Mapping):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    return obj


def run_config(env: Any, algo: Mapping[str, Any], profile: Any, *, seed: int,
               eval_seed_offset: int) -> dict[str, Any]:
    """What determines a training run's result: the training env (``EnvConfig``), the
    resolved algo node (name and every option), the profile, the seed and the
    evaluation seed offset. Stored in every checkpoint and compared on resume."""
    env_dict = env.to_dict() if hasattr(env, "to_dict") else dict(env)
    return {"env": plain(env_dict), "algo": plain(dict(algo)), "profile": plain(profile),
            "seed": int(seed), "eval_seed_offset": int(eval_seed_offset)}


def config_hash(cfg: Mapping[str, Any], n: int = 8) -> str:
    """First ``n`` hex digits of the SHA-256 of the canonical JSON of ``cfg``."""
    text = json.dumps(canonical(cfg), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:n]


def default_run_dir(cfg: Mapping[str, Any], root: str | os.PathLike = "outputs/train") -> Path:
    """``<root>/<algo>-<profile>-seed<S>-<hash of cfg>`` for a :func:`run_config`."""
    name = f"{cfg['algo']['name']}-{cfg['profile']['name']}-seed{cfg['seed']}"
    return Path(root) / f"{name}-{config_hash(cfg)}"


def claim_run_dir(run_dir: str | os.PathLike, *, resume: bool) -> Path:
    """Check that a run may use ``run_dir``; writes nothing.

    A new run (``resume=false``) needs a missing or empty directory; ``resume=true``
    needs ``checkpoints/last.pt`` there, or a missing or empty directory (then it
    starts afresh). Anything else would overwrite or mix another run's files, and is
    refused naming ``run_dir``.
    """
    path = Path(run_dir)
    if path.exists() and not path.is_dir():
        raise UsageError(f"`run_dir` {path} is a file, not a directory")
    entries = sorted(p.name for p in path.iterdir()) if path.is_dir() else []
    if not entries:
        return path
    if resume and (path / CHECKPOINT).is_file():
        return path
    shown = ", ".join(entries[:4]) + (", …" if len(entries) > 4 else "")
    if resume:
        raise UsageError(f"`resume`: {path} has no {CHECKPOINT} to continue from but is not "
                         f"empty ({shown}); pick another `run_dir`")
    raise UsageError(f"`run_dir` {path} already holds a run ({shown}); `resume=true` continues "
                     "it, another `seed` or `run_dir=…` starts a new one")


def fresh_dir(root: str | os.PathLike, name: str) -> Path:
    """Create and return a new directory ``<root>/<name>-<YYYYmmdd-HHMMSS>[-n]``.

    ``os.mkdir`` without ``exist_ok`` claims it atomically: two commands started in
    the same second get different directories.
    """
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    stem = f"{name}-{_dt.datetime.now():%Y%m%d-%H%M%S}"
    for n in range(1000):
        path = root / (stem if n == 0 else f"{stem}-{n}")
        try:
            path.mkdir()
            return path
        except FileExistsError:
            continue
    raise UsageError(f"could not create a new directory {root / stem}-* (1000 exist)")


def first_difference(saved: Any, requested: Any, prefix: str = "") -> str | None:
    """The dotted key of the first value that differs between two nested configs, or None.

    Numbers compare as floats (``200`` equals ``200.0``); keys in sorted order; a key
    present on one side only is a difference.
    """
    a, b = canonical(saved), canonical(requested)
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            where = f"{prefix}.{key}" if prefix else key
            if key not in a or key not in b:
                return where
            found = first_difference(a[key], b[key], where)
            if found is not None:
                return found
        return None
    return None if a == b else (prefix or "<root>")


def lookup(cfg: Mapping[str, Any], dotted: str) -> Any:
    """The value at a dotted key of a nested mapping (``"<absent>"`` when missing)."""
    node: Any = cfg
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return "<absent>"
        node = node[part]
    return node

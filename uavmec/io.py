"""Atomic file writes (a killed run never leaves a half-written file behind) and the
canonical JSON form of configs that run keys and run directories hash."""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Mapping

import torch


def _atomic(path: str | os.PathLike, write) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Write ``obj`` as indented JSON to ``path`` via a temp file and ``os.replace``."""
    data = json.dumps(obj, indent=2, sort_keys=True).encode()
    return _atomic(path, lambda fh: fh.write(data))


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write text atomically."""
    return _atomic(path, lambda fh: fh.write(text.encode()))


def atomic_torch_save(path: str | os.PathLike, obj: Any) -> Path:
    """``torch.save`` atomically (checkpoints)."""
    return _atomic(path, lambda fh: torch.save(obj, fh))


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write raw bytes atomically (e.g. a rendered figure)."""
    return _atomic(path, lambda fh: fh.write(data))


def canonical(obj: Any) -> Any:
    """JSON-ready copy for hashing and comparing configs: every non-bool number a float
    (``200`` and ``200.0`` alike), mapping keys sorted, tuples as lists."""
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, (int, float)):
        f = float(obj)
        return f if math.isfinite(f) else repr(f)
    if isinstance(obj, Mapping):
        return {str(k): canonical(v) for k, v in sorted(obj.items(), key=lambda kv: str(kv[0]))}
    if isinstance(obj, (list, tuple)):
        return [canonical(v) for v in obj]
    raise TypeError(f"cannot hash a {type(obj).__name__} in a run config: {obj!r}")

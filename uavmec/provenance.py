"""What produced a number: the code, the libraries, the CPU and the threads (every record).

A seeded run is bit-for-bit repeatable only on the same *machine class*: the same commit, the
same torch / torchrl / tensordict / numpy versions, the same CPU model and the instruction
set its kernels ran (torch's CPU capability: AVX512, AVX2, …), the same number of torch
threads and the same device. :func:`provenance` records all of these in every run record and
``metrics.json``; :func:`machine_class` is the part that must match for two records to be
compared digit for digit (``make check-records``, :mod:`uavmec.sweeps.canary`).
"""

from __future__ import annotations

import functools
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any, Mapping

__all__ = ["provenance", "machine_class", "same_machine_class", "cpu_model", "code_version",
           "CLASS_KEYS"]

ROOT = Path(__file__).resolve().parents[1]
CLASS_KEYS = ("torch", "torchrl", "tensordict", "numpy", "cpu", "cpu_capability",
              "torch_threads", "device")
"""The provenance fields that decide whether two runs can be equal to the digit."""


@functools.cache
def cpu_model() -> str:
    """The CPU's model name with its family and model numbers (``/proc/cpuinfo``: a VM may
    name only ``AMD EPYC``, its family and model tell Zen 1 from Zen 4), else what
    :mod:`platform` says."""
    fields: dict[str, str] = {}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            key = key.strip()
            if key in ("model name", "cpu family", "model") and key not in fields:
                fields[key] = value.strip()
            if not line.strip() and fields:
                break  # the first processor's block is enough
    except OSError:
        pass
    if "model name" not in fields:
        return platform.processor() or platform.machine()
    extra = ", ".join(f"{k.replace('cpu ', '')} {fields[k]}" for k in ("cpu family", "model")
                      if k in fields)
    return f"{fields['model name']} ({extra})" if extra else fields["model name"]


def code_version(root: str | os.PathLike = ROOT) -> str:
    """The commit the code runs at: ``git rev-parse HEAD`` of ``root``, with ``+dirty``
    when tracked files differ from it; ``unknown`` outside a git checkout."""
    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                              timeout=30, check=True).stdout.strip()

    try:
        head = git("rev-parse", "HEAD")
        dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return f"{head}+dirty" if dirty else head


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "absent"


def provenance(device: str = "cpu", *, commit: str | None = None) -> dict[str, Any]:
    """Everything that produced a run's numbers, as plain JSON (see the module docstring)."""
    import torch

    return {
        "commit": commit if commit is not None else code_version(),
        "torch": torch.__version__, "torchrl": _version("torchrl"),
        "tensordict": _version("tensordict"), "numpy": _version("numpy"),
        "python": platform.python_version(),
        "cpu": cpu_model(), "cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "logical_cpus": os.cpu_count(), "torch_threads": torch.get_num_threads(),
        "device": str(device),
        "cuda": torch.cuda.get_device_name(0) if str(device).startswith("cuda") else None,
        "os": f"{platform.system()} {platform.release()}",
    }


def machine_class(prov: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """The fields of ``prov`` that must match for digit-for-digit equality; None when a record
    predates provenance (then only a tolerance applies)."""
    if not prov or any(k not in prov for k in CLASS_KEYS):
        return None
    return {k: prov[k] for k in CLASS_KEYS}


def same_machine_class(a: Mapping[str, Any] | None, b: Mapping[str, Any] | None) -> bool:
    """Whether two provenances name the same machine class (both known and equal)."""
    ca, cb = machine_class(a), machine_class(b)
    return ca is not None and ca == cb

"""Shared fixtures: the reference cases, quiet torch threads, offline wandb, compile check."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
import torch

os.environ.setdefault("WANDB_MODE", "disabled")
torch.set_num_threads(1)  # small nets; 2 threads are much slower when the 2 cores are shared

REFERENCE = Path(__file__).resolve().parents[1].parent / "shared" / "reference" / "cases_public.json"
LOCAL_REFERENCE = Path(__file__).resolve().parent / "data" / "cases_public.json"


@pytest.fixture(scope="session")
def reference_cases() -> dict:
    """``shared/reference/cases_public.json`` (a copy ships in tests/data for clones without shared/)."""
    path = REFERENCE if REFERENCE.exists() else LOCAL_REFERENCE
    return json.loads(path.read_text())


_COMPILE_UNAVAILABLE: list[str | None] = []


@pytest.fixture
def needs_compile() -> None:
    """Skip, naming the reason, where ``torch.compile`` cannot build a CPU kernel here."""
    if not _COMPILE_UNAVAILABLE:  # checked once per session
        reason = None
        try:
            fn = torch.compile(lambda x: (x * 2.0).sin(), dynamic=False, fullgraph=True)
            fn(torch.ones(3))
        except Exception as exc:  # noqa: BLE001 — any failure means "cannot compile here"
            reason = f"torch.compile is unavailable here ({type(exc).__name__}: {exc})"[:300]
        _COMPILE_UNAVAILABLE.append(reason)
    if _COMPILE_UNAVAILABLE[0] is not None:
        pytest.skip(_COMPILE_UNAVAILABLE[0])


_KERNEL_UNAVAILABLE: list[str | None] = []
_KERNEL_BUILD_ERROR: list[str] = []


@pytest.fixture
def needs_kernel() -> None:
    """Skip, naming the reason, where the C++ CPU slot (``compile_slot=True`` on the CPU,
    :mod:`uavmec.env.cpu_kernel`) cannot be built here: no C++ compiler or no ninja. Where
    both are there, a failing build is an error of the test, not a skip (a compile error in
    the kernel's source must not pass as "cannot build here")."""
    from uavmec.env.cpu_kernel import load_kernel, missing_toolchain

    if not _KERNEL_UNAVAILABLE:
        missing = missing_toolchain()
        _KERNEL_UNAVAILABLE.append(None if missing is None
                                   else f"the C++ slot cannot be built here: {missing}")
    if _KERNEL_UNAVAILABLE[0] is not None:
        pytest.skip(_KERNEL_UNAVAILABLE[0])
    if _KERNEL_BUILD_ERROR:  # one failed build per session, not one per test
        raise RuntimeError(_KERNEL_BUILD_ERROR[0])
    try:
        load_kernel()  # cached: built once per machine, imported once per session
    except Exception as exc:
        _KERNEL_BUILD_ERROR.append(f"the C++ slot failed to build: {type(exc).__name__}: {exc}")
        raise

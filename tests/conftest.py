"""Shared fixtures: the reference cases, quiet torch threads, offline wandb."""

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

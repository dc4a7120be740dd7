"""Docs that must not rot: ``docs/quickstart.ipynb`` runs, ``docs/configuration.md`` is complete.

The notebook is executed end to end and what it reports is checked.

The kernel is pinned to the interpreter running the tests: a throw-away
kernelspec whose argv is ``sys.executable -m ipykernel_launcher`` is written to a
temporary directory and used through its own ``KernelSpecManager``, so neither a
``python3`` kernelspec elsewhere on the machine nor a missing ``jupyter
kernelspec install`` can change which Python (and which ``uavmec``) runs the
notebook. ``WANDB_MODE=disabled`` is set in the kernel's environment.
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from uavmec.env.config import EnvConfig

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

from jupyter_client.kernelspec import KernelSpecManager  # noqa: E402
from jupyter_client.manager import KernelManager  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK = ROOT / "docs" / "quickstart.ipynb"
CONFIG_DOC = ROOT / "docs" / "configuration.md"
KERNEL = "uavmec-test-python"
MARK = "QUICKSTART_SUMMARY "


def _kernel_manager(tmp_path: Path) -> KernelManager:
    spec_dir = tmp_path / "kernels" / KERNEL
    spec_dir.mkdir(parents=True)
    # the inline backend renders with Agg (headless-safe) and puts figures in the outputs;
    # set it explicitly so an inherited MPLBACKEND=Agg does not swallow them
    env = {"WANDB_MODE": "disabled", "PYTHONHASHSEED": "0",
           "MPLBACKEND": "module://matplotlib_inline.backend_inline"}
    (spec_dir / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "uavmec tests", "language": "python", "env": env,
    }))
    ksm = KernelSpecManager(kernel_dirs=[str(tmp_path / "kernels")], ensure_native_kernel=False)
    return KernelManager(kernel_name=KERNEL, kernel_spec_manager=ksm)


def _summary(nb) -> dict:
    lines = [line for cell in nb.cells if cell.cell_type == "code"
             for output in cell.get("outputs", []) if output.get("name") == "stdout"
             for line in output.get("text", "").splitlines() if line.startswith(MARK)]
    assert len(lines) == 1, "the last cell must print one summary line"
    return json.loads(lines[0][len(MARK):])


def test_committed_notebook_has_no_outputs() -> None:
    nb = nbformat.read(NOTEBOOK, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, cell.id
    assert nb.metadata["kernelspec"]["name"] == "python3"


def test_quickstart_notebook_runs(tmp_path: Path) -> None:
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(
        nb, km=_kernel_manager(tmp_path), timeout=120, allow_errors=False,
        resources={"metadata": {"path": str(tmp_path)}},  # the kernel's cwd: writes stay here
    )
    client.execute()
    summary = _summary(nb)
    assert os.path.realpath(summary["python"]) == os.path.realpath(sys.executable)
    # the notebook asserts these too; checking here guards against the asserts being edited out
    for key in ("greedy_aoi_bs", "frl_aoi_bs", "greedy_aoi_uav", "frl_aoi_uav"):
        assert summary[key] == summary[key] and summary[key] < float("inf"), key
    assert summary["greedy_aoi_bs"] >= summary["lower_bound_bs"] > 0.0
    assert summary["frl_aoi_bs"] >= summary["finite_horizon_bound_bs"] > 0.0
    assert summary["greedy_aoi_uav"] <= summary["greedy_aoi_bs"]
    assert summary["eval_points"] == 3  # iterations 0, 6, 12
    figures = [o for cell in nb.cells if cell.cell_type == "code"
               for o in cell.get("outputs", []) if "image/png" in o.get("data", {})]
    assert len(figures) >= 3  # AoI over time, trajectories, training curve


def _leaf_keys(node: dict, prefix: str = "") -> list[str]:
    out = []
    for key, value in node.items():
        if key in ("defaults", "hydra"):
            continue
        if isinstance(value, dict) and prefix + key != "env.layout":
            out += _leaf_keys(value, f"{prefix}{key}.")
        else:
            out.append(prefix + key)
    return out


def test_configuration_reference_lists_every_key_with_its_default() -> None:
    text = CONFIG_DOC.read_text()
    rows = {}
    for line in text.splitlines():
        if not line.startswith("| `"):
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 7 and cells[0].startswith("`"):
            rows[cells[0].strip("`")] = cells[3].strip("`")
    defaults = EnvConfig().to_dict()
    layout = defaults.pop("layout")
    defaults.update({f"layout.{k}": v for k, v in layout.items()})
    assert set(rows) == set(defaults), set(rows) ^ set(defaults)
    for key, value in defaults.items():
        documented = OmegaConf.to_container(OmegaConf.create(f"v: {rows[key]}"))["v"]
        assert documented == value, (key, documented, value)
    # every training/evaluation key appears in code font
    for group in ("algo", "profile", "logger"):
        for path in sorted((ROOT / "conf" / group).glob("*.yaml")):
            for key in _leaf_keys(OmegaConf.to_container(OmegaConf.load(path))):
                assert f"`{key}`" in text or f"`{group}.{key}`" in text, (path.name, key)
    for name in ("train", "evaluate"):
        for key in _leaf_keys(OmegaConf.to_container(OmegaConf.load(ROOT / "conf" / f"{name}.yaml"))):
            if not key.startswith("env."):
                assert f"`{key}`" in text, (name, key)

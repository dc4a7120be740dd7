"""Committed numbers that the code still gives: provenance in every record, and the canary
check (`make check-records`) that fails, naming the record and both numbers, when a change
moves a committed number."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from uavmec.analysis.results import RunRecord
from uavmec.sweeps import canary as C
from uavmec.provenance import CLASS_KEYS, machine_class, provenance, same_machine_class

ROOT = Path(__file__).resolve().parents[1]


def test_provenance_names_what_produced_a_number():
    import torch

    p = provenance("cpu")
    for key in ("commit", "torch", "torchrl", "tensordict", "numpy", "cpu", "cpu_capability",
                "torch_threads", "device"):
        assert p[key] not in (None, ""), key
    assert p["torch"] == torch.__version__ and p["torch_threads"] == torch.get_num_threads()
    assert p["cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    assert set(machine_class(p)) == set(CLASS_KEYS)
    assert same_machine_class(p, dict(p, commit="other", os="other"))  # not part of the class
    assert not same_machine_class(p, dict(p, cpu_capability="AVX512"))
    assert not same_machine_class(p, {"machine": "x86_64 Linux, 2 CPUs"})  # predates provenance


def _rec(aoi_bs: float, prov: dict | None, algo: str = "frl", **extra) -> RunRecord:
    return RunRecord.from_dict({"algo": algo, "seed": 0, "env": {}, "aoi_uav": 9.0,
                                "aoi_bs": aoi_bs, "per_device_aoi_bs": [aoi_bs] * 15,
                                "extra": {"provenance": prov, **extra}})


def test_compare_exact_on_the_same_class_and_tolerant_across():
    p = provenance("cpu")
    other = dict(p, cpu="Some Other CPU")
    ref = _rec(13.0984, p)
    assert C.compare("x", _rec(13.0984, p), ref, "r.json").ok
    moved = C.compare("x", _rec(13.0984 + 1e-6, p), ref, "results/records/abc.json")
    assert moved.exact and not moved.ok
    assert "results/records/abc.json" in moved.line() and "13.0984" in moved.detail \
        and "now 13.0984009" in moved.detail  # names the record and both numbers
    near = C.compare("x", _rec(13.0984 * (1 + C.TOLERANCE["learned"] / 2), other), ref, "r")
    assert not near.exact and near.ok
    far = C.compare("x", _rec(13.0984 * (1 + 2 * C.TOLERANCE["learned"]), other), ref, "r")
    assert not far.ok and "aoi_bs" in far.detail
    # heuristics: equal across machine classes (measured), so the tolerance is tight
    h = C.compare("g", _rec(13.1875 + 1e-3, other, algo="greedy"), _rec(13.1875, p, "greedy"), "r")
    assert not h.ok
    # a record without provenance (made before it existed) is compared with the tolerance
    assert not C.compare("x", _rec(13.0, p), _rec(13.0, None), "r").exact


def test_committed_canaries_reproduce():
    """The fast canaries against every committed reference (results/canary/, and the
    reproduction's own record of the greedy evaluation): to the digit on a machine class
    that has a reference, within the stated tolerance on another."""
    lines: list[str] = []
    results = C.check(echo=lines.append)
    assert results, "no committed canary reference"
    failed = [r.line() for r in results if not r.ok]
    assert not failed, "\n".join(failed)
    assert {r.canary for r in results} == {c.name for c in C.CANARIES.values() if not c.slow}
    assert any(r.reference.startswith("results/records/") for r in results)


def test_a_one_line_change_to_the_learners_numerics_fails_the_check(tmp_path, monkeypatch):
    """A reference made here, then an extra epsilon in the optimiser: the check fails and
    names the record and both numbers."""
    import uavmec.training.learner as learner

    refs = tmp_path / "canary"
    first = C.check(["smoke_frl"], record=True, canary_dir=refs, results_dir=tmp_path / "none",
                    echo=lambda _: None)
    assert first == [] and len(list((refs / "smoke_frl").glob("*.json"))) == 1
    real = learner.adam

    def adam_eps(params, *, lr):
        opt = real(params, lr=lr)
        for g in opt.param_groups:
            g["eps"] = g["eps"] + 1e-7  # the deliberate one-line change
        return opt

    monkeypatch.setattr(learner, "adam", adam_eps)
    moved = C.check(["smoke_frl"], canary_dir=refs, results_dir=tmp_path / "none",
                    echo=lambda _: None)
    assert len(moved) == 1 and not moved[0].ok and moved[0].exact
    assert "committed" in moved[0].detail and "now" in moved[0].detail
    assert str(refs / "smoke_frl") in moved[0].reference


def test_check_records_cli_refuses_bad_input(capsys):
    assert C.main(["canaries=nope"]) == 2
    assert "nope" in capsys.readouterr().err
    assert C.main(["slow=maybe"]) == 2
    assert C.main(["bogus"]) == 2


@pytest.mark.slow
def test_quick_training_reproduces_its_committed_records():
    """`make train`'s run (quick FRL, seed 0) against its canary references and the
    reproduction's record of the same run."""
    results = C.check(["quick_frl"], echo=lambda _: None)
    assert results and all(r.ok for r in results), [r.line() for r in results]


def test_every_record_written_names_its_provenance(tmp_path):
    from test_experiments import tiny_cfg
    from uavmec.sweeps import runs as R

    out = R.run_job(tiny_cfg(tmp_path, "algo=random"))
    rec = json.loads(R.ResultStore(tmp_path).record_path(out["key"]).read_text())
    prov = rec["extra"]["provenance"]
    assert machine_class(prov) is not None and prov["commit"] == rec["extra"]["commit"]
    assert prov["torch_threads"] == 1  # sweep.yaml's threads


def test_every_committed_record_names_what_produced_it():
    """No committed number without its producer: every record under results/records/ and
    every canary reference states commit, library versions, CPU, threads and device."""
    paths = sorted((ROOT / "results" / "records").glob("*.json"))
    paths += sorted((ROOT / "results" / "canary").glob("*/*.json"))
    assert len(paths) > 300
    for path in paths:
        prov = json.loads(path.read_text())["extra"].get("provenance") or {}
        missing = [k for k in ("commit", "torch", "torchrl", "tensordict", "numpy", "cpu",
                               "cpu_capability", "torch_threads", "device") if not prov.get(k)]
        assert not missing, (path.name, missing)

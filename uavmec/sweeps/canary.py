"""Committed results that stay true: re-run a fixed, cheap set of records and compare.

``make check-records`` (``python -m uavmec.sweeps.canary``) runs every canary of
:data:`CANARIES` through the same job path as the sweeps (:func:`~uavmec.sweeps.runs.run_job`,
into a scratch folder) and compares its numbers with the committed reference:

* **same machine class** (:func:`uavmec.provenance.machine_class`: versions, CPU model, CPU
  capability, torch threads, device) — every compared number equal to the digit;
* **another machine class** — BS and UAV AoI within :data:`TOLERANCE` (relative), measured
  and stated in ``docs/training.md`` ("What reproduces").

References live in ``results/canary/<canary>/<class digest>.json``, one per machine class
they were made on (``record=true`` adds this machine's). A canary whose config is a run of
the quick reproduction is also compared with that committed record
(``results/records/<key>.json``), so a code change that moves a number the figures show fails
the check, naming the record and both numbers. The fix is to regenerate the records (and say
why they moved) or to undo the change.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from uavmec.analysis.results import RunRecord
from uavmec.sweeps.runs import ROOT, ResultStore, compose_context, run_job
from uavmec.io import atomic_write_text
from uavmec.provenance import machine_class, provenance, same_machine_class

__all__ = ["Canary", "CANARIES", "TOLERANCE", "CANARY_DIR", "Comparison", "compare",
           "run_canary", "check", "class_digest", "main"]

CANARY_DIR = ROOT / "results" / "canary"


@dataclass(frozen=True)
class Canary:
    """One fixed run: its sweep overrides, and whether it is long (``slow``)."""

    name: str
    overrides: tuple[str, ...]
    slow: bool = False


CANARIES: dict[str, Canary] = {c.name: c for c in (
    Canary("smoke_frl", ("algo=frl", "profile=smoke", "seed=0")),
    Canary("smoke_maddpg", ("algo=maddpg", "profile=smoke", "seed=0")),
    # the quick profile's learning options (cell move head, device critic, n-step, pre-fill)
    # at a few iterations: the code path of every committed learned record, cheaply
    Canary("quick_options_frl", ("algo=frl", "profile=quick", "seed=0", "profile.iterations=3",
                                 "profile.warmup_iters=1", "profile.updates_per_iter=4",
                                 "profile.eval_every=3", "profile.eval_episodes=4",
                                 "profile.checkpoint_every=3", "learning.prefill_greedy=1",
                                 "learning.prefill_random=1", "learning.critic_warmup=4")),
    Canary("quick_options_maddpg", ("algo=maddpg", "profile=quick", "seed=0",
                                    "profile.iterations=3", "profile.warmup_iters=1",
                                    "profile.updates_per_iter=4", "profile.eval_every=3",
                                    "profile.eval_episodes=4", "profile.checkpoint_every=3",
                                    "learning.prefill_greedy=1", "learning.prefill_random=1",
                                    "learning.critic_warmup=4")),
    # the greedy prior's residual with the quick profile's prior options, cheaply
    Canary("quick_prior_frl", ("algo=frl", "learning=cpu_prior", "profile=quick", "seed=0",
                               "profile.iterations=3", "profile.warmup_iters=1",
                               "profile.updates_per_iter=4", "profile.eval_every=3",
                               "profile.eval_episodes=4", "profile.checkpoint_every=3",
                               "learning.prefill_greedy=1", "learning.prefill_random=1",
                               "learning.critic_warmup=4")),
    Canary("greedy_quick", ("algo=greedy", "profile=quick", "seed=0")),
    Canary("quick_frl", ("algo=frl", "profile=quick", "seed=0"), slow=True),
)}
"""The canary set: smoke trainings of both algorithms, the quick options cheaply, a heuristic
evaluation of the reproduction, and (slow) the quick FRL training of ``make train``."""

TOLERANCE = {"heuristic": 1e-6, "learned": 0.05}
"""Relative tolerance on BS and UAV AoI across machine classes (docs/training.md measures it:
heuristic evaluations are equal across the CPUs measured; trainings drift with the rounding
of their matrix products)."""

COMPARED = ("aoi_bs", "aoi_uav", "per_device_aoi_bs", "per_device_aoi_uav", "eval_rewards",
            "train_rewards")
"""The numbers compared digit for digit on the same machine class."""


def class_digest(prov: Mapping[str, Any] | None) -> str:
    """12 hex digits naming a machine class (``unknown`` for a record without provenance)."""
    cls = machine_class(prov)
    if cls is None:
        return "unknown"
    text = json.dumps(cls, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:12]


@dataclass(frozen=True)
class Comparison:
    """A canary's run against one committed record."""

    canary: str
    reference: str       # the committed file, relative to the repository root
    exact: bool          # same machine class: digit for digit
    ok: bool
    detail: str          # what differed (field, committed, now), or what matched

    def line(self) -> str:
        mode = "same machine class, to the digit" if self.exact else "other machine class, tolerance"
        return f"{'ok  ' if self.ok else 'FAIL'} {self.canary}: {self.reference} ({mode}): {self.detail}"


def _flat(value: Any, prefix: str) -> Iterable[tuple[str, Any]]:
    if isinstance(value, Mapping):
        for k in sorted(value):
            yield from _flat(value[k], f"{prefix}.{k}")
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            yield from _flat(v, f"{prefix}[{i}]")
    else:
        yield prefix, value


def compare(name: str, now: RunRecord, ref: RunRecord, ref_path: str) -> Comparison:
    """``now`` against the committed ``ref``: exact on the same machine class, else within
    :data:`TOLERANCE` on BS and UAV AoI."""
    exact = same_machine_class(now.extra.get("provenance"), ref.extra.get("provenance"))
    if exact:
        a, b = now.to_dict(), ref.to_dict()
        for field in COMPARED:
            fa, fb = dict(_flat(a.get(field), field)), dict(_flat(b.get(field), field))
            for key in sorted(set(fa) | set(fb)):
                if fa.get(key) != fb.get(key):
                    return Comparison(name, ref_path, True, False,
                                      f"{key}: committed {fb.get(key)!r}, now {fa.get(key)!r}")
        return Comparison(name, ref_path, True, True,
                          f"aoi_bs {now.aoi_bs!r} and every compared number equal")
    tol = TOLERANCE["learned" if now.algo in ("frl", "maddpg") else "heuristic"]
    for field in ("aoi_bs", "aoi_uav"):
        x, y = float(getattr(now, field)), float(getattr(ref, field))
        rel = abs(x - y) / max(abs(y), 1e-12)
        if not math.isfinite(rel) or rel > tol:
            return Comparison(name, ref_path, False, False,
                              f"{field}: committed {y!r}, now {x!r} ({rel:.2%} > {tol:.2%})")
    rel = abs(now.aoi_bs - ref.aoi_bs) / max(abs(ref.aoi_bs), 1e-12)
    return Comparison(name, ref_path, False, True,
                      f"aoi_bs committed {ref.aoi_bs!r}, now {now.aoi_bs!r} "
                      f"({rel:.3%} <= {tol:.2%})")


def run_canary(canary: Canary, scratch: Path) -> tuple[str, RunRecord]:
    """Run one canary into ``scratch``; its key and its record."""
    from hydra import compose

    with compose_context():
        cfg = compose("sweep", overrides=[*canary.overrides, f"results_dir={scratch}",
                                          f"experiment_name=canary-{canary.name}"])
    out = run_job(cfg)
    rec = ResultStore(scratch).load(out["key"])
    assert rec is not None
    return out["key"], rec


def _show(path: Path) -> str:
    p = path.resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(p)


def _references(canary: Canary, key: str, canary_dir: Path, results_dir: Path
                ) -> list[tuple[Path, RunRecord]]:
    """Every committed record for this canary: its per-class references and, when it is a
    run of the reproduction, that record."""
    paths = sorted((canary_dir / canary.name).glob("*.json"))
    repro = ResultStore(results_dir).record_path(key)
    if repro.is_file():
        paths.append(repro)
    out = []
    for p in paths:
        out.append((p, RunRecord.from_dict(json.loads(p.read_text()))))
    return out


def check(names: Sequence[str] | None = None, *, slow: bool = False, record: bool = False,
          scratch: Path | None = None, echo: Any = print, canary_dir: Path = CANARY_DIR,
          results_dir: Path = ROOT / "results") -> list[Comparison]:
    """Run the canaries (``names``, else every non-slow one, and the slow ones with ``slow``)
    and compare each with every committed reference; ``record`` stores this machine's run as
    the reference of its machine class (replacing one of the same class)."""
    chosen = [CANARIES[n] for n in names] if names else [
        c for c in CANARIES.values() if slow or not c.slow]
    results: list[Comparison] = []
    with tempfile.TemporaryDirectory(prefix="uavmec-canary-") as tmp:
        root = Path(scratch) if scratch is not None else Path(tmp)
        for canary in chosen:
            key, now = run_canary(canary, root)
            refs = _references(canary, key, Path(canary_dir), Path(results_dir))
            digest = class_digest(now.extra.get("provenance"))
            if record:
                path = Path(canary_dir) / canary.name / f"{digest}.json"
                text = json.dumps(now.to_dict(), sort_keys=True, separators=(",", ":")) + "\n"
                atomic_write_text(path, text)
                echo(f"recorded {canary.name}: {_show(path)} (aoi_bs {now.aoi_bs!r})")
                refs = [(p, r) for p, r in refs if p.resolve() != path.resolve()]
            if not refs:
                echo(f"none {canary.name}: no committed reference (record=true adds one)")
            for path, ref in refs:
                cmp = compare(canary.name, now, ref, _show(path))
                results.append(cmp)
                echo(cmp.line())
    return results


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m uavmec.sweeps.canary [slow=true] [record=true] [canaries=a,b]``:
    exit 1 when a committed number is not reproduced."""
    args = {"slow": "false", "record": "false", "canaries": ""}
    for a in (sys.argv[1:] if argv is None else argv):
        k, eq, v = a.partition("=")
        if not eq or k not in args:
            print(f"error: expected key=value with key in {', '.join(args)}; got `{a}`",
                  file=sys.stderr)
            return 2
        args[k] = v
    for flag in ("slow", "record"):
        if args[flag].lower() not in ("true", "false"):
            print(f"error: `{flag}` must be true or false, got `{args[flag]}`", file=sys.stderr)
            return 2
    names = [n for n in args["canaries"].split(",") if n]
    bad = [n for n in names if n not in CANARIES]
    if bad:
        print(f"error: unknown canary `{bad[0]}`; choices: {', '.join(CANARIES)}",
              file=sys.stderr)
        return 2
    import torch

    torch.set_num_threads(1)
    print(f"machine class {class_digest(provenance())}: "
          + ", ".join(f"{k} {v}" for k, v in (machine_class(provenance()) or {}).items()))
    results = check(names or None, slow=args["slow"].lower() == "true",
                    record=args["record"].lower() == "true")
    failed = [r for r in results if not r.ok]
    print(f"{len(results) - len(failed)} of {len(results)} comparisons reproduce")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

"""The one registry of every policy the framework runs by name.

Three kinds share one namespace, so a name means one thing in every command line, sweep,
record and table:

* **learned** algorithms (``frl``, ``maddpg``, or one a user registers with
  :func:`uavmec.training.config.register_algorithm`): trained, then evaluated;
* **heuristics** (``random``, ``greedy``, ``static``, ``greedy_obs``, or one registered with
  :func:`register_heuristic`): evaluated only, on the same episodes;
* **baselines** trained by another framework (``bm_mappo``, ``bm_ippo``, ``bm_maddpg``,
  ``bm_masac``, ``bm_iddpg``, ``bm_isac``: BenchMARL's algorithms, :mod:`uavmec.benchmarl`,
  or one added with :func:`register_baseline`): sweep jobs only, trained by their runner
  (which may need an optional extra), evaluated on the project's episodes.

This module holds the entries only (no torch, no Hydra), so that every layer can ask
:func:`kind_of` without importing the learner. A name registered as one kind is refused as
the other, naming it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

__all__ = ["HeuristicEntry", "BaselineEntry", "ALGORITHMS", "HEURISTICS", "BASELINES",
           "register_heuristic", "register_baseline", "kind_of", "policy_names",
           "heuristic_names", "algorithm_names", "baseline_names"]

Kind = Literal["learned", "heuristic", "baseline"]


@dataclass(frozen=True)
class HeuristicEntry:
    """A heuristic: its class (``cls(cfg)``, or ``cls(cfg, seed=…)`` where ``seeded``: a
    policy with its own randomness, seeded with the evaluation seed)."""

    cls: type
    seeded: bool = False


@dataclass(frozen=True)
class BaselineEntry:
    """A baseline trained by another framework: ``runner`` (``"module:function"``, imported
    only when a job runs) trains ``algorithm`` and evaluates it on the project's episodes;
    ``extra`` names the optional dependency set it needs (``pip install -e ".[extra]"``),
    ``version`` the pinned version of that framework (hashed into the run's key)."""

    runner: str
    algorithm: str
    extra: str
    version: str


ALGORITHMS: dict[str, Any] = {}
"""Learned algorithms by name: :class:`uavmec.training.config.AlgorithmEntry` values, added by
:func:`uavmec.training.config.register_algorithm`."""
HEURISTICS: dict[str, HeuristicEntry] = {}
"""Heuristics by name (:func:`register_heuristic`)."""
BASELINES: dict[str, BaselineEntry] = {}
"""Other frameworks' algorithms by name (:func:`register_baseline`)."""


def _check_free(name: str, kind: Kind) -> None:
    other = kind_of(name)
    if other is not None and other != kind:
        raise ValueError(f"policy name {name!r} is already a {other} policy; a {kind} one "
                         "needs another name")


def register_heuristic(name: str, cls: type, *, seeded: bool = False) -> None:
    """Add (or replace) heuristic ``name``: a ``TensorDictModuleBase`` writing the env's two
    action entries (:class:`uavmec.policies.heuristics.HeuristicPolicy`). It is then a policy
    of ``python -m uavmec.evaluate policy=<name>``, of the sweeps (``algo=<name>``) and of
    :func:`uavmec.policies.make_heuristic`."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"a heuristic needs a non-empty name, got {name!r}")
    _check_free(name, "heuristic")
    HEURISTICS[name] = HeuristicEntry(cls, bool(seeded))


def add_algorithm(name: str, entry: Any) -> None:
    """Store a learned algorithm's entry (called by ``register_algorithm``, which builds and
    checks it)."""
    _check_free(name, "learned")
    ALGORITHMS[name] = entry


def register_baseline(name: str, entry: BaselineEntry) -> None:
    """Add (or replace) baseline ``name``: a sweep ``algo`` whose jobs ``entry.runner`` runs
    (:func:`uavmec.sweeps.runs.run_job`)."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"a baseline needs a non-empty name, got {name!r}")
    _check_free(name, "baseline")
    BASELINES[name] = entry


def kind_of(name: str) -> Kind | None:
    """``"learned"``, ``"heuristic"``, ``"baseline"``, or None for a name nobody registered."""
    if name in ALGORITHMS:
        return "learned"
    if name in HEURISTICS:
        return "heuristic"
    if name in BASELINES:
        return "baseline"
    return None


def algorithm_names() -> tuple[str, ...]:
    """The learned algorithms, in registration order."""
    return tuple(ALGORITHMS)


def heuristic_names() -> tuple[str, ...]:
    """The heuristics, in registration order."""
    return tuple(HEURISTICS)


def baseline_names() -> tuple[str, ...]:
    """The other frameworks' algorithms, in registration order."""
    return tuple(BASELINES)


def policy_names() -> tuple[str, ...]:
    """Every registered name: the learned algorithms, the heuristics, the baselines."""
    return algorithm_names() + heuristic_names() + baseline_names()


BENCHMARL_VERSION = "1.5.1"
"""The BenchMARL release of the ``benchmarl`` extra (pyproject.toml), hashed into its runs' keys."""
for _algorithm in ("mappo", "ippo", "maddpg", "masac", "iddpg", "isac"):
    # BenchMARL's continuous-action algorithms (docs/guides/benchmarl.md); data only here
    register_baseline(f"bm_{_algorithm}", BaselineEntry(
        runner="uavmec.benchmarl.baseline:train_and_evaluate", algorithm=_algorithm,
        extra="benchmarl", version=BENCHMARL_VERSION))

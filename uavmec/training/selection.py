"""Model selection by validation episodes (``learning.validation_every``, issue 26).

Every ``validation_every`` iterations once the actors have been updated, and at the last
iteration, the deterministic policy plays ``validation_episodes`` episodes of its own env
seed stream; the actors with the lowest mean BS-tier AoI (slots) are kept, and the run's
final evaluation — and ``policy=checkpoint`` of ``uavmec.evaluate`` — uses them.
``validation_every = 0`` (the default of every track) keeps the last actors.

**The validation episodes are never the evaluation episodes.** All episodes of one batched
env come from one generator seeded with the env seed (:class:`~uavmec.env.TwoHopAoIEnv`), so
two seeds give two streams. A run of seed ``S`` trains on seed ``S``, is evaluated on
``S + eval_seed_offset`` and validates on ``S + VALIDATION_SEED_OFFSET``; a run refuses an
``eval_seed_offset`` that would make the validation seed its evaluation seed, and for every
pair of seeds below :data:`SEED_RANGE` no run's validation seed is any run's training or
evaluation seed (``tests/test_selection.py`` checks the streams).
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

from uavmec.errors import UsageError

__all__ = ["VALIDATION_SEED_OFFSET", "SEED_RANGE", "validation_seed", "ModelSelection",
           "selected_actors"]

VALIDATION_SEED_OFFSET = 2_000_029
"""Validation env seed = run seed + this (the evaluation's offset is 1,000,003 by default)."""
SEED_RANGE = 1_000_000
"""Run seeds below this never share a validation seed with any run's training or
evaluation seed (at the default evaluation offset)."""


def validation_seed(seed: int, *, eval_seed_offset: int) -> int:
    """The env seed of a run's validation episodes; refuses one equal to its evaluation seed."""
    v = int(seed) + VALIDATION_SEED_OFFSET
    if v == int(seed) + int(eval_seed_offset):
        raise UsageError(f"`eval_seed_offset` = {eval_seed_offset} makes the evaluation episodes "
                         "the validation episodes (learning.validation_every > 0): pick another "
                         "offset")
    return v


class ModelSelection:
    """The best actors seen by validation, and the validation history (checkpointed).

    ``evaluate(episodes, seed)`` plays the current policy and returns its evaluation dict
    (``aoi_bs``, ``aoi_uav``); ``learner`` has ``actor_state()``/``load_actor_state()``.
    """

    def __init__(self, learner: Any, *, every: int, episodes: int, seed: int,
                 last_iteration: int) -> None:
        self.learner = learner
        self.every, self.episodes, self.seed = int(every), int(episodes), int(seed)
        self.last_iteration = int(last_iteration)
        self.best: dict[str, Any] | None = None   # {"iteration", "aoi_bs", "actors"}
        self.history: list[dict[str, Any]] = []

    @property
    def enabled(self) -> bool:
        return self.every > 0

    def due(self, iteration: int) -> bool:
        """Validate after this iteration: on, actors updated, a multiple of ``every`` or the last."""
        return (self.enabled and self.learner.actor_updates > 0
                and (iteration % self.every == 0 or iteration == self.last_iteration))

    def validate(self, iteration: int, evaluate: Callable[[int, int], Mapping[str, Any]]
                 ) -> dict[str, Any]:
        """Play the validation episodes with the current actors; keep them if the best so far."""
        res = evaluate(self.episodes, self.seed)
        rec = {"iteration": int(iteration), "actor_updates": int(self.learner.actor_updates),
               "aoi_bs": float(res["aoi_bs"]), "aoi_uav": float(res["aoi_uav"])}
        self.history.append(rec)
        if self.best is None or rec["aoi_bs"] < self.best["aoi_bs"]:
            self.best = {"iteration": rec["iteration"], "aoi_bs": rec["aoi_bs"],
                         "actors": self.learner.actor_state()}
        return rec

    def select(self) -> int | None:
        """Load the best actors into the learner; their iteration (None: nothing validated)."""
        if self.best is None:
            return None
        self.learner.load_actor_state(self.best["actors"])
        return int(self.best["iteration"])

    def summary(self) -> dict[str, Any]:
        """What ``metrics.json`` states: the validation seed, the selected iteration and its
        validation AoI, and every validation."""
        return {"every": self.every, "episodes": self.episodes, "seed": self.seed,
                "selected_iteration": None if self.best is None else self.best["iteration"],
                "selected_aoi_bs": None if self.best is None else self.best["aoi_bs"],
                "history": list(self.history)}

    def state_dict(self) -> dict[str, Any]:
        return {"best": self.best, "history": list(self.history)}

    def load_state_dict(self, state: Mapping[str, Any] | None) -> None:
        state = state or {}
        self.best = state.get("best")
        self.history = list(state.get("history", []))


def selected_actors(checkpoint: Mapping[str, Any]) -> Mapping[str, Any] | None:
    """The actors a checkpoint's run selected by validation (None: the run kept its last)."""
    best = (checkpoint.get("selection") or {}).get("best")
    return None if best is None else best["actors"]

"""FRL's named ablations: which one a learned run is, from the options its record states.

An ablation is a file ``conf/ablation/<name>.yaml`` (a Hydra group: ``ablation=<name>`` on
``uavmec.train`` or a sweep) that sets one part of FRL (SPEC §10) to its named off value,
e.g. ``no_local_critics`` sets ``learning.use_local_critics: false``; ``full`` sets none.
A run's policy label (:func:`~uavmec.analysis.results.policy_label`) gets ``/<name>`` where
its resolved options match an ablation's values (``frl/no_local_critics``), so an ablated
run is never pooled with the full method, whichever command made it.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any, Mapping

from omegaconf import OmegaConf

__all__ = ["ABLATION_DIR", "ablations", "ablation_of"]

ABLATION_DIR = Path(__file__).resolve().parents[2] / "conf" / "ablation"
"""Where the ablations are defined (one YAML each)."""


@functools.cache
def _load(folder: str) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for path in sorted(Path(folder).glob("*.yaml")):
        node = OmegaConf.to_container(OmegaConf.load(path)) or {}
        sets: dict[str, Any] = {}
        for section in ("algo", "learning"):  # both are options of the run (extra.options)
            sets.update(node.pop(section, None) or {})
        if node:
            raise ValueError(f"{path.name}: an ablation sets only algo.* and learning.* "
                             f"options, got `{sorted(node)[0]}`")
        out[path.stem] = sets
    return out


def ablations(folder: str | Path = ABLATION_DIR) -> dict[str, dict[str, Any]]:
    """``{name: {option: value}}`` of every ``conf/ablation/*.yaml`` (``full``: ``{}``)."""
    return dict(_load(str(Path(folder).resolve())))


def ablation_of(options: Mapping[str, Any] | None, folder: str | Path = ABLATION_DIR
                ) -> str | None:
    """The ablations whose every option ``options`` has at the ablation's value, joined by
    ``+`` (``"no_local_critics"``); None for the full method or without options. An option a
    run does not have (MADDPG has no ``use_local_critics``) never matches."""
    if not options:
        return None
    names = [name for name, sets in ablations(folder).items()
             if sets and all(k in options and options[k] == v and
                             isinstance(options[k], bool) == isinstance(v, bool)
                             for k, v in sets.items())]
    return "+".join(names) or None

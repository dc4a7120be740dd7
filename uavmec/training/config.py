"""Typed configs of the learners and the learning options, registered with Hydra.

Three parts make a learned run's options, each a Hydra config group whose YAML holds the
values and whose dataclass here holds the types (a typo or a value of the wrong type is
refused by Hydra, naming the key):

* ``algo`` — the algorithm's own options: ``conf/algo/<name>.yaml`` on :class:`FRLConfig`
  or :class:`MADDPGConfig` (registered as ``algo/<name>_schema``);
* ``learning`` — the SPEC §10b learning options, the same keys for both algorithms:
  ``conf/learning/{paper,paper_prior,cpu,cpu_prior}.yaml`` on :class:`LearningConfig`
  (``learning/schema``), chosen by the profile's defaults list or ``learning=…``;
* ``profile`` — budget and sizes (``conf/profile/*.yaml``).

Every key has one value in one place, the YAML; :func:`options_of` merges ``algo`` and
``learning`` into the options a run ran with (what records and ``metrics.json`` state).
Adding an algorithm: a dataclass, a YAML and one :func:`register_algorithm` call
(``docs/guides/add-an-algorithm.md``); an algorithm that reads learning options of its own
(FRL: ``use_local_critics``, ``federation_init``) declares them there (``learning_keys``),
and the runs of the other algorithms do not state them.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf

from uavmec import registry as _registry

__all__ = ["LearningConfig", "MADDPGConfig", "FRLConfig", "ALGORITHMS", "AlgorithmEntry",
           "register_algorithm", "is_learned", "import_user_modules", "LEARNING_KEYS", "FRL_LEARNING_KEYS", "ENV_SIDE_KEYS",
           "options_of", "yaml_values", "CONF_DIR"]

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"


@dataclass
class LearningConfig:
    """SPEC §10b learning options (``conf/learning/*.yaml``; meanings in
    ``docs/configuration.md``). ``env`` for ``uav_reward`` means: as the env config says."""

    name: str
    uav_reward: str
    gamma: float
    actor_lr: float
    action_reg: float
    n_step: int
    reward_centering: bool
    critic_layernorm: bool
    critic_move_features: bool
    critic_arch: str
    critic_afterstate: bool
    target_update: str
    critic_warmup: int
    policy_delay: int     # the same for every algorithm: equal actor updates
    score_head: str
    move_head: str
    bs_head: str          # mlp | shared (one head per UAV for the BS's scores and CPU weights)
    prior: str
    prior_scale: float
    learn: Any            # "all" or a list of action parts
    score_centring: bool
    prefill_greedy: int
    prefill_random: int
    shaping: str          # none | coverage: the training env's reward-shaping transform
    shaping_scale: float
    validation_every: int     # model selection by validation episodes; 0 = the last actors
    validation_episodes: int
    use_local_critics: bool   # FRL only
    federation_init: str      # FRL only


@dataclass
class MADDPGConfig:
    """MADDPG's own options (``conf/algo/maddpg.yaml``)."""

    name: str
    critic_lr: float
    max_grad_norm: Optional[float]
    compile_update: bool


@dataclass
class FRLConfig:
    """FRL's own options (``conf/algo/frl.yaml``)."""

    name: str
    critic_lr: float
    federation_every: Optional[int]
    federation_weight: float
    policy_noise: float
    noise_clip: float
    twin_global: bool
    max_grad_norm: Optional[float]
    compile_update: bool


@dataclass
class AlgorithmEntry:
    """One learned algorithm of the registry: the types of its own options, the YAML of
    their values, and the function that builds its loss (set by the module that defines
    it; :func:`uavmec.training.learner.make_learner` calls it)."""

    config: type | None
    yaml: Path
    build: Any = None
    learning_keys: tuple[str, ...] = ()
    """Learning options only this algorithm reads (of :data:`LEARNING_KEYS`): the options of
    every other algorithm's runs leave them out (:func:`options_of`)."""


ALGORITHMS: dict[str, AlgorithmEntry] = _registry.ALGORITHMS
"""The learned algorithms by name: the one policy registry's (:mod:`uavmec.registry`), filled by
:func:`register_algorithm`."""

LEARNING_KEYS = tuple(f.name for f in dataclasses.fields(LearningConfig) if f.name != "name")
"""The learning options (keys of ``conf/learning/*.yaml`` but ``name``)."""
FRL_LEARNING_KEYS = ("use_local_critics", "federation_init")
"""Learning options of FRL's structure: FRL's ``learning_keys`` (not options of the others)."""
ENV_SIDE_KEYS = ("uav_reward", "shaping", "shaping_scale")
"""Learning options that act on the training env, not on the learner: its reward and its
reward-shaping transform."""


def register_algorithm(name: str, config: type | None = None, *, build: Any = None,
                       yaml: str | Path | None = None,
                       learning_keys: tuple[str, ...] | None = None) -> None:
    """Add (or update) learned algorithm ``name`` in the registry.

    ``config``: the dataclass of its own options' types, stored as Hydra's
    ``algo/<name>_schema`` (a YAML may name it in its defaults list); ``yaml``: the file of
    their values (default ``conf/algo/<name>.yaml``), which also gives ``make_learner`` its
    defaults; ``build(env_cfg, net, hp, common) -> (loss, federation or None)``: its loss
    (``docs/guides/add-an-algorithm.md``); ``learning_keys``: the learning options (of
    :data:`LEARNING_KEYS`) only this algorithm reads, left out of the other algorithms' runs
    (:func:`options_of`; default none). Keywords left out keep what was registered."""
    old = ALGORITHMS.get(name)
    if learning_keys is not None:
        learning_keys = tuple(str(k) for k in learning_keys)
        unknown = [k for k in learning_keys if k not in LEARNING_KEYS]
        if unknown:
            raise ValueError(f"`learning_keys` of {name!r}: {unknown[0]!r} is not a learning "
                             f"option; valid: {', '.join(LEARNING_KEYS)}")
    entry = AlgorithmEntry(
        config=config if config is not None else (old.config if old else None),
        yaml=Path(yaml) if yaml is not None else (old.yaml if old else
                                                  CONF_DIR / "algo" / f"{name}.yaml"),
        build=build if build is not None else (old.build if old else None),
        learning_keys=learning_keys if learning_keys is not None else (
            old.learning_keys if old else ()))
    _registry.add_algorithm(name, entry)  # refuses a heuristic's name
    if config is not None:
        ConfigStore.instance().store(group="algo", name=f"{name}_schema", node=config)


def import_user_modules(paths: Any) -> list[str]:
    """Import each of ``paths`` (a module name, or a ``.py`` file, relative to the working
    directory) once, so that an algorithm it defines registers itself before a run is built
    (the ``imports`` key of ``conf/train.yaml`` and ``conf/sweep.yaml``). Returns their names."""
    import importlib
    import importlib.util
    import sys

    names = []
    for item in list(paths or ()):
        item = str(item)
        if item.endswith(".py"):
            path = Path(item).resolve()
            name = f"uavmec_user_{path.stem}"
            if name not in sys.modules:
                spec = importlib.util.spec_from_file_location(name, path)
                if spec is None or spec.loader is None or not path.is_file():
                    raise ValueError(f"`imports`: no Python file at {path}")
                module = importlib.util.module_from_spec(spec)
                sys.modules[name] = module
                spec.loader.exec_module(module)
        else:
            name = item
            importlib.import_module(name)
        names.append(name)
    return names


def is_learned(name: str) -> bool:
    """Whether ``name`` is a registered learned algorithm (:func:`uavmec.registry.kind_of`)."""
    return _registry.kind_of(name) == "learned"


ConfigStore.instance().store(group="learning", name="schema", node=LearningConfig,
                             package="learning")
register_algorithm("maddpg", MADDPGConfig)
# the builders are attached by uavmec.training.learner; FRL's learning keys are declared here
# only, so that options_of leaves them out of MADDPG's options also without the learner (run keys)
register_algorithm("frl", FRLConfig, learning_keys=FRL_LEARNING_KEYS)


@functools.cache
def _yaml(group: str, name: str) -> dict[str, Any]:
    """``conf/<group>/<name>.yaml`` composed with the defaults it names in its own group."""
    node = OmegaConf.to_container(OmegaConf.load(CONF_DIR / group / f"{name}.yaml"))
    out: dict[str, Any] = {}
    for item in node.pop("defaults", []):
        if isinstance(item, str) and item not in ("_self_",) and not item.endswith(
                ("schema",)):
            out.update(_yaml(group, item))
    out.update(node)
    return out


@functools.cache
def _parsed_yaml(path: Path) -> dict[str, Any]:
    """The YAML file at ``path`` (absolute), parsed once per path: callers copy it."""
    return OmegaConf.to_container(OmegaConf.load(path))


def yaml_values(group: str, name: str) -> dict[str, Any]:
    """The values of ``conf/<group>/<name>.yaml`` (what Hydra composes for ``<group>=<name>``;
    for ``algo``, the registered algorithm's YAML), a copy."""
    if group == "algo" and name in ALGORITHMS:
        node = copy.deepcopy(_parsed_yaml(Path(ALGORITHMS[name].yaml).resolve()))
        node.pop("defaults", None)
        return node
    return dict(_yaml(group, name))


def options_of(algo: Mapping[str, Any], learning: Mapping[str, Any]) -> dict[str, Any]:
    """The options a learned run is built from: ``algo``'s own and ``learning``'s, merged
    (``learning``'s ``name`` dropped, and the ``learning_keys`` another registered algorithm
    declares, such as FRL's structure keys, unless this algorithm declares them too)."""
    name = str(algo.get("name"))
    entry = ALGORITHMS.get(name)
    own = set(entry.learning_keys) if entry is not None else set()
    others = {key for other, e in ALGORITHMS.items() if other != name
              for key in e.learning_keys} - own
    out = dict(algo)
    for key, value in learning.items():
        if key == "name" or key in others:
            continue
        if key in out:
            raise ValueError(f"`{key}` is set by both `algo` and `learning`")
        out[key] = value
    return out

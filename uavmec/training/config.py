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
(``docs/guides/add-an-algorithm.md``).
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf

__all__ = ["LearningConfig", "MADDPGConfig", "FRLConfig", "ALGORITHM_CONFIGS",
           "register_algorithm", "LEARNING_KEYS", "FRL_LEARNING_KEYS", "ENV_SIDE_KEYS",
           "options_of", "yaml_values", "CONF_DIR"]

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"


@dataclass
class LearningConfig:
    """SPEC §10b learning options (``conf/learning/*.yaml``; meanings in
    ``docs/configuration.md``). ``env`` for ``uav_reward``, ``shaping`` or ``shaping_scale``
    means: as the env config says."""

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
    score_head: str
    move_head: str
    prior: str
    prior_scale: float
    learn: Any            # "all" or a list of action parts
    score_centring: bool
    prefill_greedy: int
    prefill_random: int
    shaping: str
    shaping_scale: Any    # "env" or a number
    use_local_critics: bool   # FRL only
    federation_init: str      # FRL only


@dataclass
class MADDPGConfig:
    """MADDPG's own options (``conf/algo/maddpg.yaml``)."""

    name: str
    critic_lr: float
    policy_delay: int
    max_grad_norm: Optional[float]
    compile_update: bool


@dataclass
class FRLConfig:
    """FRL's own options (``conf/algo/frl.yaml``)."""

    name: str
    critic_lr: float
    policy_delay: int
    federation_every: Optional[int]
    federation_weight: float
    policy_noise: float
    noise_clip: float
    twin_global: bool
    max_grad_norm: Optional[float]
    compile_update: bool


ALGORITHM_CONFIGS: dict[str, type] = {}
"""Learned algorithms by name, with their config dataclass."""

LEARNING_KEYS = tuple(f.name for f in dataclasses.fields(LearningConfig) if f.name != "name")
"""The learning options (keys of ``conf/learning/*.yaml`` but ``name``)."""
FRL_LEARNING_KEYS = ("use_local_critics", "federation_init")
"""Learning options of FRL's structure: not options of the other algorithms."""
ENV_SIDE_KEYS = ("uav_reward", "shaping", "shaping_scale")
"""Learning options that act on the training env, not on the learner."""


def register_algorithm(name: str, config: type) -> None:
    """Register a learned algorithm's config dataclass (as Hydra's ``algo/<name>_schema``)."""
    ALGORITHM_CONFIGS[name] = config
    ConfigStore.instance().store(group="algo", name=f"{name}_schema", node=config)


ConfigStore.instance().store(group="learning", name="schema", node=LearningConfig,
                             package="learning")
register_algorithm("maddpg", MADDPGConfig)
register_algorithm("frl", FRLConfig)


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


def yaml_values(group: str, name: str) -> dict[str, Any]:
    """The values of ``conf/<group>/<name>.yaml`` (what Hydra composes for ``<group>=<name>``),
    a copy."""
    return dict(_yaml(group, name))


def options_of(algo: Mapping[str, Any], learning: Mapping[str, Any]) -> dict[str, Any]:
    """The options a learned run is built from: ``algo``'s own and ``learning``'s, merged
    (``learning``'s ``name`` dropped; FRL's structure keys only for FRL)."""
    name = str(algo.get("name"))
    out = dict(algo)
    for key, value in learning.items():
        if key == "name" or (key in FRL_LEARNING_KEYS and name != "frl"):
            continue
        if key in out:
            raise ValueError(f"`{key}` is set by both `algo` and `learning`")
        out[key] = value
    return out

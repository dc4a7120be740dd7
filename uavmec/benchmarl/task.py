"""The BenchMARL task: :class:`UavmecTask` (one member per scenario of ``conf/env``) and its
:class:`UavmecClass`, which builds a batched :class:`~uavmec.env.two_hop.TwoHopAoIEnv`.

A task's config is every :class:`~uavmec.env.config.EnvConfig` key (the scenario's values,
from the project's ``conf/env/<scenario>.yaml``) plus the env's constructor options of
:data:`ENV_OPTIONS` (``compile_slot``: the C++ kernel, the same episodes as eager; ``rng``).
BenchMARL sees:

* groups ``uav`` (M agents) and ``bs`` (1 agent), read from ``env.group_map``;
* observations ``(group, "observation")``; actions ``(group, "action")`` in [−1, 1],
  continuous only (BenchMARL's discrete-action algorithms, IQL/VDN/QMIX, refuse the task);
* the compact global state ``"state"`` as ``state_spec``: MAPPO's, MADDPG's and MASAC's
  centralised critics read it;
* the env's ``"info"`` at the root: BenchMARL logs every entry of a collected batch as
  ``collection/info/<key>`` (``aoi_bs``, ``aoi_uav``, ``delivered``, …); the evaluation on
  the project's episodes is :class:`uavmec.benchmarl.evaluation.AoIEvaluation`.
"""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from typing import Any, Callable, Optional

from benchmarl.environments import Task, TaskClass
from omegaconf import OmegaConf
from torchrl.data import Composite
from torchrl.envs import EnvBase

from uavmec.cli import CONF_DIR
from uavmec.env.config import ConfigError, EnvConfig
from uavmec.env.two_hop import TwoHopAoIEnv

ENV_NAME = "uavmec"
"""The BenchMARL environment name: tasks are ``uavmec/<scenario>``."""
SCENARIOS = ("paper", "ofdma", "relay_only")
"""The project's scenarios (``conf/env/<name>.yaml``), one task each."""
ENV_OPTIONS: dict[str, Any] = {"compile_slot": False, "rng": "torch"}
"""Task options that are :class:`TwoHopAoIEnv` constructor arguments, not scenario keys,
with their defaults (see :class:`~uavmec.env.two_hop.TwoHopAoIEnv`)."""
ENV_KEYS = tuple(f.name for f in dataclasses.fields(EnvConfig))


def _env_yaml(name: str, conf_dir: Path) -> dict[str, Any]:
    """``conf/env/<name>.yaml`` with its ``defaults`` list (``- paper``, ``_self_``) applied."""
    path = conf_dir / "env" / f"{name}.yaml"
    if not path.is_file():
        raise ConfigError("task", f"no scenario file {path}")
    node = OmegaConf.to_container(OmegaConf.load(path), resolve=True)
    merged: dict[str, Any] = {}
    own_last = True
    for entry in node.pop("defaults", []) or []:
        if entry == "_self_":
            own_last = False
            merged.update(node)
        else:
            merged.update(_env_yaml(str(entry), conf_dir))
    if own_last:
        merged.update(node)
    return merged


def scenario_config(name: str, conf_dir: str | Path = CONF_DIR) -> dict[str, Any]:
    """The task config of scenario ``name``: every :class:`EnvConfig` key at the scenario's
    value (validated) plus :data:`ENV_OPTIONS` at their defaults."""
    cfg = EnvConfig.from_dict(_env_yaml(name, Path(conf_dir)))
    return {**cfg.to_dict(), **ENV_OPTIONS}


def env_config_of(config: dict[str, Any]) -> EnvConfig:
    """The validated :class:`EnvConfig` of a task config; a bad or unknown key is refused
    as a :class:`ConfigError` naming ``task.<key>``."""
    values = {k: v for k, v in config.items() if k not in ENV_OPTIONS}
    try:
        return EnvConfig.from_dict(values)
    except ConfigError as err:
        raise ConfigError(f"task.{err.key}", str(err).split(": ", 1)[1]) from None


class UavmecClass(TaskClass):
    """A BenchMARL task of the two-hop AoI environment (module docstring)."""

    def env_config(self) -> EnvConfig:
        """This task's scenario as a validated :class:`EnvConfig`."""
        return env_config_of(self.config)

    def env_options(self) -> dict[str, Any]:
        """The :data:`ENV_OPTIONS` of this task (defaults filled in)."""
        return {k: self.config.get(k, v) for k, v in ENV_OPTIONS.items()}

    def get_env_fun(self, num_envs: int, continuous_actions: bool, seed: Optional[int],
                    device: Any) -> Callable[[], EnvBase]:
        cfg, options = self.env_config(), copy.deepcopy(self.env_options())
        return lambda: TwoHopAoIEnv(cfg, batch_size=(num_envs,), seed=seed, device=device,
                                    **options)

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return False

    def has_render(self, env: EnvBase) -> bool:
        return False

    def max_steps(self, env: EnvBase) -> int:
        return self.env_config().episode_slots

    def group_map(self, env: EnvBase) -> dict[str, list[str]]:
        return env.group_map

    def observation_spec(self, env: EnvBase) -> Composite:
        spec = env.full_observation_spec_unbatched
        return Composite({group: Composite(observation=spec[group, "observation"].clone(),
                                           shape=spec[group].shape, device=spec.device)
                          for group in self.group_map(env)}, device=spec.device)

    def state_spec(self, env: EnvBase) -> Optional[Composite]:
        spec = env.full_observation_spec_unbatched
        return Composite(state=spec["state"].clone(), device=spec.device)

    def info_spec(self, env: EnvBase) -> Optional[Composite]:
        return None  # the info is the env's, at the root (module docstring)

    def action_mask_spec(self, env: EnvBase) -> Optional[Composite]:
        return None

    def action_spec(self, env: EnvBase) -> Composite:
        return env.full_action_spec_unbatched

    @staticmethod
    def env_name() -> str:
        return ENV_NAME


class UavmecTask(Task):
    """The tasks ``uavmec/paper``, ``uavmec/ofdma``, ``uavmec/relay_only``.

    ``UavmecTask.PAPER.get_task()`` is the scenario's config (:func:`scenario_config`);
    ``get_task({...})`` takes any config, missing keys at their :class:`EnvConfig` default.
    """

    PAPER = None
    OFDMA = None
    RELAY_ONLY = None

    @staticmethod
    def associated_class() -> type[UavmecClass]:
        return UavmecClass

    def get_from_yaml(self, path: Optional[str] = None) -> UavmecClass:
        if path is None:
            return self.get_task(scenario_config(self.name.lower()))
        return self.get_task(OmegaConf.to_container(OmegaConf.load(path), resolve=True))


def register() -> None:
    """Make the tasks known to BenchMARL (``benchmarl.environments.task_config_registry``,
    what its ``load_task_config_from_hydra`` looks up) and to Hydra (ConfigStore nodes
    ``task/uavmec/<scenario>``, what ``task=uavmec/<scenario>`` selects). Idempotent."""
    from benchmarl.environments import task_config_registry
    from hydra.core.config_store import ConfigStore

    store = ConfigStore.instance()
    for member in UavmecTask:
        name = member.name.lower()
        task_config_registry[f"{ENV_NAME}/{name}"] = member
        store.store(group=f"task/{ENV_NAME}", name=name, node=scenario_config(name))

"""Actors: one MLP per UAV (batched, own parameters) and one for the BS (SPEC §10).

Also holds :class:`NetworkConfig`, the hidden sizes of every network, since the
actors and critics share it.

Every UAV has its **own** parameters: ``MultiAgentMLP(share_params=False)``
stacks them along a leading agent dim (each leaf ``[M, ...]``), which is what
federation (:mod:`uavmec.objectives.federation`) mixes. Outputs pass a ``tanh``
so actions lie in ``[-1, 1]`` as the env's action specs require (SPEC §9).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping

import torch
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.modules import MultiAgentMLP

from uavmec.env.config import EnvConfig

ACTIVATIONS: dict[str, type[nn.Module]] = {
    "relu": nn.ReLU, "tanh": nn.Tanh, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU,
}
"""Hidden activations by config name."""


@dataclass(frozen=True)
class NetworkConfig:
    """Hidden sizes (units per layer, input to output) and the hidden activation.

    ``global_critic_hidden`` is also used by MADDPG's centralised critics, which
    see the same input ``(s, a_all)`` as FRL's global critics.

    Examples:
        >>> NetworkConfig.preset("paper").actor_hidden
        (2048, 1024, 512)
        >>> NetworkConfig(actor_hidden=(32, 32)).actor_hidden
        (32, 32)
    """

    actor_hidden: tuple[int, ...] = (2048, 1024, 512)
    local_critic_hidden: tuple[int, ...] = (1024, 512)
    global_critic_hidden: tuple[int, ...] = (2048, 1024)
    activation: str = "relu"

    def __post_init__(self) -> None:
        for name in ("actor_hidden", "local_critic_hidden", "global_critic_hidden"):
            sizes = tuple(int(s) for s in getattr(self, name))
            if not sizes or any(s < 1 for s in sizes):
                raise ValueError(f"NetworkConfig.{name} must be a non-empty list of sizes ≥ 1, "
                                 f"got {getattr(self, name)!r}")
            object.__setattr__(self, name, sizes)
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"NetworkConfig.activation must be one of {sorted(ACTIVATIONS)}, "
                             f"got {self.activation!r}")

    @property
    def activation_class(self) -> type[nn.Module]:
        """The ``nn.Module`` class of :attr:`activation`."""
        return ACTIVATIONS[self.activation]

    @classmethod
    def preset(cls, name: str) -> "NetworkConfig":
        """``"paper"`` (SPEC §10) or ``"quick"`` (small nets for a 2-core CPU)."""
        try:
            return NETWORK_PRESETS[name]
        except KeyError:
            raise ValueError(
                f"unknown network preset {name!r}; choices: {sorted(NETWORK_PRESETS)}"
            ) from None

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> "NetworkConfig":
        """Build from a mapping (e.g. a Hydra node); unknown keys are refused by name."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - names)
        if unknown:
            raise ValueError(f"unknown NetworkConfig key {unknown[0]!r}; valid keys: {sorted(names)}")
        return cls(**dict(values))


NETWORK_PRESETS: dict[str, NetworkConfig] = {
    "paper": NetworkConfig(),
    "quick": NetworkConfig(actor_hidden=(64, 64), local_critic_hidden=(64, 64),
                           global_critic_hidden=(128, 128)),
}
"""Named network presets: ``paper`` (SPEC §10) and ``quick``."""


def _tanh_mlp(*, n_in: int, n_out: int, n_agents: int, hidden: tuple[int, ...],
              activation: type[nn.Module], device: torch.device | str | None) -> nn.Module:
    """``n_agents`` independent MLPs ``[*, n_agents, n_in] -> [*, n_agents, n_out]`` in [-1, 1]."""
    mlp = MultiAgentMLP(
        n_agent_inputs=n_in, n_agent_outputs=n_out, n_agents=n_agents,
        centralized=False, share_params=False, depth=len(hidden), num_cells=list(hidden),
        activation_class=activation, device=device,
    )
    return nn.Sequential(mlp, nn.Tanh())


def make_uav_actor(env_cfg: EnvConfig, *, net: NetworkConfig,
                   device: torch.device | str | None = None) -> TensorDictModule:
    """μ_m(o_m) for all M UAVs: ``("uav","observation") [*,M,O_U] -> ("uav","action") [*,M,A_U]``.

    Examples:
        >>> cfg = EnvConfig(num_uavs=3, num_devices=4, hop2_subcarriers=2)
        >>> actor = make_uav_actor(cfg, net=NetworkConfig(actor_hidden=(8,)))
        >>> actor.out_keys
        [('uav', 'action')]
    """
    module = _tanh_mlp(n_in=env_cfg.uav_obs_dim, n_out=env_cfg.uav_action_dim,
                       n_agents=env_cfg.num_uavs, hidden=net.actor_hidden,
                       activation=net.activation_class, device=device)
    return TensorDictModule(module, in_keys=[("uav", "observation")], out_keys=[("uav", "action")])


def make_bs_actor(env_cfg: EnvConfig, *, net: NetworkConfig,
                  device: torch.device | str | None = None) -> TensorDictModule:
    """μ_BS(o_BS): ``("bs","observation") [*,1,O_B] -> ("bs","action") [*,1,A_B]``."""
    module = _tanh_mlp(n_in=env_cfg.bs_obs_dim, n_out=env_cfg.bs_action_dim, n_agents=1,
                       hidden=net.actor_hidden, activation=net.activation_class, device=device)
    return TensorDictModule(module, in_keys=[("bs", "observation")], out_keys=[("bs", "action")])


def make_joint_policy(uav_actor: TensorDictModule, bs_actor: TensorDictModule) -> TensorDictSequential:
    """The decentralised joint policy (both groups) used as the collector policy.

    The returned sequence holds the very modules given (no copy), so an optimizer
    or federation step on their parameters is seen by the collector at once.
    Exploration noise is added on top of it by the training loop.
    """
    return TensorDictSequential(uav_actor, bs_actor)


def make_actors(env_cfg: EnvConfig, *, net: NetworkConfig,
                device: torch.device | str | None = None
                ) -> tuple[TensorDictModule, TensorDictModule]:
    """``(uav_actor, bs_actor)`` freshly initialised."""
    return (make_uav_actor(env_cfg, net=net, device=device),
            make_bs_actor(env_cfg, net=net, device=device))

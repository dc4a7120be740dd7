"""Critics of MADDPG and FRL (SPEC §10), each agent with its own parameters.

Key layout (written by the losses into a scratch TensorDict, batch ``[N]``):

* centralised critics (MADDPG), one per agent, ``Q_i(s, a_all)``:
  ``(g,"critic_state") [N,n_g,S]`` and ``(g,"joint_action") [N,n_g,A_all]`` ->
  ``(g,"state_action_value") [N,n_g,1]`` for group ``g`` in {uav, bs}
  (``n_uav = M``, ``n_bs = 1``). Row ``i`` is agent ``i``'s own input, so the
  actor loss can hand each critic a joint action with only its own slot replaced.
* global critic (FRL), ``Q^g(s, a_all)``: ``"state" [*,S]`` and ``"joint_action"
  [*,A_all]`` -> ``"global_value" [*,1]``; any leading dims. Twins are two such
  modules, independently initialised, stacked by the loss.
* local critics (FRL), ``Q_i(o_i, a_i)``: ``(g,"observation")``, ``(g,"action")``
  -> ``(g,"local_value") [N,n_g,1]``.

``A_all = M·A_U + A_B``: the UAV actions flattened in agent order, then the BS
action (:func:`joint_action_dim`).
"""

from __future__ import annotations

import torch
from torch import nn
from tensordict.nn import TensorDictModule
from torchrl.modules import MLP

from uavmec.env.config import EnvConfig
from uavmec.models.actors import NetworkConfig
from uavmec.models.device_critic import DeviceCritic, LocalDeviceCritic
from uavmec.models.move_features import WithMoveFeatures, global_feature_dim, local_feature_dim
from uavmec.models.stacked import StackedMLP

GROUPS: tuple[str, str] = ("uav", "bs")
"""Agent groups in joint-action order."""


def joint_action_dim(env_cfg: EnvConfig) -> int:
    """``A_all = M·A_U + A_B``."""
    return env_cfg.num_uavs * env_cfg.uav_action_dim + env_cfg.bs_action_dim


def _group_sizes(env_cfg: EnvConfig) -> dict[str, tuple[int, int, int]]:
    """``group -> (n_agents, obs_dim, action_dim)``."""
    return {"uav": (env_cfg.num_uavs, env_cfg.uav_obs_dim, env_cfg.uav_action_dim),
            "bs": (1, env_cfg.bs_obs_dim, env_cfg.bs_action_dim)}


def _norm(hidden: tuple[int, ...], layernorm: bool) -> dict:
    """MLP keyword arguments for a LayerNorm after every hidden layer (SPEC §10b), or none."""
    if not layernorm:
        return {}
    return {"norm_class": nn.LayerNorm, "norm_kwargs": [{"normalized_shape": h} for h in hidden]}


def _multi_mlp(*, n_in: int, n_agents: int, hidden: tuple[int, ...], net: NetworkConfig,
               device: torch.device | str | None, layernorm: bool = False) -> StackedMLP:
    """One critic per agent (own parameters, stacked on a leading agent dim), scalar output."""
    return StackedMLP(n_agents, n_in, 1, hidden=hidden, activation_class=net.activation_class,
                      layernorm=layernorm, device=device)


CRITIC_ARCHS: tuple[str, ...] = ("mlp", "device", "device_select")
"""``algo.critic_arch``: an MLP on the flat input, or decomposed over devices (``device_select``:
plus the soft hop-1 selection features, :mod:`uavmec.models.device_critic`)."""


def _device_hidden(net: NetworkConfig) -> tuple[int, ...]:
    """Hidden sizes of the per-device MLP: the global critic's, capped at 64 units."""
    return tuple(min(h, 64) for h in net.global_critic_hidden)


def make_central_critic(env_cfg: EnvConfig, group: str, *, net: NetworkConfig,
                        device: torch.device | str | None = None,
                        layernorm: bool = False, move_features: bool = False,
                        afterstate: bool = False, arch: str = "mlp") -> TensorDictModule:
    """MADDPG ``Q_i(s, a_1..a_N)`` for every agent of ``group`` (hidden: ``global_critic_hidden``).

    ``move_features``: the critic also sees :func:`~uavmec.models.move_features.global_move_features`.
    """
    n_agents = _group_sizes(env_cfg)[group][0]
    keys = {"in_keys": [(group, "critic_state"), (group, "joint_action")],
            "out_keys": [(group, "state_action_value")]}
    if arch in ("device", "device_select"):
        weighting = "voronoi" if group == "uav" and env_cfg.uav_reward == "voronoi" else "mean"
        return TensorDictModule(DeviceCritic(env_cfg, n_agents=n_agents, hidden=_device_hidden(net),
                                             activation=net.activation_class, weighting=weighting,
                                             select=arch == "device_select", device=device),
                                **keys)
    extra = global_feature_dim(env_cfg) if move_features else 0
    module = _multi_mlp(n_in=env_cfg.state_dim + joint_action_dim(env_cfg) + extra,
                        n_agents=n_agents, hidden=net.global_critic_hidden, net=net,
                        device=device, layernorm=layernorm)
    if move_features or afterstate:
        module = WithMoveFeatures(module, env_cfg, "global", features=move_features,
                                  afterstate=afterstate)
    return TensorDictModule(module, in_keys=[(group, "critic_state"), (group, "joint_action")],
                            out_keys=[(group, "state_action_value")])


def make_local_critic(env_cfg: EnvConfig, group: str, *, net: NetworkConfig,
                      device: torch.device | str | None = None,
                      layernorm: bool = False, move_features: bool = False,
                      afterstate: bool = False, arch: str = "mlp") -> TensorDictModule:
    """FRL ``Q_i(o_i, a_i)`` for every agent of ``group`` (hidden: ``local_critic_hidden``).

    ``move_features`` (UAV group only; the BS does not move): the critic also sees
    :func:`~uavmec.models.move_features.local_move_features`.
    """
    n_agents, obs_dim, act_dim = _group_sizes(env_cfg)[group]
    if arch in ("device", "device_select") and group == "uav":
        return TensorDictModule(LocalDeviceCritic(env_cfg, hidden=_device_hidden(net),
                                                  activation=net.activation_class, device=device),
                                in_keys=[(group, "observation"), (group, "action")],
                                out_keys=[(group, "local_value")])
    move_features = move_features and group == "uav"
    afterstate = afterstate and group == "uav"
    extra = local_feature_dim(env_cfg) if move_features else 0
    module = _multi_mlp(n_in=obs_dim + act_dim + extra, n_agents=n_agents,
                        hidden=net.local_critic_hidden, net=net, device=device,
                        layernorm=layernorm)
    if move_features or afterstate:
        module = WithMoveFeatures(module, env_cfg, "local", features=move_features,
                                  afterstate=afterstate)
    return TensorDictModule(module, in_keys=[(group, "observation"), (group, "action")],
                            out_keys=[(group, "local_value")])


def make_global_critic(env_cfg: EnvConfig, *, net: NetworkConfig,
                       device: torch.device | str | None = None,
                       layernorm: bool = False, move_features: bool = False,
                       afterstate: bool = False, arch: str = "mlp") -> TensorDictModule:
    """FRL ``Q^g(s, a_all)``, one network; call twice for twin critics."""
    if arch in ("device", "device_select"):
        return TensorDictModule(DeviceCritic(env_cfg, n_agents=1, hidden=_device_hidden(net),
                                             activation=net.activation_class, rows=False,
                                             select=arch == "device_select", device=device),
                                in_keys=["state", "joint_action"], out_keys=["global_value"])
    extra = global_feature_dim(env_cfg) if move_features else 0
    module = MLP(in_features=env_cfg.state_dim + joint_action_dim(env_cfg) + extra, out_features=1,
                 depth=len(net.global_critic_hidden), num_cells=list(net.global_critic_hidden),
                 activation_class=net.activation_class, device=device,
                 **_norm(net.global_critic_hidden, layernorm))
    if move_features or afterstate:
        module = WithMoveFeatures(module, env_cfg, "global", features=move_features,
                                  afterstate=afterstate)
    return TensorDictModule(module, in_keys=["state", "joint_action"], out_keys=["global_value"])

"""MADDPG (Lowe et al. 2017) for the UAV and BS groups (SPEC §10, the baseline).

Agent ``i`` (M UAVs, then the BS) has an actor ``μ_i(o_i)`` and a centralised
critic ``Q_i(s, a_1..a_N)`` trained on its own reward (UAV ``r_m``, BS ``r_g``):

* critic: ``y_i = r_i + γ·(1 − terminated_i)·Q'_i(s', μ'(o'))``,
  loss ``Σ_i mean_N (Q_i(s, a) − y_i)²``;
* actor: ``Σ_i mean_N −Q_i(s, a_{−i}, μ_i(o_i))``, the other agents' actions taken
  from the batch, critic parameters detached (the critics get no actor gradient).

All M UAV critics are one ``StackedMLP`` (own parameters per agent): row ``i`` of its
input is agent ``i``'s own ``(s, joint action)``.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictParams
from torch import Tensor

from uavmec.env.config import EnvConfig
from uavmec.models import NetworkConfig, make_actors, make_central_critic
from uavmec.objectives.common import (
    TwoGroupLoss,
    _next,
    _unsqueeze_to,
    agent_sum_of_means,
    flat_joint_action,
    per_agent_joint_actions,
    squared_error_per_agent,
    td0_target,
)


class MADDPGLoss(TwoGroupLoss):
    """MADDPG losses for M UAV agents and one BS agent.

    Args (keyword-only):
        uav_actor: ``("uav","observation") -> ("uav","action")``, M stacked MLPs.
        bs_actor: ``("bs","observation") -> ("bs","action")``.
        uav_critic: centralised critics of the UAVs (:func:`~uavmec.models.make_central_critic`).
        bs_critic: centralised critic of the BS.
        gamma: discount per slot.

    Examples:
        >>> cfg = EnvConfig(num_uavs=3, num_devices=4, hop2_subcarriers=2)
        >>> loss = MADDPGLoss.from_config(cfg, net=NetworkConfig.preset("quick"))
        >>> sorted(loss.critic_names)
        ['bs_critic', 'uav_critic']
    """

    uav_critic: TensorDictModule
    uav_critic_params: TensorDictParams
    target_uav_critic_params: TensorDictParams
    bs_critic: TensorDictModule
    bs_critic_params: TensorDictParams
    target_bs_critic_params: TensorDictParams

    def __init__(self, *, uav_actor: TensorDictModule, bs_actor: TensorDictModule,
                 uav_critic: TensorDictModule, bs_critic: TensorDictModule,
                 gamma: float = 0.99, reward_centering: bool = False) -> None:
        super().__init__(uav_actor=uav_actor, bs_actor=bs_actor, gamma=gamma,
                         reward_centering=reward_centering)
        self._add_network(uav_critic, "uav_critic")
        self._add_network(bs_critic, "bs_critic")

    @classmethod
    def from_config(cls, env_cfg: EnvConfig, *, net: NetworkConfig, gamma: float = 0.99,
                    device: torch.device | str | None = None, critic_layernorm: bool = False,
                    critic_move_features: bool = False, critic_afterstate: bool = False,
                    critic_arch: str = "mlp",
                    reward_centering: bool = False, **actor_options) -> "MADDPGLoss":
        """Build fresh networks sized for ``env_cfg`` and wrap them.

        ``actor_options`` go to :func:`~uavmec.models.make_actors` (``score_head``,
        ``prior``, ``prior_scale``, ``learn``).
        """
        uav_actor, bs_actor = make_actors(env_cfg, net=net, device=device, **actor_options)
        ln = {"layernorm": critic_layernorm, "move_features": critic_move_features,
              "afterstate": critic_afterstate, "arch": critic_arch}
        return cls(uav_actor=uav_actor, bs_actor=bs_actor,
                   uav_critic=make_central_critic(env_cfg, "uav", net=net, device=device, **ln),
                   bs_critic=make_central_critic(env_cfg, "bs", net=net, device=device, **ln),
                   gamma=gamma, reward_centering=reward_centering)

    # ----------------------------------------------------------- critics
    def central_q(self, group: str, params: TensorDictBase | list[Tensor], state: Tensor,
                  joint: Tensor) -> Tensor:
        """``Q_i(s, joint_i)`` for every agent ``i`` of ``group``.

        Args:
            group: ``"uav"`` or ``"bs"``.
            params: online, detached or target params of ``<group>_critic``.
            state: ``[N, S]``.
            joint: ``[N, n, A_all]``, row ``i`` for agent ``i`` (``n = M`` or 1).

        Returns:
            ``[N, n, 1]``.
        """
        n = joint.shape[-2]
        state_rows = state.unsqueeze(-2).expand(*state.shape[:-1], n, state.shape[-1])
        return self._call(f"{group}_critic", params, state_rows, joint)

    def target_values(self, tensordict: TensorDictBase) -> dict[str, Tensor]:
        """TD(0) targets ``y_i`` per group, ``{"uav": [N,M,1], "bs": [N,1,1]}`` (no grad)."""
        k = self.tensor_keys
        with torch.no_grad():
            uav_next, bs_next = self.target_policy_actions(tensordict)
            joint_next = flat_joint_action(uav_next, bs_next)
            next_state = tensordict.get(_next(k.state))
            out = {}
            for group, n in (("uav", uav_next.shape[-2]), ("bs", 1)):
                rows = joint_next.unsqueeze(-2).expand(*joint_next.shape[:-1], n,
                                                       joint_next.shape[-1])
                q_next = self.central_q(group, getattr(self, f"target_{group}_critic_params"),
                                        next_state, rows)
                reward, terminated = self._reward_terminated(tensordict, group)
                reward = self.centred_reward(tensordict, group, update=True, reward=reward)
                gk = _unsqueeze_to(self.discount(tensordict), reward.ndim)
                out[group] = td0_target(reward, terminated, q_next, gk)
        return out

    def critic_loss(self, tensordict: TensorDictBase) -> TensorDict:
        """``loss_critic = loss_critic_uav + loss_critic_bs``, each ``Σ_i mean_N (Q_i − y_i)²``."""
        targets = self.target_values(tensordict)
        uav_a, bs_a = self.batch_actions(tensordict)
        joint = flat_joint_action(uav_a, bs_a)
        state = tensordict.get(self.tensor_keys.state).detach()
        out: dict[str, Tensor] = {}
        for group, n in (("uav", uav_a.shape[-2]), ("bs", 1)):
            rows = joint.unsqueeze(-2).expand(*joint.shape[:-1], n, joint.shape[-1])
            q = self.central_q(group, getattr(self, f"{group}_critic_params"), state, rows)
            out[f"loss_critic_{group}"] = self.td_loss(q, targets[group])
            out[f"pred_value_{group}"] = q.detach().mean()
            out[f"target_value_{group}"] = targets[group].mean()
        out["loss_critic"] = out["loss_critic_uav"] + out["loss_critic_bs"]
        return TensorDict(out, batch_size=[])

    def td_loss(self, q: Tensor, target: Tensor) -> Tensor:
        """The critics' loss of their TD errors: ``Σ_i mean_N (Q_i − y_i)²`` (a subclass may
        change it: ``docs/examples/maddpg_huber.py``)."""
        return squared_error_per_agent(q, target)

    # ----------------------------------------------------------- actors
    def actor_terms(self, tensordict: TensorDictBase) -> dict[str, Tensor]:
        """``Q_i(s, a_{−i}, μ_i(o_i))`` with detached critic params: ``{"uav": [N,M,1], "bs": [N,1,1]}``."""
        uav_pi, bs_pi = self.online_actions(tensordict)
        uav_a, bs_a = self.batch_actions(tensordict)
        rows = per_agent_joint_actions(uav_a, bs_a, uav_pi, bs_pi)   # [N, M+1, A_all]
        m = uav_a.shape[-2]
        state = tensordict.get(self.tensor_keys.state).detach()
        return {
            "uav": self.central_q("uav", self.detached_leaves("uav_critic"), state,
                                  rows[..., :m, :]),
            "bs": self.central_q("bs", self.detached_leaves("bs_critic"), state, rows[..., m:, :]),
        }

    def actor_loss(self, tensordict: TensorDictBase) -> TensorDict:
        """``loss_actor = Σ_i mean_N −Q_i(s, a_{−i}, μ_i(o_i))`` over UAVs and the BS."""
        terms = self.actor_terms(tensordict)
        loss_uav = -agent_sum_of_means(terms["uav"])
        loss_bs = -agent_sum_of_means(terms["bs"])
        return TensorDict({"loss_actor": loss_uav + loss_bs, "loss_actor_uav": loss_uav,
                           "loss_actor_bs": loss_bs}, batch_size=[])

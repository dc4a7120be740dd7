"""FRL, the paper's method (SPEC §10): twin global critics + local critics + federation.

* **Global critics** ``Q^g_1, Q^g_2(s, a_all)`` on the BS reward ``r_g``:
  ``y_g = r_g + γ·(1 − terminated)·min_j Q^g'_j(s', ã')`` with target policy
  smoothing ``ã' = clip(μ'(o') + clip(N(0, σ), ±c), ±1)`` (σ = 0.2, c = 0.5).
* **Local critics** ``Q_i(o_i, a_i)``, one per agent (M UAVs on ``r_m``, the BS on
  ``r_g``): ``y_i = r_i + γ·(1 − terminated_i)·Q'_i(o'_i, μ'_i(o'_i))`` (no smoothing).
* **Actor** ``i`` minimises ``−Q^g_1(s, a_{−i}, μ_i(o_i)) − Q_i(o_i, μ_i(o_i))`` with
  the gradient flowing through **both** terms into ``μ_i``; the critics' parameters
  are detached in the actor loss (they get no actor gradient), the action is not.

Federation of the UAV actors (θ_m ← Σ_j Ω_mj θ_j) lives in
:mod:`uavmec.objectives.federation` and is scheduled by the learner.

Ablations: ``use_local_critics=False`` (no local critics built or trained; the
actor loss is the global term alone) and ``twin_global=False`` (one global
critic, no min).
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictParams
from torch import Tensor

from uavmec.env.config import EnvConfig
from uavmec.models import NetworkConfig, make_actors, make_global_critic, make_local_critic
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


class FRLLoss(TwoGroupLoss):
    """FRL losses (twin global critics, local critics, joint actor objective).

    Args (keyword-only):
        uav_actor, bs_actor: the actors (see :mod:`uavmec.models.actors`).
        global_critics: one or two independently initialised
            :func:`~uavmec.models.make_global_critic` modules (two = twin, min in
            the target); stacked on a leading dim of ``global_critic_params``.
        uav_local_critic, bs_local_critic: :func:`~uavmec.models.make_local_critic`
            modules, both or neither (neither = ``use_local_critics`` off).
        gamma: discount per slot.
        policy_noise: std σ of the target smoothing noise (action units, [-1, 1] scale).
        noise_clip: the noise is clipped to ±``noise_clip`` before it is added.

    Examples:
        >>> cfg = EnvConfig(num_uavs=3, num_devices=4, hop2_subcarriers=2)
        >>> loss = FRLLoss.from_config(cfg, net=NetworkConfig.preset("quick"))
        >>> loss.num_global_critics, loss.use_local_critics
        (2, True)
    """

    global_critic: TensorDictModule
    global_critic_params: TensorDictParams
    target_global_critic_params: TensorDictParams
    uav_local_critic: TensorDictModule
    uav_local_critic_params: TensorDictParams
    target_uav_local_critic_params: TensorDictParams
    bs_local_critic: TensorDictModule
    bs_local_critic_params: TensorDictParams
    target_bs_local_critic_params: TensorDictParams

    def __init__(self, *, uav_actor: TensorDictModule, bs_actor: TensorDictModule,
                 global_critics: list[TensorDictModule],
                 uav_local_critic: TensorDictModule | None = None,
                 bs_local_critic: TensorDictModule | None = None,
                 gamma: float = 0.99, policy_noise: float = 0.2, noise_clip: float = 0.5,
                 reward_centering: bool = False) -> None:
        super().__init__(uav_actor=uav_actor, bs_actor=bs_actor, gamma=gamma,
                         reward_centering=reward_centering)
        if len(global_critics) not in (1, 2):
            raise ValueError(f"global_critics must hold 1 or 2 modules, got {len(global_critics)}")
        if (uav_local_critic is None) != (bs_local_critic is None):
            raise ValueError("pass both uav_local_critic and bs_local_critic, or neither")
        if policy_noise < 0 or noise_clip < 0:
            raise ValueError(f"policy_noise and noise_clip must be ≥ 0, got {policy_noise}, "
                             f"{noise_clip}")
        self.policy_noise = float(policy_noise)
        self.noise_clip = float(noise_clip)
        self.num_global_critics = len(global_critics)
        self.use_local_critics = uav_local_critic is not None
        self._add_network(list(global_critics), "global_critic")
        if self.use_local_critics:
            self._add_network(uav_local_critic, "uav_local_critic")
            self._add_network(bs_local_critic, "bs_local_critic")

    @classmethod
    def from_config(cls, env_cfg: EnvConfig, *, net: NetworkConfig,
                    use_local_critics: bool = True, twin_global: bool = True,
                    gamma: float = 0.99, policy_noise: float = 0.2, noise_clip: float = 0.5,
                    device: torch.device | str | None = None, critic_layernorm: bool = False,
                    critic_move_features: bool = False, critic_afterstate: bool = False,
                    critic_arch: str = "mlp",
                    reward_centering: bool = False, **actor_options) -> "FRLLoss":
        """Build fresh networks sized for ``env_cfg`` (ablation flags included) and wrap them.

        ``actor_options`` go to :func:`~uavmec.models.make_actors` (``score_head``,
        ``prior``, ``prior_scale``, ``learn``).
        """
        uav_actor, bs_actor = make_actors(env_cfg, net=net, device=device, **actor_options)
        ln = {"layernorm": critic_layernorm, "move_features": critic_move_features,
              "afterstate": critic_afterstate, "arch": critic_arch}
        globals_ = [make_global_critic(env_cfg, net=net, device=device, **ln)
                    for _ in range(2 if twin_global else 1)]
        local = {}
        if use_local_critics:
            local = {f"{g}_local_critic": make_local_critic(env_cfg, g, net=net, device=device,
                                                            **ln)
                     for g in ("uav", "bs")}
        return cls(uav_actor=uav_actor, bs_actor=bs_actor, global_critics=globals_, **local,
                   gamma=gamma, policy_noise=policy_noise, noise_clip=noise_clip,
                   reward_centering=reward_centering)

    @property
    def twin_global(self) -> bool:
        """Whether the global target takes the min over two critics."""
        return self.num_global_critics == 2

    # ----------------------------------------------------------- critics
    def global_q(self, params: TensorDictBase, state: Tensor, joint: Tensor) -> Tensor:
        """``Q^g(s, a_all)`` for one global critic's ``params``; ``[*, S]``, ``[*, A_all]`` -> ``[*, 1]``."""
        module = self.global_critic
        td = TensorDict({module.in_keys[0]: state, module.in_keys[1]: joint},
                        batch_size=joint.shape[:-1])
        return self._call("global_critic", params, td).get(module.out_keys[0])

    def local_q(self, group: str, params: TensorDictBase, obs: Tensor, action: Tensor) -> Tensor:
        """``Q_i(o_i, a_i)`` for every agent of ``group``: ``[N, n, ·]`` -> ``[N, n, 1]``."""
        name = f"{group}_local_critic"
        module = getattr(self, name)
        td = TensorDict({module.in_keys[0]: obs, module.in_keys[1]: action},
                        batch_size=obs.shape[:-2])
        return self._call(name, params, td).get(module.out_keys[0])

    def smoothing_noise(self, action: Tensor) -> Tensor:
        """``clip(N(0, σ), ±c)`` shaped like ``action``."""
        return (torch.randn_like(action) * self.policy_noise).clamp(-self.noise_clip,
                                                                   self.noise_clip)

    def smoothed_target_actions(self, tensordict: TensorDictBase) -> tuple[Tensor, Tensor]:
        """``ã' = clip(μ'(o') + clip(N(0, σ), ±c), ±1)`` for both groups (no grad)."""
        uav_next, bs_next = self.target_policy_actions(tensordict)
        return ((uav_next + self.smoothing_noise(uav_next)).clamp(-1.0, 1.0),
                (bs_next + self.smoothing_noise(bs_next)).clamp(-1.0, 1.0))

    def global_target(self, tensordict: TensorDictBase) -> Tensor:
        """``y_g = r_g + γ·(1 − terminated)·min_j Q^g'_j(s', ã')``, ``[N, 1]`` (no grad).

        ``r_g`` and ``terminated`` are the BS group's (``("next","bs","reward")``,
        ``("next","bs","terminated")``).
        """
        with torch.no_grad():
            uav_next, bs_next = self.smoothed_target_actions(tensordict)
            joint_next = flat_joint_action(uav_next, bs_next)
            next_state = tensordict.get(_next(self.tensor_keys.state))
            q_next = torch.stack([self.global_q(p, next_state, joint_next)
                                  for p in self.target_global_critic_params.unbind(0)])
            q_next = q_next.min(0).values                                 # [N, 1]
            _, terminated = self._reward_terminated(tensordict, "bs")
            reward = self.centred_reward(tensordict, "bs", update=True)
            return td0_target(reward.reshape(q_next.shape), terminated.reshape(q_next.shape),
                              q_next, self.discount(tensordict))

    def local_targets(self, tensordict: TensorDictBase) -> dict[str, Tensor]:
        """``y_i = r_i + γ·(1 − terminated_i)·Q'_i(o'_i, μ'_i(o'_i))`` per group (no grad)."""
        k = self.tensor_keys
        with torch.no_grad():
            actions = dict(zip(("uav", "bs"), self.target_policy_actions(tensordict)))
            out = {}
            for group in ("uav", "bs"):
                obs_next = tensordict.get(_next(getattr(k, f"{group}_observation")))
                q_next = self.local_q(group, getattr(self, f"target_{group}_local_critic_params"),
                                      obs_next, actions[group])
                _, terminated = self._reward_terminated(tensordict, group)
                # the BS reward's r̄ was updated by the global target of this batch
                reward = self.centred_reward(tensordict, group, update=group == "uav")
                gk = _unsqueeze_to(self.discount(tensordict), reward.ndim)
                out[group] = td0_target(reward, terminated, q_next, gk)
        return out

    def critic_loss(self, tensordict: TensorDictBase) -> TensorDict:
        """``loss_critic = loss_global + loss_local_uav + loss_local_bs``.

        ``loss_global = Σ_j mean_N (Q^g_j(s, a) − y_g)²``; each local term is
        ``Σ_i mean_N (Q_i(o_i, a_i) − y_i)²``.
        """
        k = self.tensor_keys
        uav_a, bs_a = self.batch_actions(tensordict)
        joint = flat_joint_action(uav_a, bs_a)
        state = tensordict.get(k.state).detach()
        y_g = self.global_target(tensordict)
        q = torch.stack([self.global_q(p, state, joint)
                         for p in self.global_critic_params.unbind(0)])   # [J, N, 1]
        out: dict[str, Tensor] = {
            "loss_global": (q - y_g).pow(2).flatten(1).mean(1).sum(),
            "pred_value_global": q.detach().mean(),
            "target_value_global": y_g.mean(),
        }
        total = out["loss_global"]
        if self.use_local_critics:
            targets = self.local_targets(tensordict)
            for group, action in (("uav", uav_a), ("bs", bs_a)):
                obs = tensordict.get(getattr(k, f"{group}_observation")).detach()
                q_loc = self.local_q(group, getattr(self, f"{group}_local_critic_params"), obs,
                                     action)
                out[f"loss_local_{group}"] = squared_error_per_agent(q_loc, targets[group])
                out[f"target_value_local_{group}"] = targets[group].mean()
                total = total + out[f"loss_local_{group}"]
        out["loss_critic"] = total
        return TensorDict(out, batch_size=[])

    # ----------------------------------------------------------- actors
    def actor_terms(self, tensordict: TensorDictBase) -> dict[str, Tensor]:
        """Per-agent Q values of the actor objective, ``[N, M+1]`` each (UAVs then BS).

        ``"global"``: ``Q^g_1(s, a_{−i}, μ_i(o_i))``; ``"local"`` (if used):
        ``Q_i(o_i, μ_i(o_i))``. Critic params are detached, actions are not.
        """
        k = self.tensor_keys
        uav_pi, bs_pi = self.online_actions(tensordict)
        uav_a, bs_a = self.batch_actions(tensordict)
        rows = per_agent_joint_actions(uav_a, bs_a, uav_pi, bs_pi)   # [N, M+1, A_all]
        state = tensordict.get(k.state).detach()
        state_rows = state.unsqueeze(-2).expand(*rows.shape[:-1], state.shape[-1])
        q1 = self.global_critic_params.detach()[0]
        out = {"global": self.global_q(q1, state_rows, rows).squeeze(-1)}
        if self.use_local_critics:
            local = [self.local_q(g, getattr(self, f"{g}_local_critic_params").detach(),
                                  tensordict.get(getattr(k, f"{g}_observation")).detach(), pi)
                     for g, pi in (("uav", uav_pi), ("bs", bs_pi))]
            out["local"] = torch.cat(local, dim=-2).squeeze(-1)
        return out

    def actor_loss(self, tensordict: TensorDictBase) -> TensorDict:
        """``loss_actor = Σ_i mean_N [−Q^g_1(s, a_{−i}, μ_i(o_i)) − Q_i(o_i, μ_i(o_i))]``."""
        terms = self.actor_terms(tensordict)
        out = {"loss_actor_global": -agent_sum_of_means(terms["global"])}
        total = out["loss_actor_global"]
        if "local" in terms:
            out["loss_actor_local"] = -agent_sum_of_means(terms["local"])
            total = total + out["loss_actor_local"]
        out["loss_actor"] = total
        return TensorDict(out, batch_size=[])

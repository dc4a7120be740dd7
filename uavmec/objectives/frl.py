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
from uavmec.models.stacked import (inplace_activation, linear_pairs, plain_mlp_activation,
                                   stacked_mlp_forward)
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
    def global_q(self, params: TensorDictBase | list[Tensor], state: Tensor,
                 joint: Tensor) -> Tensor:
        """``Q^g(s, a_all)`` for one global critic's ``params``; ``[*, S]``, ``[*, A_all]`` -> ``[*, 1]``."""
        return self._call("global_critic", params, state, joint)

    def _plain_global(self) -> torch.nn.Module | None:
        """The global critic's activation (a module) if it is a plain MLP on ``(s, a_all)``
        (``critic_arch=mlp`` without LayerNorm or move features), else ``None``; cached."""
        cache = self.__dict__.setdefault("_cache_plain_global", {})
        if "act" not in cache:
            act = plain_mlp_activation(self.global_critic.module)
            cache["act"] = act() if act is not None else None
        return cache["act"]

    def global_qs(self, params: TensorDictBase, state: Tensor, joint: Tensor) -> Tensor:
        """``Q^g_j(s, a_all)`` of every global critic ``j`` in the stacked ``params``:
        ``[*, S]``, ``[*, A_all]`` -> ``[J, *, 1]``.

        A plain MLP critic runs all J copies as one ``baddbmm`` per layer; any other
        architecture is called once per critic.
        """
        act = self._plain_global()
        if act is None:
            return torch.stack([self.global_q(p, state, joint) for p in params.unbind(0)])
        x = torch.cat([state, joint], dim=-1)
        layers = linear_pairs(self.param_leaves(params))
        n_critics = layers[0][0].shape[0]
        x = x.reshape(1, -1, x.shape[-1]).expand(n_critics, -1, -1)
        return stacked_mlp_forward(layers, x, act).reshape(n_critics, *joint.shape[:-1], 1)

    def _actor_global_q(self, state: Tensor, batch: tuple[Tensor, Tensor],
                        policy: tuple[Tensor, Tensor]) -> Tensor | None:
        """``Q^g_1(s, a_{−i}, μ_i(o_i))`` ``[N, M+1]`` with the first layer computed once.

        Row ``i``'s input differs from the batch's ``x = (s, a)`` only in agent ``i``'s slot,
        so its first-layer pre-activation is ``W_1 x + b_1 + W_1[:, slot_i]·(μ_i − a_i)``:
        one product on N rows plus one per agent on its own slot, instead of one on
        N·(M+1) full rows. Exact algebra (a different summation order only); ``None``
        when the global critic is not a plain MLP on ``(s, a_all)``.
        """
        act = self._plain_global()
        if act is None:
            return None
        (uav_a, bs_a), (uav_pi, bs_pi) = batch, policy
        leaves = self.detached_leaves("global_critic")
        layers = [(w[0], b[0]) for w, b in linear_pairs(leaves)]           # critic 1 only
        w1, b1 = layers[0]                                                  # [H, in], [H]
        n, m, a_u = uav_a.shape
        s_dim = state.shape[-1]
        if w1.shape[1] != s_dim + m * a_u + bs_a.shape[-1]:
            return None
        base = torch.addmm(b1, torch.cat([state, flat_joint_action(uav_a, bs_a)], -1), w1.t())
        w_uav = w1[:, s_dim:s_dim + m * a_u].reshape(-1, m, a_u)           # [H, M, A_U]
        d_uav = torch.bmm((uav_pi - uav_a).transpose(0, 1),
                          w_uav.permute(1, 2, 0)).transpose(0, 1)           # [N, M, H]
        d_bs = torch.mm((bs_pi - bs_a).reshape(n, -1), w1[:, s_dim + m * a_u:].t())  # [N, H]
        h = (base.unsqueeze(-2) + torch.cat([d_uav, d_bs.unsqueeze(-2)], dim=-2)
             ).reshape(n * (m + 1), -1)                                     # [N·(M+1), H]
        # Row-major products h·Wᵀ on the contiguous rows: the critic is detached here (no
        # weight gradient to keep contiguous), and the rows' layout then holds through the
        # activations and their backward.
        act = inplace_activation(act)  # h is each product's fresh output
        for w, b in layers[1:]:
            h = torch.addmm(b, act(h), w.t())
        return h.reshape(n, m + 1)

    def local_q(self, group: str, params: TensorDictBase | list[Tensor], obs: Tensor,
                action: Tensor) -> Tensor:
        """``Q_i(o_i, a_i)`` for every agent of ``group``: ``[N, n, ·]`` -> ``[N, n, 1]``."""
        return self._call(f"{group}_local_critic", params, obs, action)

    def smoothing_noise(self, action: Tensor) -> Tensor:
        """``clip(N(0, σ), ±c)`` shaped like ``action``.

        Drawn contiguous in the logical order of ``action``'s shape (not ``randn_like``,
        which follows the memory layout), so a seed gives the same noise whatever
        layout the actor's output has.
        """
        noise = torch.randn(action.shape, dtype=action.dtype, device=action.device)
        return (noise * self.policy_noise).clamp(-self.noise_clip, self.noise_clip)

    def smoothed_target_actions(self, tensordict: TensorDictBase,
                                next_actions: tuple[Tensor, Tensor] | None = None
                                ) -> tuple[Tensor, Tensor]:
        """``ã' = clip(μ'(o') + clip(N(0, σ), ±c), ±1)`` for both groups (no grad).

        ``next_actions``: ``μ'(o')`` if already computed (:meth:`target_policy_actions`).
        """
        if next_actions is None:
            next_actions = self.target_policy_actions(tensordict)
        uav_next, bs_next = next_actions
        return ((uav_next + self.smoothing_noise(uav_next)).clamp(-1.0, 1.0),
                (bs_next + self.smoothing_noise(bs_next)).clamp(-1.0, 1.0))

    def global_target(self, tensordict: TensorDictBase,
                      next_actions: tuple[Tensor, Tensor] | None = None) -> Tensor:
        """``y_g = r_g + γ·(1 − terminated)·min_j Q^g'_j(s', ã')``, ``[N, 1]`` (no grad).

        ``r_g`` and ``terminated`` are the BS group's (``("next","bs","reward")``,
        ``("next","bs","terminated")``). ``next_actions``: ``μ'(o')`` if already computed.
        """
        with torch.no_grad():
            uav_next, bs_next = self.smoothed_target_actions(tensordict, next_actions)
            joint_next = flat_joint_action(uav_next, bs_next)
            next_state = tensordict.get(_next(self.tensor_keys.state))
            q_next = self.global_qs(self.target_global_critic_params, next_state, joint_next)
            q_next = q_next.min(0).values                                 # [N, 1]
            reward, terminated = self._reward_terminated(tensordict, "bs")
            reward = self.centred_reward(tensordict, "bs", update=True, reward=reward)
            return td0_target(reward.reshape(q_next.shape), terminated.reshape(q_next.shape),
                              q_next, self.discount(tensordict))

    def local_targets(self, tensordict: TensorDictBase,
                      next_actions: tuple[Tensor, Tensor] | None = None) -> dict[str, Tensor]:
        """``y_i = r_i + γ·(1 − terminated_i)·Q'_i(o'_i, μ'_i(o'_i))`` per group (no grad).

        ``next_actions``: ``μ'(o')`` if already computed (the global target's, unsmoothed).
        """
        k = self.tensor_keys
        with torch.no_grad():
            if next_actions is None:
                next_actions = self.target_policy_actions(tensordict)
            actions = dict(zip(("uav", "bs"), next_actions))
            out = {}
            for group in ("uav", "bs"):
                obs_next = tensordict.get(_next(getattr(k, f"{group}_observation")))
                q_next = self.local_q(group, getattr(self, f"target_{group}_local_critic_params"),
                                      obs_next, actions[group])
                reward, terminated = self._reward_terminated(tensordict, group)
                # the BS reward's r̄ was updated by the global target of this batch
                reward = self.centred_reward(tensordict, group, update=group == "uav",
                                             reward=reward)
                gk = _unsqueeze_to(self.discount(tensordict), reward.ndim)
                out[group] = td0_target(reward, terminated, q_next, gk)
        return out

    def critic_loss(self, tensordict: TensorDictBase) -> TensorDict:
        """``loss_critic = loss_global + loss_local_uav + loss_local_bs``.

        ``loss_global = Σ_j mean_N (Q^g_j(s, a) − y_g)²``; each local term is
        ``Σ_i mean_N (Q_i(o_i, a_i) − y_i)²``. The target actions ``μ'(o')`` are computed
        once and shared by both targets (smoothed for the global one only).
        """
        k = self.tensor_keys
        uav_a, bs_a = self.batch_actions(tensordict)
        joint = flat_joint_action(uav_a, bs_a)
        state = tensordict.get(k.state).detach()
        next_actions = self.target_policy_actions(tensordict)
        y_g = self.global_target(tensordict, next_actions)
        q = self.global_qs(self.global_critic_params, state, joint)        # [J, N, 1]
        out: dict[str, Tensor] = {
            "loss_global": (q - y_g).pow(2).flatten(1).mean(1).sum(),
            "pred_value_global": q.detach().mean(),
            "target_value_global": y_g.mean(),
        }
        total = out["loss_global"]
        if self.use_local_critics:
            targets = self.local_targets(tensordict, next_actions)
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
        state = tensordict.get(k.state).detach()
        q_global = self._actor_global_q(state, (uav_a, bs_a), (uav_pi, bs_pi))
        if q_global is None:
            rows = per_agent_joint_actions(uav_a, bs_a, uav_pi, bs_pi)   # [N, M+1, A_all]
            state_rows = state.unsqueeze(-2).expand(*rows.shape[:-1], state.shape[-1])
            q1 = self.global_critic_params.detach()[0]
            q_global = self.global_q(q1, state_rows, rows).squeeze(-1)
        out = {"global": q_global}
        if self.use_local_critics:
            local = [self.local_q(g, self.detached_leaves(f"{g}_local_critic"),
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

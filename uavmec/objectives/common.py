"""Machinery shared by :class:`~uavmec.objectives.maddpg.MADDPGLoss` and
:class:`~uavmec.objectives.frl.FRLLoss`.

Both losses see the two agent groups of SPEC §9 — M UAVs and one BS — and use
the same pieces:

* functional actors (``uav_actor``, ``bs_actor``) with target copies;
* the *joint action* ``a_all = cat(uav actions flattened [M·A_U], bs action [A_B])``
  (:func:`flat_joint_action`);
* for the actor losses, one joint action per agent in which only that agent's
  slot is replaced by its current policy output (:func:`per_agent_joint_actions`),
  so that all M+1 agents' ``Q(s, a_{-i}, μ_i(o_i))`` are one batched call;
* TD targets ``y = R + γ^k·(1 − terminated)·Q'`` (bootstrap through truncation,
  not termination), built in the loss rather than by a TorchRL value estimator
  because each target mixes both groups' actions. ``k = 1`` and ``R = r`` for
  plain TD(0); with n-step returns (TorchRL's ``MultiStepTransform`` on the
  replay buffer, SPEC §10b) ``R`` is the discounted n-step sum and ``k`` is the
  batch's ``"steps_to_next_obs"`` (fewer than n where an episode ended inside).
* optional reward centring (Naik et al. 2024, SPEC §10b): a running estimate r̄
  of each agent's mean reward is subtracted, ``R − r̄·(1 − γ^k)/(1 − γ)``; it
  shifts every Q by the constant r̄/(1 − γ), so the greedy action is unchanged,
  while the critics fit values of O(1) instead of O(−100).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import torch
from tensordict import NestedKey, TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictParams, TensorDictSequential
from tensordict.utils import unravel_key
from torch import Tensor, nn
from torchrl.objectives import LossModule
from torchrl.objectives.utils import ValueEstimators

from uavmec.env.config import EnvConfig
from uavmec.models.actors import ActionHead
from uavmec.models.stacked import StackedMLP, inplace_activation, stacked_apply


def flat_joint_action(uav_action: Tensor, bs_action: Tensor) -> Tensor:
    """``[*, M, A_U]``, ``[*, 1, A_B]`` -> ``[*, M·A_U + A_B]`` (UAVs in index order, then BS)."""
    return torch.cat([uav_action.flatten(-2), bs_action.flatten(-2)], dim=-1)


def per_agent_joint_actions(uav_batch: Tensor, bs_batch: Tensor, uav_pi: Tensor,
                            bs_pi: Tensor) -> Tensor:
    """Joint actions ``[*, M+1, A_all]``: row ``i`` is ``(a_{-i}, μ_i(o_i))``.

    Rows ``0..M-1`` replace UAV ``i``'s slot of the batch action by ``uav_pi[..., i, :]``;
    row ``M`` replaces the BS slot by ``bs_pi``. Every other slot holds the batch
    (replay) action. Pure tensor ops (``torch.where`` on an identity mask), so the
    gradient of row ``i`` reaches only agent ``i``'s policy output.

    Args:
        uav_batch: replayed UAV actions ``[*, M, A_U]``.
        bs_batch: replayed BS action ``[*, 1, A_B]``.
        uav_pi: current UAV policy outputs ``[*, M, A_U]``.
        bs_pi: current BS policy output ``[*, 1, A_B]``.
    """
    m = uav_batch.shape[-2]
    rows = torch.arange(m + 1, device=uav_batch.device)
    uav_sel = (rows[:, None] == torch.arange(m, device=uav_batch.device)[None, :])[..., None]
    bs_sel = (rows == m)[:, None, None]                      # [M+1, 1, 1]
    uav = torch.where(uav_sel, uav_pi.unsqueeze(-3), uav_batch.unsqueeze(-3))  # [*, M+1, M, A_U]
    bs = torch.where(bs_sel, bs_pi.unsqueeze(-3), bs_batch.unsqueeze(-3))      # [*, M+1, 1, A_B]
    return torch.cat([uav.flatten(-2), bs.flatten(-2)], dim=-1)


def td0_target(reward: Tensor, terminated: Tensor, next_value: Tensor,
               gamma: float | Tensor) -> Tensor:
    """``y = r + γ·(1 − terminated)·Q'`` (all shaped alike, e.g. ``[N, n, 1]``).

    ``gamma`` may be a tensor broadcastable to ``reward`` (per-sample ``γ^k`` of
    n-step returns). Computed as ``where(terminated, r, r + γ·Q')``: the same values, in
    fewer ops, and a terminated sample's target is ``r`` even where ``Q'`` is not finite.
    """
    if isinstance(gamma, Tensor):
        bootstrapped = reward + gamma * next_value
    else:
        bootstrapped = torch.add(reward, next_value, alpha=float(gamma))
    return torch.where(terminated.bool(), reward, bootstrapped)


def _unsqueeze_to(x: Tensor | float, ndim: int) -> Tensor | float:
    """``[N, 1]`` -> ``[N, 1, ..., 1]`` with ``ndim`` dims (broadcast over agents); a float
    is returned as it is."""
    if not isinstance(x, Tensor):
        return x
    while x.ndim < ndim:
        x = x.unsqueeze(-2)
    return x


@functools.lru_cache(maxsize=None)
def _next(key: NestedKey) -> tuple[str, ...]:
    """``("next", *key)`` (cached: called for every batch entry of every update)."""
    return unravel_key(("next", key))


class TwoGroupLoss(LossModule):
    """Base class: functional UAV/BS actors, key handling, TD(0) bookkeeping.

    Subclasses register their critics with :meth:`_add_network` and implement
    :meth:`critic_loss` and :meth:`actor_loss`; :meth:`forward` returns both.
    """

    @dataclass
    class _AcceptedKeys:
        """Tensor keys read from a sampled batch (SPEC §9 names by default).

        Rewards and terminated flags are read under ``"next"``; observations
        and the state at both the root and under ``"next"``.
        """

        uav_observation: NestedKey = ("uav", "observation")
        uav_action: NestedKey = ("uav", "action")
        bs_observation: NestedKey = ("bs", "observation")
        bs_action: NestedKey = ("bs", "action")
        state: NestedKey = "state"
        uav_reward: NestedKey = ("uav", "reward")
        bs_reward: NestedKey = ("bs", "reward")
        uav_terminated: NestedKey = ("uav", "terminated")
        bs_terminated: NestedKey = ("bs", "terminated")

    tensor_keys: _AcceptedKeys
    default_keys = _AcceptedKeys
    default_value_estimator = ValueEstimators.TD0

    uav_actor: TensorDictModule
    uav_actor_params: TensorDictParams
    target_uav_actor_params: TensorDictParams
    bs_actor: TensorDictModule
    bs_actor_params: TensorDictParams
    target_bs_actor_params: TensorDictParams

    _critic_names: tuple[str, ...] = ()

    def __init__(self, *, uav_actor: TensorDictModule, bs_actor: TensorDictModule,
                 gamma: float = 0.99, reward_centering: bool = False,
                 centering_rate: float = 1e-2) -> None:
        super().__init__()
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {gamma}")
        if not 0.0 < centering_rate <= 1.0:
            raise ValueError(f"centering_rate must be in (0, 1], got {centering_rate}")
        self.gamma = float(gamma)
        self.reward_centering = bool(reward_centering)
        self.centering_rate = float(centering_rate)
        # running mean reward per group (r̄), updated from every critic batch, and whether set
        for group in ("uav", "bs"):
            self.register_buffer(f"reward_mean_{group}", torch.tensor(0.0))
            self.register_buffer(f"reward_mean_{group}_set", torch.tensor(False))
        self._critic_names = ()
        # Kept out of the module tree: the actors' parameters are registered once,
        # as ``uav_actor_params`` / ``bs_actor_params`` (the same tensors).
        self.__dict__["_policy"] = TensorDictSequential(uav_actor, bs_actor)
        self.convert_to_functional(uav_actor, "uav_actor", create_target_params=True)
        self.convert_to_functional(bs_actor, "bs_actor", create_target_params=True)

    # ----------------------------------------------------------- networks
    def _add_network(self, module: TensorDictModule | list[TensorDictModule], name: str) -> None:
        """Register a critic (a list = independently initialised copies stacked on dim 0)."""
        if isinstance(module, list):
            self.convert_to_functional(module, name, expand_dim=len(module),
                                       create_target_params=True)
        else:
            self.convert_to_functional(module, name, create_target_params=True)
        self._critic_names = (*self._critic_names, name)

    @property
    def policy(self) -> TensorDictSequential:
        """Joint decentralised policy (UAV actor then BS actor) sharing this loss's weights.

        Use it as the collector policy (with exploration noise on top).
        """
        return self.__dict__["_policy"]

    @property
    def critic_names(self) -> tuple[str, ...]:
        """Names of the critic networks (``<name>_params`` / ``target_<name>_params``)."""
        return self._critic_names

    def actor_parameters(self) -> list[nn.Parameter]:
        """Online parameters of both actors (for the actor optimizer)."""
        return [*self.uav_actor_params.parameters(), *self.bs_actor_params.parameters()]

    def critic_parameters(self) -> list[nn.Parameter]:
        """Online parameters of every critic (for the critic optimizer)."""
        return [p for name in self._critic_names
                for p in getattr(self, f"{name}_params").parameters()]

    def param_leaves(self, params: TensorDictBase | list[Tensor]) -> list[Tensor]:
        """The leaves of ``params`` in key order; for the loss's own online and target
        parameter TensorDicts the list is cached (their tensors are updated in place)."""
        if isinstance(params, list):
            return params
        cache = self.__dict__.get("_cache_leaves")
        if cache is None:  # built once: the loss's own parameter TensorDicts, keyed by id
            names = [*self._critic_names, "uav_actor", "bs_actor"]
            own = [getattr(self, f"{prefix}{n}_params") for n in names
                   for prefix in ("", "target_") if hasattr(self, f"{prefix}{n}_params")]
            cache = {id(p): (p, list(p.values(include_nested=True, leaves_only=True)))
                     for p in own}
            self.__dict__["_cache_leaves"] = cache
        hit = cache.get(id(params))
        if hit is not None and hit[0] is params:
            return hit[1]
        return list(params.values(include_nested=True, leaves_only=True))

    def detached_leaves(self, name: str) -> list[Tensor]:
        """Network ``name``'s online parameters, detached (for the actor losses: the critics
        get no actor gradient), as a list for :meth:`_call`."""
        return [p.detach() for p in self.param_leaves(getattr(self, f"{name}_params"))]

    def _call(self, name: str, params: TensorDictBase | list[Tensor], *inputs: Tensor) -> Tensor:
        """Network ``name`` with ``params`` (a TensorDict or its leaves in key order, see
        :meth:`param_leaves`) on ``inputs`` (tensors in its ``in_keys`` order).

        Runs the ``TensorDictModule``'s inner module on the tensors directly (no
        TensorDict is built per call). The module already holds its online parameters
        (the very tensors of ``<name>_params``, checked once per network), so an online
        call runs it as it is; other parameters (targets, detached copies) go through
        :func:`torch.func.functional_call` (public API; what ``params.to_module(module)``
        does, with the parameter names resolved once). A plain ``StackedMLP`` network (or
        ``tanh`` of one) is not called as a module at all: :meth:`_functional` computes it
        from the leaves of ``params``.
        """
        inner, online, slots, holds_online = self._slots(name)
        fn = self._functional(name) if holds_online else None
        if fn is not None:  # computed from the leaves themselves: no module call, no swap
            return fn(self.param_leaves(params), *inputs)
        if holds_online and params is online:
            return inner(*inputs)
        leaves = self.param_leaves(params)
        if len(leaves) != len(slots):
            raise ValueError(f"{name}: {len(leaves)} parameters given, the network has "
                             f"{len(slots)}")
        return torch.func.functional_call(inner, dict(zip(self._slot_names(name), leaves)),
                                          inputs)

    def _slot_names(self, name: str) -> list[str]:
        """The dotted names, in :meth:`param_leaves` order, of network ``name``'s parameters
        inside its inner module (what :func:`torch.func.functional_call` takes). Cached."""
        cache = self.__dict__.setdefault("_cache_slot_names", {})
        if name not in cache:
            inner, _, slots, _ = self._slots(name)
            where = {id(sub): prefix for prefix, sub in inner.named_modules()}
            cache[name] = [f"{where[id(sub)]}.{attr}".lstrip(".") for sub, attr in slots]
        return cache[name]

    def _functional(self, name: str):
        """``fn(leaves, *inputs)``: network ``name`` computed from a list of its parameter
        leaves (key order) by :func:`~uavmec.models.stacked.stacked_apply`, where the
        network is a plain ``StackedMLP`` (the local and MADDPG critics) or ``tanh`` of one
        (a non-residual actor); ``None`` for any other network. Cached.

        Checked once against the module: its parameters, in order, must be the very leaves
        of ``<name>_params`` (so a target's leaves map onto the same layers).
        """
        cache = self.__dict__.setdefault("_cache_functional", {})
        if name not in cache:
            inner = self._slots(name)[0]
            cache[name] = _functional_of(inner,
                                         self.param_leaves(getattr(self, f"{name}_params")))
        return cache[name]

    def _slots(self, name: str) -> tuple[nn.Module, TensorDictBase,
                                         list[tuple[nn.Module, str]], bool]:
        """``(the TensorDictModule's inner module, the online parameters, (submodule,
        attribute) per parameter key, whether the module holds the online parameters)`` of
        network ``name``, cached (TorchRL's ``_apply`` erases ``_cache*``)."""
        cache = self.__dict__.setdefault("_cache_slots", {})
        if name not in cache:
            module = getattr(self, name)
            online = getattr(self, f"{name}_params")
            keys = [unravel_key(key) for key in online.keys(include_nested=True,
                                                             leaves_only=True)]
            slots = []
            for key in keys:
                sub = module
                for part in key[:-1]:
                    sub = sub._modules[part]
                if key[-1] not in sub._parameters:
                    raise KeyError(f"{name}: {key} is not a parameter of the module")
                slots.append((sub, key[-1]))
            holds = (online.batch_size == torch.Size([]) and
                     all(sub._parameters[attr] is online.get(key)
                         for key, (sub, attr) in zip(keys, slots)))
            cache[name] = (module.module, online, slots, holds)
        return cache[name]

    # ----------------------------------------------------------- actions
    def _actor_actions(self, tensordict: TensorDictBase, *, nxt: bool,
                       target: bool) -> tuple[Tensor, Tensor]:
        """``μ(o)`` (online, with gradient) or ``μ'(o)`` (target) for both groups.

        Each actor reads its own ``in_keys`` (the observation, and the prior's
        action when the actor is residual on a prior) from the batch root, or from
        ``"next"`` when ``nxt``.
        """
        cache = self.__dict__.setdefault("_cache_actor_keys", {})
        if nxt not in cache:  # each actor's in_keys, at the root or under "next"
            cache[nxt] = [[_next(key) if nxt else key for key in getattr(self, name).in_keys]
                          for name in ("uav_actor", "bs_actor")]
        out = []
        for name, keys in zip(("uav_actor", "bs_actor"), cache[nxt]):
            params = getattr(self, f"target_{name}_params" if target else f"{name}_params")
            out.append(self._call(name, params, *[tensordict.get(key).detach() for key in keys]))
        return out[0], out[1]

    def online_actions(self, tensordict: TensorDictBase) -> tuple[Tensor, Tensor]:
        """``(μ_uav(o) [N,M,A_U], μ_bs(o) [N,1,A_B])`` from the batch's observations, with grad."""
        return self._actor_actions(tensordict, nxt=False, target=False)

    def target_policy_actions(self, tensordict: TensorDictBase) -> tuple[Tensor, Tensor]:
        """``μ'(o')`` for both groups, from the next observations, without grad."""
        with torch.no_grad():
            return self._actor_actions(tensordict, nxt=True, target=True)

    def prior_actions(self, tensordict: TensorDictBase) -> tuple[Tensor, Tensor] | None:
        """The prior's ``(uav, bs)`` actions stored in the batch, or ``None`` without a prior."""
        keys = [key for name in ("uav_actor", "bs_actor") for key in getattr(self, name).in_keys
                if unravel_key(key)[-1] == "prior_action"]
        if len(keys) != 2:
            return None
        return tensordict.get(keys[0]).detach(), tensordict.get(keys[1]).detach()

    # ----------------------------------------------------------- targets
    def steps_to_next(self, tensordict: TensorDictBase) -> Tensor:
        """Rewards summed per sample, ``k`` ``[N, 1]`` (float): ``"steps_to_next_obs"`` of
        n-step returns, or 1 (TD(0))."""
        ref = tensordict.get(_next(self.tensor_keys.bs_reward))
        n = ref.shape[0]
        steps = tensordict.get("steps_to_next_obs", None)
        if steps is None:
            return torch.ones((n, 1), dtype=ref.dtype, device=ref.device)
        return steps.reshape(n, 1).to(ref.dtype)

    def discount(self, tensordict: TensorDictBase) -> Tensor | float:
        """Per-sample bootstrap discount ``γ^k`` ``[N, 1]`` (``k``: :meth:`steps_to_next`);
        the float ``γ`` itself for TD(0) batches (no ``"steps_to_next_obs"``: every k = 1)."""
        if "steps_to_next_obs" not in tensordict.keys():
            return self.gamma
        return torch.pow(self.gamma, self.steps_to_next(tensordict))

    def centred_reward(self, tensordict: TensorDictBase, group: str, *,
                       update: bool = False, reward: Tensor | None = None) -> Tensor:
        """The (n-step) reward of ``group``, minus ``r̄·(1 − γ^k)/(1 − γ)`` when centring is on.

        With ``update``, r̄ first moves toward this batch's per-step mean reward
        (EMA with rate ``centering_rate``; the first batch sets it). ``reward``: the batch's
        reward of ``group`` if already read (:meth:`_reward_terminated`).
        """
        if reward is None:
            reward, _ = self._reward_terminated(tensordict, group)
        if not self.reward_centering:
            return reward
        # Σ_{i<k} γ^i = (1 − γ^k)/(1 − γ) (= k for γ = 1), k steps summed into this reward
        k = self.steps_to_next(tensordict)
        horizon = (1.0 - torch.pow(self.gamma, k)) / (1.0 - self.gamma) if self.gamma < 1.0 else k
        horizon = _unsqueeze_to(horizon, reward.ndim)
        buf = getattr(self, f"reward_mean_{group}")
        is_set = getattr(self, f"reward_mean_{group}_set")
        if update:
            with torch.no_grad():
                batch_mean = (reward / horizon).mean()
                rate = self.centering_rate if bool(is_set) else 1.0   # the first batch sets r̄
                buf.add_(rate * (batch_mean - buf))
                is_set.fill_(True)
        return reward - buf * horizon

    def batch_actions(self, tensordict: TensorDictBase) -> tuple[Tensor, Tensor]:
        """Replayed ``(uav [N,M,A_U], bs [N,1,A_B])`` actions, detached."""
        k = self.tensor_keys
        return (tensordict.get(k.uav_action).detach(), tensordict.get(k.bs_action).detach())

    def _reward_terminated(self, tensordict: TensorDictBase, group: str) -> tuple[Tensor, Tensor]:
        k = self.tensor_keys
        reward = tensordict.get(_next(getattr(k, f"{group}_reward")))
        terminated = tensordict.get(_next(getattr(k, f"{group}_terminated")))
        return reward, terminated.reshape(reward.shape)

    # ----------------------------------------------------------- loss API
    def critic_loss(self, tensordict: TensorDictBase) -> TensorDict:
        """Critic loss ``"loss_critic"`` and its parts; gradients reach critics only."""
        raise NotImplementedError

    def actor_loss(self, tensordict: TensorDictBase) -> TensorDict:
        """Actor loss ``"loss_actor"`` and its parts; gradients reach actors only."""
        raise NotImplementedError

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        """Both losses: a ``TensorDict`` with ``loss_critic``, ``loss_actor`` and diagnostics."""
        out = self.critic_loss(tensordict)
        out.update(self.actor_loss(tensordict))
        return out

    @property
    def in_keys(self) -> list[NestedKey]:
        """Every batch entry the loss reads."""
        k = self.tensor_keys
        root = [k.uav_observation, k.uav_action, k.bs_observation, k.bs_action, k.state]
        nxt = [_next(key) for key in (k.uav_observation, k.bs_observation, k.state, k.uav_reward,
                                       k.bs_reward, k.uav_terminated, k.bs_terminated)]
        return [unravel_key(key) for key in root] + nxt

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        """No TorchRL value estimator: targets are built in the loss from ``tensor_keys``."""

    def make_value_estimator(self, value_type: ValueEstimators | None = None, *,
                             gamma: float | None = None, **hyperparams) -> "TwoGroupLoss":
        """Only TD(0) is supported (built in-loss); ``gamma`` may be changed here."""
        if value_type not in (None, ValueEstimators.TD0) or hyperparams:
            raise NotImplementedError(
                f"{type(self).__name__} builds TD(0) targets itself; got {value_type}, "
                f"{sorted(hyperparams)}")
        if gamma is not None:
            self.gamma = float(gamma)
        return self


def _functional_of(inner: nn.Module, online_leaves: list[Tensor]):
    """:meth:`TwoGroupLoss._functional` for the inner module ``inner`` holding
    ``online_leaves``."""
    body, head = inner, None
    if type(inner) is ActionHead:
        if inner.residual:
            return None
        body, head = inner.body, torch.tanh
    if type(body) is not StackedMLP or not body.plain:
        return None
    params = [p for layer in body.layers for p in (layer.weight, layer.bias)]
    if len(params) != len(online_leaves) or any(p is not q for p, q in zip(params,
                                                                           online_leaves)):
        return None
    n, act, n_leaves = body.n_agents, inplace_activation(body.activation), len(params)

    def fn(leaves: list[Tensor], *inputs: Tensor) -> Tensor:
        if len(leaves) != n_leaves:
            raise ValueError(f"{len(leaves)} parameters given, the network has {n_leaves}")
        out = stacked_apply(list(zip(leaves[0::2], leaves[1::2])), inputs, n, act)
        return out if head is None else head(out)

    return fn


def squared_error_per_agent(pred: Tensor, target: Tensor) -> Tensor:
    """``Σ_agents mean_N (pred − y)²`` for ``[*N, n, 1]`` tensors.

    Summing over agents (not averaging) gives every agent's critic exactly the
    gradient of its own MSE, whatever the number of agents.
    """
    return agent_sum_of_means((pred - target.detach()).pow(2))


def agent_sum_of_means(values: Tensor) -> Tensor:
    """``[*N, n, 1]`` or ``[*N, n]`` -> scalar: mean over the batch dims ``*N``, sum over agents."""
    if values.shape[-1] == 1 and values.ndim >= 3:
        values = values.squeeze(-1)
    return values.flatten(0, -2).mean(0).sum()


def fake_batch(env_cfg: EnvConfig, batch_size: int, *, generator: torch.Generator | None = None,
               terminated: Tensor | None = None, truncated: Tensor | None = None) -> TensorDict:
    """A synthetic replay batch ``[N]`` with every SPEC §9 key the losses read.

    Observations and state are standard normal, actions uniform in [-1, 1],
    rewards standard normal. For tests and shape checks, not for training.

    Args:
        env_cfg: sizes (M, O_U, A_U, O_B, A_B, S).
        batch_size: N.
        generator: RNG for reproducible draws.
        terminated, truncated: ``[N]`` bool flags (default all False); ``done`` is
            their OR; the per-group copies are broadcast from them.
    """
    n, m = batch_size, env_cfg.num_uavs

    def randn(*shape: int) -> Tensor:
        return torch.randn(*shape, generator=generator)

    def uniform(*shape: int) -> Tensor:
        return torch.rand(*shape, generator=generator) * 2.0 - 1.0

    term = torch.zeros(n, dtype=torch.bool) if terminated is None else terminated.bool()
    trunc = torch.zeros(n, dtype=torch.bool) if truncated is None else truncated.bool()
    flags = {"terminated": term, "truncated": trunc, "done": term | trunc}
    data: dict = {
        ("uav", "observation"): randn(n, m, env_cfg.uav_obs_dim),
        ("uav", "action"): uniform(n, m, env_cfg.uav_action_dim),
        ("bs", "observation"): randn(n, 1, env_cfg.bs_obs_dim),
        ("bs", "action"): uniform(n, 1, env_cfg.bs_action_dim),
        "state": randn(n, env_cfg.state_dim),
        ("next", "uav", "observation"): randn(n, m, env_cfg.uav_obs_dim),
        ("next", "bs", "observation"): randn(n, 1, env_cfg.bs_obs_dim),
        ("next", "state"): randn(n, env_cfg.state_dim),
        ("next", "uav", "reward"): randn(n, m, 1),
        ("next", "bs", "reward"): randn(n, 1, 1),
    }
    for name, flag in flags.items():
        data[("next", name)] = flag[:, None].clone()
        data[("next", "uav", name)] = flag[:, None, None].expand(n, m, 1).clone()
        data[("next", "bs", name)] = flag[:, None, None].clone()
    return TensorDict(data, batch_size=[n])

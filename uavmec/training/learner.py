"""The update step: optimizers, policy delay, soft target updates, federation.

One :class:`Learner` owns one loss module (:class:`~uavmec.objectives.MADDPGLoss`
or :class:`~uavmec.objectives.FRLLoss`). Each :meth:`Learner.update` call on a
replay batch does

1. one critic step (Adam, lr 1e-3 by default);
2. every ``policy_delay`` critic steps (FRL 2, MADDPG 1), once ``critic_warmup``
   critic steps are done: one actor step (Adam, lr 1e-4); then a soft update
   ``θ' ← (1 − τ)·θ' + τ·θ`` of **all** targets (``torchrl.objectives.SoftUpdate``)
   — after each actor step (``target_update="actor"``, SPEC §10) or after every
   critic step (``"critic"``, SPEC §10b: k critic steps then give τ·k effective
   backups instead of τ·k/d);
3. every ``federation_every`` actor steps (FRL only, default 10): one synchronous
   federation round of the online UAV actors (:mod:`uavmec.objectives.federation`).

:meth:`Learner.state_dict` covers networks, targets, both optimizers and the
counters, so a run can be checkpointed and resumed exactly.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictSequential
from torchrl.objectives import SoftUpdate

from uavmec.env.config import EnvConfig
from uavmec.models import NetworkConfig
from uavmec.models.critics import CRITIC_ARCHS
from uavmec.models.stacked import StackedLinear
from uavmec.objectives import FRLLoss, MADDPGLoss, TwoGroupLoss
from uavmec.objectives.federation import Federation
from uavmec.training.optim import adam

ALGOS: tuple[str, ...] = ("frl", "maddpg")
"""Algorithms :func:`make_learner` builds."""


def pre_tanh_penalty(*actions: torch.Tensor) -> torch.Tensor:
    """Mean squared pre-activation u = atanh(a) of tanh actions (Lowe et al.'s MADDPG code).

    Keeps the actors out of tanh saturation, where the policy gradient vanishes
    and UAVs would stay pinned against the area's walls.
    """
    terms = [torch.atanh(a.clamp(-1 + 1e-6, 1 - 1e-6)).pow(2).mean() for a in actions]
    return torch.stack(terms).mean()


class ForeachSoftUpdate(SoftUpdate):
    """TorchRL's :class:`~torchrl.objectives.SoftUpdate`, with every target moved by one
    ``torch._foreach_lerp_`` over all leaves (instead of one ``lerp_`` per leaf).

    ``θ' ← θ' + τ·(θ − θ')``, the same update; state dict and ``init_`` are SoftUpdate's.
    """

    @torch.no_grad()
    def step(self) -> None:
        if not self.initialized:
            raise RuntimeError(f"{type(self).__name__} must be initialized (init_()) before "
                               f"step()")
        targets, sources = self._pairs()
        torch._foreach_lerp_(targets, sources, 1 - self.eps)

    def _pairs(self) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
        """``(target leaves, source leaves)`` in one order, listed once and cached.

        The leaves are the loss's own parameter and buffer objects, updated in place by the
        optimizers, :meth:`step`, federation and ``load_state_dict``, and kept as objects by
        ``module.to(...)`` (which swaps their ``.data``), so the lists stay valid.
        """
        pairs = self.__dict__.get("_leaf_pairs")
        if pairs is None:
            for name in self._target_names:  # as SoftUpdate: refreshes the loss's target views
                getattr(self.loss_module, name)
            sources, targets = [], []
            for key, source in self._sources.items():
                target = self._targets.get(f"target_{key}")
                if isinstance(source, torch.Tensor):
                    found = [(source, target)]
                else:
                    found = [(source.get(k), target.get(k)) for k in source.keys(True, True)]
                for s_leaf, t_leaf in found:
                    if t_leaf.requires_grad:
                        raise RuntimeError("the target parameter is part of a graph.")
                    sources.append(s_leaf)
                    targets.append(t_leaf)
            pairs = self.__dict__["_leaf_pairs"] = (targets, sources)
        return pairs


class Learner:
    """Optimizers and update schedule around one loss module.

    Args:
        loss: the loss module (its networks are trained in place).

    Keyword Args:
        critic_lr: Adam learning rate of every critic.
        actor_lr: Adam learning rate of both actors.
        tau: soft target update rate per actor step.
        policy_delay: critic steps per actor step (d ≥ 1).
        federation: rounds of UAV-actor mixing, or ``None`` for none.
        max_grad_norm: clip each optimizer's gradient to this global 2-norm; ``None`` = off.
        compile_update: run the two losses through ``torch.compile`` (their forward and,
            through AOTAutograd, their backward), compiled at the first update. The same
            values to float rounding: the smoothing noise is drawn by eager torch
            (inductor's ``fallback_random``), so a seed gives the same noise. Measured
            slower than eager on a 2-core CPU (``docs/performance.md``); for CUDA.

    Examples:
        >>> cfg = EnvConfig(num_uavs=3, num_devices=4, hop2_subcarriers=2)
        >>> learner = make_learner("frl", cfg, net=NetworkConfig.preset("quick"))
        >>> learner.policy_delay, learner.federation.every
        (2, 10)
    """

    def __init__(self, loss: TwoGroupLoss, *, critic_lr: float = 1e-3, actor_lr: float = 1e-4,
                 tau: float = 5e-4, policy_delay: int = 1, federation: Federation | None = None,
                 max_grad_norm: float | None = None, action_reg: float = 0.0,
                 target_update: str = "actor", critic_warmup: int = 0,
                 compile_update: bool = False) -> None:
        if not isinstance(compile_update, bool):
            raise ValueError(f"compile_update must be true or false, got {compile_update!r}")
        if isinstance(policy_delay, bool) or not isinstance(policy_delay, int) or policy_delay < 1:
            raise ValueError(f"policy_delay must be an integer ≥ 1, got {policy_delay!r}")
        if not 0.0 < tau <= 1.0:
            raise ValueError(f"tau must be in (0, 1], got {tau}")
        if max_grad_norm is not None and max_grad_norm <= 0:
            raise ValueError(f"max_grad_norm must be > 0 or None, got {max_grad_norm}")
        if action_reg < 0:
            raise ValueError(f"action_reg must be ≥ 0, got {action_reg}")
        if target_update not in ("actor", "critic"):
            raise ValueError(f"target_update must be actor or critic, got {target_update!r}")
        if isinstance(critic_warmup, bool) or not isinstance(critic_warmup, int) \
                or critic_warmup < 0:
            raise ValueError(f"critic_warmup must be an integer ≥ 0, got {critic_warmup!r}")
        self.target_update = target_update
        self.critic_warmup = critic_warmup
        self.compile_update = compile_update
        self._compiled: dict[str, Any] = {}
        # read by the training loop (set by make_learner from the algo config)
        self.n_step = 1                              # n of the n-step returns in the replay
        self.prior = "none"                          # heuristic the actors are residual on
        self.prefill = {"greedy": 0, "random": 0}    # iterations of heuristic episodes in replay
        self.validation = {"every": 0, "episodes": 8}  # model selection (0: the last actors)
        self.action_reg = float(action_reg)
        self.loss = loss
        self.policy_delay = policy_delay
        self.federation = federation
        self.max_grad_norm = max_grad_norm
        self.tau = float(tau)
        self.target_updater = ForeachSoftUpdate(loss, tau=tau)
        self.critic_optim = adam(loss.critic_parameters(), lr=critic_lr)
        self.actor_optim = adam(loss.actor_parameters(), lr=actor_lr)
        self.critic_updates = 0
        self.actor_updates = 0
        self.federation_rounds = 0

    @property
    def policy(self) -> TensorDictSequential:
        """Joint deterministic policy (UAV then BS actor) for collection, weights shared."""
        return self.loss.policy

    # ----------------------------------------------------------- one update
    def _loss_fn(self, name: str):
        """The loss module's ``name`` (``critic_loss``/``actor_loss``), compiled once if
        ``compile_update``."""
        if not self.compile_update:
            return getattr(self.loss, name)
        fn = self._compiled.get(name)
        if fn is None:
            fn = self._compiled[name] = torch.compile(getattr(self.loss, name),
                                                      options={"fallback_random": True})
        return fn

    def _step(self, optim: torch.optim.Optimizer, loss: torch.Tensor) -> float | None:
        optim.zero_grad(set_to_none=True)
        loss.backward()
        norm = None
        if self.max_grad_norm is not None:
            params = [p for group in optim.param_groups for p in group["params"]]
            norm = float(torch.nn.utils.clip_grad_norm_(params, self.max_grad_norm))
        optim.step()
        return norm

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """One critic step and, when due, actor step + soft update + federation round.

        Args:
            batch: replay sample with batch size ``[N]`` (SPEC §9 keys, see the loss).

        Returns:
            Scalar logs: every ``loss_*``/value entry of the losses computed, plus
            ``actor_updated`` and ``federated`` (0.0 or 1.0) and grad norms if clipped.
        """
        logs: dict[str, float] = {}
        critic_out = self._loss_fn("critic_loss")(batch)
        norm = self._step(self.critic_optim, critic_out["loss_critic"])
        self.critic_updates += 1
        logs.update({k: float(v.detach()) for k, v in critic_out.items()})
        if norm is not None:
            logs["grad_norm_critic"] = norm
        logs["actor_updated"] = 0.0
        logs["federated"] = 0.0
        if self.target_update == "critic":
            self.target_updater.step()
        if self.critic_updates > self.critic_warmup and self.critic_updates % self.policy_delay == 0:
            actor_out = self._loss_fn("actor_loss")(batch)
            total = actor_out["loss_actor"]
            if self.action_reg > 0:
                reg = self.action_reg * self.action_penalty(batch)
                actor_out.set("loss_action_reg", reg)
                total = total + reg
            norm = self._step(self.actor_optim, total)
            self.actor_updates += 1
            if self.target_update == "actor":
                self.target_updater.step()
            logs.update({k: float(v.detach()) for k, v in actor_out.items()})
            logs["actor_updated"] = 1.0
            if norm is not None:
                logs["grad_norm_actor"] = norm
            if self.federation is not None and self.federation.due(self.actor_updates):
                self.federation(self.loss.uav_actor_params)
                self.federation_rounds += 1
                logs["federated"] = 1.0
        return logs

    def action_penalty(self, batch: TensorDictBase) -> torch.Tensor:
        """The regulariser ``action_reg`` scales: pre-tanh L2 (no prior) or the residual's L2.

        Without a prior, :func:`pre_tanh_penalty` of the online actions; with a
        prior, ``mean((a − a_prior)²)``, which keeps the policy near the prior.
        """
        actions = self.loss.online_actions(batch)
        prior = self.loss.prior_actions(batch)
        if prior is None:
            return pre_tanh_penalty(*actions)
        return torch.stack([(a - p).pow(2).mean() for a, p in zip(actions, prior)]).mean()

    # ----------------------------------------------------------- checkpoints
    def counters(self) -> dict[str, int]:
        """``critic_updates``, ``actor_updates``, ``federation_rounds``."""
        return {"critic_updates": self.critic_updates, "actor_updates": self.actor_updates,
                "federation_rounds": self.federation_rounds}

    def _actor_leaves(self) -> dict[str, torch.Tensor]:
        """Both online actors' parameter tensors by name (``uav.<key>``, ``bs.<key>``)."""
        out = {}
        for group in ("uav", "bs"):
            params = getattr(self.loss, f"{group}_actor_params")
            for key, leaf in params.items(include_nested=True, leaves_only=True):
                out[f"{group}.{'.'.join(key) if isinstance(key, tuple) else key}"] = leaf
        return out

    def actor_state(self) -> dict[str, torch.Tensor]:
        """A copy of both online actors' parameters (what model selection keeps), by name."""
        return {name: leaf.detach().clone() for name, leaf in self._actor_leaves().items()}

    @torch.no_grad()
    def load_actor_state(self, state: Mapping[str, torch.Tensor]) -> None:
        """Copy :meth:`actor_state` back into the online actors, in place (targets, critics
        and optimizers untouched: the policy the run is evaluated with)."""
        mine = self._actor_leaves()
        if set(mine) != set(state):
            raise ValueError("actor state does not match the actors: "
                             f"{sorted(set(mine) ^ set(state))[:3]}")
        for name, leaf in mine.items():
            leaf.data.copy_(state[name])

    def state_dict(self) -> dict[str, Any]:
        """Networks and targets (the loss), both optimizers, the updater, the counters and the
        :data:`WEIGHT_LAYOUT` of the stacked weights."""
        return {"loss": self.loss.state_dict(), "critic_optim": self.critic_optim.state_dict(),
                "actor_optim": self.actor_optim.state_dict(),
                "target_updater": self.target_updater.state_dict(), "counters": self.counters(),
                "weight_layout": WEIGHT_LAYOUT}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore :meth:`state_dict` in place (optimizers keep their parameter references).

        Checkpoints written before the networks became :class:`~uavmec.models.stacked.StackedMLP`
        (``MultiAgentMLP`` names ``….params.<i>.weight``) are renamed on the way in
        (:func:`migrate_multiagent_keys`): the same tensors, in the same order. Checkpoints
        without ``weight_layout`` hold the stacked weights (and their Adam moments) as
        ``[n, out, in]``; they are transposed to :data:`WEIGHT_LAYOUT` on the way in.
        """
        loss_state = migrate_multiagent_keys(state["loss"])
        critic_optim, actor_optim = state["critic_optim"], state["actor_optim"]
        if state.get("weight_layout") != WEIGHT_LAYOUT:  # written before: [n, out, in]
            weights = stacked_linear_weights(self.loss)
            loss_state = {key: value.transpose(-1, -2).contiguous() if key in weights else value
                          for key, value in loss_state.items()}
            critic_optim = _transpose_optimizer_state(self.critic_optim, critic_optim,
                                                      set(weights.values()))
            actor_optim = _transpose_optimizer_state(self.actor_optim, actor_optim,
                                                     set(weights.values()))
        self.loss.load_state_dict(loss_state)
        self.critic_optim.load_state_dict(critic_optim)
        self.actor_optim.load_state_dict(actor_optim)
        self.target_updater.load_state_dict(state["target_updater"])
        counters = state["counters"]
        self.critic_updates = int(counters["critic_updates"])
        self.actor_updates = int(counters["actor_updates"])
        self.federation_rounds = int(counters["federation_rounds"])


WEIGHT_LAYOUT = "input-major"
"""How a learner checkpoint stores the weights of the per-agent
:class:`~uavmec.models.stacked.StackedLinear` layers: ``[n, in, out]``. Checkpoints without
this marker (written before it) hold them as ``[n, out, in]``."""


def stacked_linear_weights(loss: TwoGroupLoss) -> dict[str, torch.nn.Parameter]:
    """``{loss state-dict key: parameter}`` of every :class:`StackedLinear` weight of
    ``loss``'s networks (online keys; their ``target_`` copies map to the same parameter)."""
    out = {}
    for name in ("uav_actor", "bs_actor", *loss.critic_names):
        for path, sub in getattr(loss, name).named_modules():
            if isinstance(sub, StackedLinear):
                for prefix in ("", "target_"):
                    out[f"{prefix}{name}_params.{path}.weight"] = sub.weight
    return out


def _transpose_optimizer_state(optim: torch.optim.Optimizer, state: Mapping[str, Any],
                               weights: set[torch.nn.Parameter]) -> dict[str, Any]:
    """``state`` (an ``optim.state_dict()`` of the ``[n, out, in]`` layout) with the moment
    tensors of the parameters in ``weights`` transposed to ``[n, in, out]``."""
    params = [p for group in optim.param_groups for p in group["params"]]
    index = {i for i, p in enumerate(params) if p in weights}   # tensors hash by identity
    moved = {}
    for i, entry in state["state"].items():
        if int(i) in index:
            entry = {k: v.transpose(-1, -2).contiguous()
                     if isinstance(v, torch.Tensor) and v.ndim == 3 else v
                     for k, v in entry.items()}
        moved[i] = entry
    return {**state, "state": moved}


def migrate_multiagent_keys(state: Mapping[str, Any]) -> dict[str, Any]:
    """Rename ``torchrl`` ``MultiAgentMLP`` parameter keys to :class:`StackedMLP`'s.

    ``MultiAgentMLP`` stores agent-stacked parameters as ``<prefix>.params.<i>.<leaf>``, ``i``
    the index of the layer in its ``torchrl`` MLP (activations included: 0, 2, 4, … or, with
    LayerNorm, 0, 1, 3, 4, …); ``StackedMLP`` as ``<prefix>.layers.<j>.<leaf>``, ``j`` the
    rank of ``i`` among the parametrised layers. Values (``[n, out, in]`` weights, ``[n, out]``
    biases) are the same. Other keys pass unchanged.
    """
    pattern = re.compile(r"^(.*)\.params\.(\d+)\.(weight|bias)$")
    indices: dict[str, set[int]] = {}
    for key in state:
        match = pattern.match(key)
        if match:
            indices.setdefault(match.group(1), set()).add(int(match.group(2)))
    if not indices:
        return dict(state)
    rank = {prefix: {i: j for j, i in enumerate(sorted(found))}
            for prefix, found in indices.items()}
    out = {}
    for key, value in state.items():
        match = pattern.match(key)
        if match:
            prefix, i, leaf = match.group(1), int(match.group(2)), match.group(3)
            key = f"{prefix}.layers.{rank[prefix][i]}.{leaf}"
        out[key] = value
    return out


TAU_DEFAULT = 5e-4
"""Soft-update rate without a profile (the paper profile's ``tau``)."""


def _algorithm_defaults(name: str) -> dict[str, Any]:
    """``make_learner(name, ...)``'s defaults: ``conf/algo/<name>.yaml`` and the learning
    options of ``conf/learning/paper.yaml`` (SPEC §10: every §10b option off) — the one
    place each default is written — with the env-side options left to the env."""
    from uavmec.training.config import ENV_SIDE_KEYS, options_of, yaml_values

    learning = {k: v for k, v in yaml_values("learning", "paper").items()
                if k not in ENV_SIDE_KEYS}
    out = options_of(yaml_values("algo", name), learning)
    out.pop("name")
    return {**out, "tau": TAU_DEFAULT, "device": None, "seed": None}


class _Defaults(Mapping):
    """``make_learner``'s defaults of every registered algorithm (:func:`_algorithm_defaults`),
    read from its YAML when asked."""

    def __getitem__(self, name: str) -> dict[str, Any]:
        from uavmec.training.config import ALGORITHMS

        if name not in ALGORITHMS:
            raise KeyError(name)
        return _algorithm_defaults(name)

    def __iter__(self):
        from uavmec.training.config import ALGORITHMS

        return iter(ALGORITHMS)

    def __len__(self) -> int:
        from uavmec.training.config import ALGORITHMS

        return len(ALGORITHMS)


_DEFAULTS: Mapping[str, dict[str, Any]] = _Defaults()
"""Hyper-parameters each algorithm accepts, with defaults (SPEC §10)."""


@torch.no_grad()
def common_init_(params: TensorDictBase) -> TensorDictBase:
    """Give every agent agent 0's initial weights, in place (FedAvg's broadcast of one model).

    Agents initialised independently have hidden units in unrelated orders, so averaging
    their weights (federation) mixes unrelated features; from one common start the
    rounds average networks whose units correspond (McMahan et al. 2017, Fig. 1).
    """
    for leaf in params.values(include_nested=True, leaves_only=True):
        if leaf.ndim > 0:
            leaf.data.copy_(leaf.data[:1].expand_as(leaf))
    return params


def build_maddpg(env_cfg: EnvConfig, net: NetworkConfig, hp: Mapping[str, Any],
                 common: Mapping[str, Any]) -> tuple[TwoGroupLoss, None]:
    """MADDPG's loss (the registry's ``build``: ``hp`` every option, ``common`` the critic and
    actor options every loss takes)."""
    return MADDPGLoss.from_config(env_cfg, net=net, gamma=hp["gamma"], device=hp["device"],
                                  **common), None


def build_frl(env_cfg: EnvConfig, net: NetworkConfig, hp: Mapping[str, Any],
              common: Mapping[str, Any]) -> tuple[TwoGroupLoss, Federation | None]:
    """FRL's loss and its federation (the registry's ``build``)."""
    loss = FRLLoss.from_config(env_cfg, net=net, gamma=hp["gamma"],
                               use_local_critics=hp["use_local_critics"],
                               twin_global=hp["twin_global"], policy_noise=hp["policy_noise"],
                               noise_clip=hp["noise_clip"], device=hp["device"], **common)
    if hp["federation_init"] not in ("independent", "common"):
        raise ValueError(f"federation_init must be independent or common, got "
                         f"{hp['federation_init']!r}")
    if hp["federation_init"] == "common":
        common_init_(loss.uav_actor_params)
        common_init_(loss.target_uav_actor_params)
    federation = None
    if hp["federation_every"] is not None:
        federation = Federation(num_agents=env_cfg.num_uavs, weight=hp["federation_weight"],
                                every=int(hp["federation_every"]))
    return loss, federation


def _register_builtins() -> None:
    """Attach the builders to the entries ``uavmec.training.config`` registered (their
    configs and FRL's ``learning_keys`` are declared there, so that run keys need no learner)."""
    from uavmec.training.config import register_algorithm

    register_algorithm("maddpg", build=build_maddpg)
    register_algorithm("frl", build=build_frl)


_register_builtins()


def resolved_options(algo: str, **hyper: Any) -> dict[str, Any]:
    """Every option :func:`make_learner` ``(algo, **hyper)`` runs with: ``algo``'s defaults
    (:data:`_DEFAULTS`) with ``hyper`` on top, unknown keys refused by name; ``learn`` a tuple.
    What a record states as the options a run ran (``"options"``: no null left)."""
    if algo not in _DEFAULTS:
        raise ValueError(f"unknown algo {algo!r}; choices: {', '.join(_DEFAULTS)}")
    unknown = sorted(set(hyper) - set(_DEFAULTS[algo]))
    if unknown:
        raise ValueError(f"unknown hyper-parameter {unknown[0]!r} for algo {algo!r}; "
                         f"valid: {', '.join(sorted(_DEFAULTS[algo]))}")
    hp = {**_DEFAULTS[algo], **hyper}
    if isinstance(hp["learn"], (list, tuple)):
        hp["learn"] = tuple(str(x) for x in hp["learn"])
    return hp


def make_learner(algo: str, env_cfg: EnvConfig, *, net: NetworkConfig | str | Mapping[str, Any],
                 **hyper: Any) -> Learner:
    """Build fresh networks, the loss and a :class:`Learner` for ``algo`` ∈ {"frl", "maddpg"}.

    Args:
        algo: ``"frl"`` or ``"maddpg"``.
        env_cfg: environment config (sizes of observations, actions and state).
        net: hidden sizes (a :class:`NetworkConfig`, a preset name, or a mapping).
        **hyper: see ``_DEFAULTS[algo]``; ``federation_every=None`` (FRL) disables
            federation; ``seed`` makes the network initialisation reproducible
            without touching the global RNG. Unknown keys are refused by name.
    """
    hp = resolved_options(algo, **hyper)
    for key in ("n_step",):
        if isinstance(hp[key], bool) or not isinstance(hp[key], int) or hp[key] < 1:
            raise ValueError(f"{key} must be an integer ≥ 1, got {hp[key]!r}")
    for key in ("prefill_greedy", "prefill_random", "validation_every"):
        if isinstance(hp[key], bool) or not isinstance(hp[key], int) or hp[key] < 0:
            raise ValueError(f"{key} must be an integer ≥ 0 (iterations), got {hp[key]!r}")
    v = hp["validation_episodes"]
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise ValueError(f"validation_episodes must be an integer ≥ 1, got {v!r}")
    if not 0.0 < float(hp["prior_scale"]) <= 2.0:
        raise ValueError(f"prior_scale must be in (0, 2], got {hp['prior_scale']}")
    if hp["critic_arch"] not in CRITIC_ARCHS:
        raise ValueError(f"critic_arch must be one of {', '.join(CRITIC_ARCHS)}, got "
                         f"{hp['critic_arch']!r}")
    actor_options = {"score_head": hp["score_head"], "move_head": hp["move_head"],
                     "prior": hp["prior"],
                     "prior_scale": float(hp["prior_scale"]), "learn": hp["learn"],
                     "score_centring": bool(hp["score_centring"]), "bs_head": str(hp["bs_head"])}
    common = {"critic_layernorm": bool(hp["critic_layernorm"]),
              "critic_move_features": bool(hp["critic_move_features"]),
              "critic_afterstate": bool(hp["critic_afterstate"]),
              "critic_arch": str(hp["critic_arch"]),
              "reward_centering": bool(hp["reward_centering"]), **actor_options}
    if isinstance(net, str):
        net = NetworkConfig.preset(net)
    elif not isinstance(net, NetworkConfig):
        net = NetworkConfig.from_dict(net)
    from uavmec.training.config import ALGORITHMS

    build = ALGORITHMS[algo].build
    if build is None:
        raise ValueError(f"algo {algo!r} is registered without a `build` function")
    with torch.random.fork_rng(devices=[], enabled=hp["seed"] is not None):
        if hp["seed"] is not None:
            torch.manual_seed(int(hp["seed"]))
        loss, federation = build(env_cfg, net, hp, common)
    learner = Learner(loss, critic_lr=hp["critic_lr"], actor_lr=hp["actor_lr"], tau=hp["tau"],
                      policy_delay=int(hp["policy_delay"]), federation=federation,
                      action_reg=float(hp["action_reg"]),
                      max_grad_norm=hp["max_grad_norm"], target_update=str(hp["target_update"]),
                      critic_warmup=int(hp["critic_warmup"]),
                      compile_update=hp["compile_update"])
    learner.n_step = int(hp["n_step"])
    learner.prior = str(hp["prior"])
    learner.prefill = {"greedy": int(hp["prefill_greedy"]), "random": int(hp["prefill_random"])}
    learner.validation = {"every": int(hp["validation_every"]),
                          "episodes": int(hp["validation_episodes"])}
    return learner

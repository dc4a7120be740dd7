"""Actors: one MLP per UAV (batched, own parameters) and one for the BS (SPEC §10).

Also holds :class:`NetworkConfig`, the hidden sizes of every network, since the
actors and critics share it.

Every UAV has its **own** parameters: :class:`~uavmec.models.stacked.StackedMLP`
(``MultiAgentMLP(share_params=False)``'s maths and initial weights, run as batched
matrix products) stacks them along a leading agent dim (each leaf ``[M, ...]``), which is what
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

from uavmec.env.config import EnvConfig
from uavmec.env.observations import (bs_observed_backlogs, bs_observed_channel,
                                     uav_device_features)
from uavmec.models.stacked import StackedMLP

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


UAV_PARTS: tuple[str, ...] = ("move", "score", "power", "weight", "cpu")
"""Named parts of the UAV action (SPEC §9 layout order)."""
BS_PARTS: tuple[str, ...] = ("bs_score", "bs_cpu")
"""Named parts of the BS action."""
LEARNABLE_PARTS: tuple[str, ...] = UAV_PARTS + BS_PARTS
"""Values ``algo.learn`` may list (``all`` = every part)."""


def action_part_masks(env_cfg: EnvConfig, learn: tuple[str, ...] | list[str] | str = "all"
                      ) -> tuple[torch.Tensor, torch.Tensor]:
    """0/1 masks over the UAV ``[A_U]`` and BS ``[A_B]`` action entries the actor controls.

    ``learn`` lists parts of :data:`LEARNABLE_PARTS` (or is ``"all"``); entries not
    listed are taken from the prior unchanged.
    """
    parts = set(LEARNABLE_PARTS) if learn in ("all", ["all"], ("all",)) else set(learn)
    unknown = sorted(parts - set(LEARNABLE_PARTS))
    if unknown:
        raise ValueError(f"learning.learn: unknown part {unknown[0]!r}; choose from "
                         f"{', '.join(LEARNABLE_PARTS)} or all")
    k, l, m = env_cfg.num_devices, env_cfg.hop2_subcarriers, env_cfg.num_uavs
    sizes = {"move": 2, "score": k, "power": 1, "weight": l, "cpu": 1}
    uav = torch.cat([torch.full((sizes[p],), float(p in parts)) for p in UAV_PARTS])
    bs = torch.cat([torch.full((m * l,), float("bs_score" in parts)),
                    torch.full((m,), float("bs_cpu" in parts))])
    return uav, bs


class PerAgentLinear(nn.Module):
    """M independent affine maps: ``y[..., m, :, :] = x[..., m, :, :] @ W_m + b_m``.

    Input ``[*, M, K, n_in]`` (K items per agent, the same map for all K items of
    one agent) -> ``[*, M, K, n_out]``. Weights ``[M, n_in, n_out]`` keep the
    leading agent dim federation mixes. Initialised like ``nn.Linear``.
    """

    def __init__(self, n_agents: int, n_in: int, n_out: int, *,
                 device: torch.device | str | None = None) -> None:
        super().__init__()
        bound = 1.0 / n_in ** 0.5
        self.weight = nn.Parameter(torch.empty(n_agents, n_in, n_out, device=device)
                                   .uniform_(-bound, bound))
        self.bias = nn.Parameter(torch.empty(n_agents, 1, n_out, device=device)
                                 .uniform_(-bound, bound))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        # agent-leading [M, B·K, n_in] and one baddbmm (the weight as stored, so its gradient
        # comes out contiguous); the output is an agent-leading view that the next layer's
        # movedim turns back without a copy. ≈ 20 % faster than the einsum
        # "...mkf,mfh->...mkh" for the device critic's chain (docs/performance.md).
        m, k = self.weight.shape[0], x.shape[-2]
        lead = x.shape[:-3]
        h = x.movedim(-3, 0).reshape(m, -1, x.shape[-1])
        out = torch.baddbmm(self.bias, h, self.weight)
        return out.reshape(m, *lead, k, out.shape[-1]).movedim(0, -3)


class SharedScoreUavNet(nn.Module):
    """UAV actor body whose K device scores come from one per-device head (SPEC §10b).

    A trunk (one MLP per UAV) maps the whole observation to the non-score outputs
    (move, power, weights, cpu); the score of device k is ``g_m(x_{m,k}, c_m)``, the
    same small MLP ``g_m`` for every device, ``x_{m,k}`` the device's own 8
    observation entries (:func:`uav_device_features`) and ``c_m`` a context that
    does not depend on the device order (the mean of the device features and the
    UAV's own position, velocity, the UAV positions and t/T). Permuting
    the devices in the observation therefore permutes the scores (equivariance):
    "schedule the oldest" is one function of a device's features, not K outputs.

    With ``attend_move`` the move also gets a permutation-invariant part: a second
    per-device head gives logits ``ℓ_{m,k}``, and the move pre-activation is the
    trunk's plus ``κ_m·v/√(|v|² + (D/W)²)`` with ``v = Σ_k softmax(ℓ)_k·(x̂_k − x_m)/W``:
    a step toward a soft choice of devices ("fly toward the device that matters
    most" is then a function of one device's features), of unit length beyond one
    step D and proportional within it. κ_m is learned per UAV (initially 1.5:
    tanh(1.5) ≈ 0.9 of a full step, away from saturation).

    With ``cell_move`` (``move_head=cell``) the soft choice is restricted to the
    devices of the UAV's own Voronoi cell (nearest UAV = this one), computed from
    the UAV's own observation (its position, the devices' relative positions and
    all UAV positions). Over the whole area the untrained head (near-uniform
    weights) flies every UAV to the same centroid; over its cell, it flies each
    toward its cell's centroid — a Lloyd step, spreading the UAVs. A UAV with an
    empty cell attends over all devices.
    Returns pre-activations ``[*, M, A_U]`` in the SPEC §9 layout.
    """

    def __init__(self, env_cfg: EnvConfig, *, hidden: tuple[int, ...],
                 activation: type[nn.Module], head_hidden: int = 32,
                 layernorm: bool = False, attend_move: bool = False, cell_move: bool = False,
                 cell_score: bool = False, device: torch.device | str | None = None) -> None:
        super().__init__()
        self.cell_move = cell_move
        self.cell_score = cell_score
        attend_move = attend_move or cell_move
        self.k = env_cfg.num_devices
        self.m = env_cfg.num_uavs
        self.n_rest = env_cfg.uav_action_dim - self.k
        self.trunk = _multi_mlp(n_in=env_cfg.uav_obs_dim, n_out=self.n_rest,
                                n_agents=self.m, hidden=hidden, activation=activation,
                                layernorm=layernorm, device=device)
        n_dev = 8 + int(cell_score)
        n_feat = n_dev + n_dev + (env_cfg.uav_obs_dim - 8 * self.k)
        self.head_in = PerAgentLinear(self.m, n_feat, head_hidden, device=device)
        self.head_act = activation()
        self.head_out = PerAgentLinear(self.m, head_hidden, 1, device=device)
        self.attend_move = attend_move
        if attend_move:
            self.move_in = PerAgentLinear(self.m, n_feat, head_hidden, device=device)
            self.move_out = PerAgentLinear(self.m, head_hidden, 1, device=device)
            self.move_gain = nn.Parameter(torch.full((self.m, 1), 1.5, device=device))
            self.step_frac = env_cfg.max_step_m / env_cfg.area_m

    def last_layers(self) -> list[torch.Tensor]:
        """Parameters of the output layers (zeroed for a residual policy)."""
        out = [*_mlp_last_layer(self.trunk), self.head_out.weight, self.head_out.bias]
        if self.attend_move:
            out += [self.move_gain]
        return out

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        rest = self.trunk(obs)                                   # [*, M, A_U − K]
        feats = uav_device_features(obs, self.k)                 # [*, M, K, 8]
        cell = (own_cell(obs, feats, self.k, self.m)
                if self.cell_move or self.cell_score else None)  # [*, M, K]
        if self.cell_score:
            feats = torch.cat([feats, cell.unsqueeze(-1).to(feats.dtype)], -1)  # [*, M, K, 9]
        # context shared by all devices, invariant to their order: the mean device
        # features and the UAV's own (non-device) entries
        ctx = torch.cat([feats.mean(-2), obs[..., 8 * self.k:]], -1)
        ctx = ctx.unsqueeze(-2).expand(*feats.shape[:-1], ctx.shape[-1])
        x = torch.cat([feats, ctx], -1)
        scores = self.head_out(self.head_act(self.head_in(x))).squeeze(-1)   # [*, M, K]
        move = rest[..., :2]
        if self.attend_move:
            logits = self.move_out(self.head_act(self.move_in(x))).squeeze(-1)   # [*, M, K]
            if self.cell_move:
                logits = logits.masked_fill(~cell, -1e4)
            weights = torch.softmax(logits, -1)
            toward = (weights.unsqueeze(-1) * feats[..., 2:4]).sum(-2)          # [*, M, 2]
            # a direction of length ≤ 1, ∝ distance within one step D (soft-normalised)
            direction = toward * torch.rsqrt(toward.pow(2).sum(-1, keepdim=True)
                                             + self.step_frac ** 2)
            move = move + self.move_gain * direction
        return torch.cat([move, scores, rest[..., 2:]], dim=-1)


class SharedBsNet(nn.Module):
    """BS actor body that treats the UAVs alike (``bs_head=shared``): one small MLP for every
    (UAV, subcarrier) score and one for every UAV's CPU weight (SPEC §9 BS layout).

    Score s_{m,l} = g(gain_{m,l}, interference_{m,l}, backlogs_m, c) and CPU weight
    u_m = h(mean_l gain_{m,l}, mean_l interference_{m,l}, backlogs_m, c): ``backlogs_m``
    the stage-1, 2, 3 backlogs of UAV m in the BS observation, ``c`` a context invariant to
    the UAV order (the mean of those per-UAV features, the mean A^B and t/T). Permuting the
    UAVs permutes the outputs. An MLP over the whole observation gives every UAV its own
    bias, so its untrained scores are a fixed priority order among the UAVs; on one hop-2
    subcarrier that order starves the UAVs ranked last. Here the order comes from each
    UAV's own features.
    Returns pre-activations ``[*, 1, M·L + M]``.
    """

    def __init__(self, env_cfg: EnvConfig, *, hidden: int = 32, activation: type[nn.Module],
                 device: torch.device | str | None = None) -> None:
        super().__init__()
        self.cfg = env_cfg
        n_in = 5 + 5 + 2        # own entries, their mean over the UAVs, mean A^B and t/T
        self.score = nn.Sequential(nn.Linear(n_in, hidden, device=device), activation(),
                                   nn.Linear(hidden, 1, device=device))
        self.cpu_head = nn.Sequential(nn.Linear(n_in, hidden, device=device), activation(),
                                      nn.Linear(hidden, 1, device=device))

    def last_layers(self) -> list[torch.Tensor]:
        """Parameters of the output layers (zeroed for a residual policy)."""
        return [self.score[-1].weight, self.score[-1].bias,
                self.cpu_head[-1].weight, self.cpu_head[-1].bias]

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        k = self.cfg.num_devices
        gain, interf = bs_observed_channel(self.cfg, obs)                   # [*, M, L] each
        backlog = torch.stack(bs_observed_backlogs(self.cfg, obs), -1)      # [*, M, 3]
        per_uav = torch.cat([gain.mean(-1, keepdim=True), interf.mean(-1, keepdim=True),
                             backlog], -1)                                  # [*, M, 5]
        ctx = torch.cat([per_uav.mean(-2), obs[..., 0, :k].mean(-1, keepdim=True),
                         obs[..., 0, -1:]], -1)
        per_sub = torch.cat([gain.unsqueeze(-1), interf.unsqueeze(-1),
                             backlog.unsqueeze(-2).expand(*gain.shape, 3)], -1)  # [*, M, L, 5]
        c_sub = ctx.unsqueeze(-2).unsqueeze(-2).expand(*gain.shape, ctx.shape[-1])
        scores = self.score(torch.cat([per_sub, c_sub], -1)).squeeze(-1)    # [*, M, L]
        c_uav = ctx.unsqueeze(-2).expand(*per_uav.shape[:-1], ctx.shape[-1])
        cpu = self.cpu_head(torch.cat([per_uav, c_uav], -1)).squeeze(-1)   # [*, M]
        return torch.cat([scores.flatten(-2), cpu], -1).unsqueeze(-2)


def own_cell(obs: torch.Tensor, feats: torch.Tensor, k: int, m: int) -> torch.Tensor:
    """``[*, M, K]`` bool: device k lies in UAV m's Voronoi cell, from m's own observation.

    Reads (SPEC §9 layout, area units) the UAV's position ``obs[8K:8K+2]``, all UAV
    positions ``obs[8K+4:8K+4+2M]`` and the devices' relative positions ``feats[..., 2:4]``.
    Ties count as members (both UAVs attend).
    """
    own = obs[..., 8 * k:8 * k + 2]                                          # [*, M, 2]
    uavs = obs[..., 8 * k + 4:8 * k + 4 + 2 * m].unflatten(-1, (m, 2))       # [*, M, M, 2]
    rel = feats[..., 2:4]                                                    # [*, M, K, 2]
    dev = own.unsqueeze(-2) + rel                                            # [*, M, K, 2]
    to_all = torch.linalg.vector_norm(dev.unsqueeze(-2) - uavs.unsqueeze(-3), dim=-1)  # [*, M, K, M]
    mine = torch.linalg.vector_norm(rel, dim=-1)                            # [*, M, K]
    return mine <= to_all.amin(-1) + 1e-6


class ActionHead(nn.Module):
    """Pre-activations -> actions in [-1, 1]: ``tanh(u)``, or residual on a prior.

    Without a prior: ``a = tanh(u)``. With a prior (residual policy learning,
    Silver et al. 2018; SPEC §10b): ``a = clip(a_prior + β·mask·tanh(u), −1, 1)``,
    ``mask`` the entries the actor controls (``algo.learn``); the body's output
    layer starts at zero, so the untrained policy is exactly the prior.

    ``centre`` (a slice of the action, ``algo.score_centring``): the residual on those
    entries has its mean over them removed. For the K hop-1 scores of one UAV a common
    shift changes no order among them; it only pushes the top of greedy's scores into
    the clip at 1, where their order (the age order) is lost to ties.
    """

    def __init__(self, body: nn.Module, *, residual: bool = False, scale: float = 0.5,
                 mask: torch.Tensor | None = None, centre: slice | None = None) -> None:
        super().__init__()
        self.body = body
        self.residual = residual
        self.scale = float(scale)
        self.centre = centre
        # a constant, deliberately not a buffer: functional params and federation see
        # only what is learned
        self.mask = mask if mask is not None else torch.ones(1)
        if residual:
            with torch.no_grad():
                for p in _last_layers(body):
                    p.zero_()

    def forward(self, obs: torch.Tensor, prior: torch.Tensor | None = None) -> torch.Tensor:
        u = self.body(obs)
        if not self.residual:
            return torch.tanh(u)
        mask = self.mask.to(u.device, u.dtype)
        res = self.scale * mask * torch.tanh(u)
        if self.centre is not None:
            c = self.centre
            part = res[..., c]
            res = torch.cat([res[..., :c.start], part - part.mean(-1, keepdim=True),
                             res[..., c.stop:]], dim=-1)
        return (prior + res).clamp(-1.0, 1.0)


def _mlp_last_layer(mlp: StackedMLP) -> list[torch.Tensor]:
    return mlp.last_layer()


def _last_layers(body: nn.Module) -> list[torch.Tensor]:
    if isinstance(body, (SharedScoreUavNet, SharedBsNet)):
        return body.last_layers()
    return _mlp_last_layer(body)


def _multi_mlp(*, n_in: int, n_out: int, n_agents: int, hidden: tuple[int, ...],
               activation: type[nn.Module], layernorm: bool = False,
               device: torch.device | str | None) -> StackedMLP:
    """``n_agents`` independent MLPs ``[*, n_agents, n_in] -> [*, n_agents, n_out]`` (linear out)."""
    return StackedMLP(n_agents, n_in, n_out, hidden=hidden, activation_class=activation,
                      layernorm=layernorm, device=device)


def make_uav_actor(env_cfg: EnvConfig, *, net: NetworkConfig,
                   device: torch.device | str | None = None, score_head: str = "mlp",
                   move_head: str = "mlp", prior: str = "none", prior_scale: float = 0.5,
                   mask: torch.Tensor | None = None, score_centring: bool = False
                   ) -> TensorDictModule:
    """μ_m(o_m) for all M UAVs: ``("uav","observation") [*,M,O_U] -> ("uav","action") [*,M,A_U]``.

    Args:
        score_head: ``"mlp"`` (K score outputs of the MLP), ``"shared"``
            (:class:`SharedScoreUavNet`) or ``"cell"`` (shared, each device's features
            also saying whether it lies in the UAV's own Voronoi cell).
        move_head: ``"mlp"``, ``"attend"`` or ``"cell"`` (with ``score_head="shared"``: the
            move attends over all devices, or over the UAV's Voronoi cell; see
            :class:`SharedScoreUavNet`).
        prior: ``"none"`` or a prior name; with a prior the module also reads
            ``("uav","prior_action")`` and is residual on it (:class:`ActionHead`).
        score_centring: with a prior, centre the score residual over the K devices.

    Examples:
        >>> cfg = EnvConfig(num_uavs=3, num_devices=4, hop2_subcarriers=2)
        >>> actor = make_uav_actor(cfg, net=NetworkConfig(actor_hidden=(8,)))
        >>> actor.out_keys
        [('uav', 'action')]
    """
    if move_head not in ("mlp", "attend", "cell"):
        raise ValueError(f"move_head must be mlp, attend or cell, got {move_head!r}")
    if move_head in ("attend", "cell") and score_head not in ("shared", "cell"):
        raise ValueError(f"move_head={move_head} needs score_head=shared or cell (per-device "
                         f"heads)")
    if score_head == "mlp":
        body: nn.Module = _multi_mlp(n_in=env_cfg.uav_obs_dim, n_out=env_cfg.uav_action_dim,
                                     n_agents=env_cfg.num_uavs, hidden=net.actor_hidden,
                                     activation=net.activation_class, device=device)
    elif score_head in ("shared", "cell"):
        body = SharedScoreUavNet(env_cfg, hidden=net.actor_hidden,
                                 activation=net.activation_class,
                                 attend_move=move_head == "attend",
                                 cell_move=move_head == "cell",
                                 cell_score=score_head == "cell", device=device)
    else:
        raise ValueError(f"score_head must be mlp, shared or cell, got {score_head!r}")
    residual = prior != "none"
    k = env_cfg.num_devices
    module = ActionHead(body, residual=residual, scale=prior_scale,
                        mask=None if mask is None else mask.to(device),
                        centre=slice(2, 2 + k) if score_centring else None)
    in_keys = [("uav", "observation")] + ([("uav", "prior_action")] if residual else [])
    return TensorDictModule(module, in_keys=in_keys, out_keys=[("uav", "action")])


def make_bs_actor(env_cfg: EnvConfig, *, net: NetworkConfig,
                  device: torch.device | str | None = None, prior: str = "none",
                  prior_scale: float = 0.5, mask: torch.Tensor | None = None,
                  bs_head: str = "mlp") -> TensorDictModule:
    """μ_BS(o_BS): ``("bs","observation") [*,1,O_B] -> ("bs","action") [*,1,A_B]``;
    ``bs_head``: ``"mlp"`` (one MLP on the observation) or ``"shared"`` (:class:`SharedBsNet`)."""
    if bs_head == "mlp":
        body: nn.Module = _multi_mlp(n_in=env_cfg.bs_obs_dim, n_out=env_cfg.bs_action_dim,
                                     n_agents=1, hidden=net.actor_hidden,
                                     activation=net.activation_class, device=device)
    elif bs_head == "shared":
        body = SharedBsNet(env_cfg, activation=net.activation_class, device=device)
    else:
        raise ValueError(f"bs_head must be mlp or shared, got {bs_head!r}")
    residual = prior != "none"
    module = ActionHead(body, residual=residual, scale=prior_scale,
                        mask=None if mask is None else mask.to(device))
    in_keys = [("bs", "observation")] + ([("bs", "prior_action")] if residual else [])
    return TensorDictModule(module, in_keys=in_keys, out_keys=[("bs", "action")])


def make_joint_policy(uav_actor: TensorDictModule, bs_actor: TensorDictModule) -> TensorDictSequential:
    """The decentralised joint policy (both groups) used as the collector policy.

    The returned sequence holds the very modules given (no copy), so an optimizer
    or federation step on their parameters is seen by the collector at once.
    Exploration noise is added on top of it by the training loop.
    """
    return TensorDictSequential(uav_actor, bs_actor)


def make_actors(env_cfg: EnvConfig, *, net: NetworkConfig,
                device: torch.device | str | None = None, score_head: str = "mlp",
                move_head: str = "mlp", prior: str = "none", prior_scale: float = 0.5,
                learn: tuple[str, ...] | list[str] | str = "all", score_centring: bool = False,
                bs_head: str = "mlp") -> tuple[TensorDictModule, TensorDictModule]:
    """``(uav_actor, bs_actor)`` freshly initialised (options: see :func:`make_uav_actor`)."""
    if prior == "none" and learn not in ("all", ["all"], ("all",)):
        raise ValueError("learning.learn restricts what the actor controls on top of a prior; "
                         "set learning.prior=greedy or leave learning.learn=all")
    uav_mask, bs_mask = action_part_masks(env_cfg, learn)
    return (make_uav_actor(env_cfg, net=net, device=device, score_head=score_head,
                           move_head=move_head, prior=prior, prior_scale=prior_scale, mask=uav_mask,
                           score_centring=score_centring),
            make_bs_actor(env_cfg, net=net, device=device, prior=prior,
                          prior_scale=prior_scale, mask=bs_mask, bs_head=bs_head))

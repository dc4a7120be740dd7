"""Heuristic policies of SPEC §11, batched TensorDictModules writing the env's action keys.

* :class:`RandomPolicy`: uniform actions in [−1, 1].
* :class:`GreedyPolicy`: max-age-first at both hops.
* :class:`StaticPolicy`: UAVs hover at k-means centres of the devices, scores as greedy.
* :class:`ObservedGreedyPolicy` (``greedy_obs``): greedy's observation-only twin, each
  agent acting on its own observation (the UAV-tier age A^U where greedy reads A^B).

The first three read the environment's ``("info", ...)`` entries (device positions,
stages, BS-tier AoI, backlogs), i.e. they are privileged baselines, not learned agents;
``greedy_obs`` is decentralised, like the learned actors, and is the greedy prior
(SPEC §10b: a prior never reads what its agent does not observe).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import Tensor

from uavmec import registry as _registry
from uavmec.env.config import EnvConfig
from uavmec.env.observations import (bs_observed_backlogs, uav_device_features,
                                     uav_observed_positions)
from uavmec.physics import horizontal_distance, nearest_uav

UAV_ACTION = ("uav", "action")
BS_ACTION = ("bs", "action")


def priority_to_action(x: Tensor, dim: int | tuple[int, ...] = -1) -> Tensor:
    """Priorities x ≥ 0 → actions 2x/max(x) − 1 over ``dim``; all zero → −1 (SPEC §11)."""
    top = x.amax(dim=dim, keepdim=True)
    return torch.where(top > 0, 2.0 * x / top.clamp_min(1e-30) - 1.0, torch.full_like(x, -1.0))


class HeuristicPolicy(TensorDictModuleBase):
    """The base of every heuristic: reads the env's ``("info", …)`` entries (``in_keys``),
    writes its two action entries (``out_keys``) in [−1, 1]; ``forward(td)`` on any leading
    batch shape. Subclass it and :func:`register_heuristic` the class (a new heuristic:
    docs/guides/add-an-algorithm.md)."""

    in_keys: list = [("info", "aoi_bs"), ("info", "stage"), ("info", "dev_pos"),
                     ("info", "uav_pos"), ("info", "hop2_backlog_bits"),
                     ("info", "bs_backlog_cycles")]
    out_keys: list = [UAV_ACTION, BS_ACTION]

    def __init__(self, cfg: EnvConfig) -> None:
        super().__init__()
        self.cfg = cfg

    # shared pieces ----------------------------------------------------------
    def _fixed_parts(self, td: TensorDictBase, move: Tensor) -> tuple[Tensor, Tensor]:
        """Scores = A^B, full power, equal weights, full CPU; the BS by backlogs."""
        c = self.cfg
        aoi_bs = td.get(("info", "aoi_bs"))
        batch = aoi_bs.shape[:-1]
        scores = priority_to_action(aoi_bs).unsqueeze(-2).expand(*batch, c.num_uavs,
                                                                 c.num_devices)
        ones = torch.ones(*batch, c.num_uavs, 1, dtype=aoi_bs.dtype, device=aoi_bs.device)
        uav = torch.cat([move, scores, ones, ones.expand(*batch, c.num_uavs, c.hop2_subcarriers),
                         ones], dim=-1)
        hop2 = td.get(("info", "hop2_backlog_bits"))
        sub = hop2.unsqueeze(-1).expand(*batch, c.num_uavs, c.hop2_subcarriers)
        sub = priority_to_action(sub, dim=(-2, -1)).flatten(-2)
        cpu = priority_to_action(td.get(("info", "bs_backlog_cycles")))
        bs = torch.cat([sub, cpu], dim=-1).unsqueeze(-2)
        return uav, bs

    @staticmethod
    def _toward(uav_xy: Tensor, target: Tensor, active: Tensor, max_step: float) -> Tensor:
        """Move action for a step of min(D, distance) toward ``target``; 0 where not active."""
        delta = target - uav_xy
        dist = torch.linalg.vector_norm(delta, dim=-1, keepdim=True)
        step = torch.minimum(dist, torch.full_like(dist, max_step))
        move = delta / dist.clamp_min(1e-9) * step / max_step
        return torch.where(active.unsqueeze(-1), move, torch.zeros_like(move))


class GreedyPolicy(HeuristicPolicy):
    """Max-age-first at both hops (SPEC §11).

    Each UAV flies toward the device with the largest A^B among the stage-0
    devices whose nearest UAV it is (ties: lower index), hovering if there is none.
    """

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        c = self.cfg
        aoi_bs = td.get(("info", "aoi_bs"))
        uav_xy, dev_xy = td.get(("info", "uav_pos")), td.get(("info", "dev_pos"))
        near = nearest_uav(uav_xy, dev_xy)  # [*B, K]
        mine = near.unsqueeze(-2) == torch.arange(c.num_uavs, device=near.device).unsqueeze(-1)
        mine = mine & (td.get(("info", "stage")) == 0).unsqueeze(-2)  # [*B, M, K]
        age = torch.where(mine, aoi_bs.unsqueeze(-2), torch.full_like(mine, -1.0, dtype=aoi_bs.dtype))
        best = age.argmax(dim=-1)  # first maximum → lower device index
        target = torch.gather(dev_xy, -2, best.unsqueeze(-1).expand(*best.shape, 2))
        move = self._toward(uav_xy, target, mine.any(-1), c.max_step_m)
        uav, bs = self._fixed_parts(td, move)
        td.set(UAV_ACTION, uav)
        td.set(BS_ACTION, bs)
        return td


def kmeans_centres(points: Tensor, num_centres: int, *, iters: int = 25) -> Tensor:
    """Batched Lloyd's k-means, deterministic init at evenly spaced points: ``[*B, M, 2]``."""
    k = points.shape[-2]
    init = torch.linspace(0, k - 1, num_centres, device=points.device).round().long()
    centres = points[..., init, :].clone()
    for _ in range(iters):
        assign = horizontal_distance(centres, points).argmin(dim=-2)  # [*B, K]
        one_hot = (assign.unsqueeze(-2) == torch.arange(num_centres, device=points.device)
                   .unsqueeze(-1)).to(points.dtype)  # [*B, M, K]
        count = one_hot.sum(-1, keepdim=True)
        mean = one_hot @ points / count.clamp_min(1.0)
        centres = torch.where(count > 0, mean, centres)
    return centres


def assign_centres(uav_xy: Tensor, centres: Tensor) -> Tensor:
    """Greedy nearest-pair assignment of UAVs to centres (M rounds): ``[*B, M]`` centre index."""
    m = uav_xy.shape[-2]
    dist = horizontal_distance(uav_xy, centres)  # [*B, M(uav), M(centre)]
    out = torch.full(dist.shape[:-1], -1, dtype=torch.long, device=dist.device)
    big = torch.finfo(dist.dtype).max
    for _ in range(m):
        flat = dist.flatten(-2).argmin(-1)
        u, c = flat // m, flat % m
        out.scatter_(-1, u.unsqueeze(-1), c.unsqueeze(-1))
        dist = dist.scatter(-2, u[..., None, None].expand(*u.shape, 1, m), big)
        dist = dist.scatter(-1, c[..., None, None].expand(*c.shape, m, 1), big)
    return out


class StaticPolicy(HeuristicPolicy):
    """UAVs fly to and hover at k-means centres of the devices; scores as greedy (SPEC §11)."""

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        c = self.cfg
        uav_xy, dev_xy = td.get(("info", "uav_pos")), td.get(("info", "dev_pos"))
        centres = kmeans_centres(dev_xy, c.num_uavs)
        which = assign_centres(uav_xy, centres)
        target = torch.gather(centres, -2, which.unsqueeze(-1).expand(*which.shape, 2))
        active = torch.ones(which.shape, dtype=torch.bool, device=which.device)
        move = self._toward(uav_xy, target, active, c.max_step_m)
        uav, bs = self._fixed_parts(td, move)
        td.set(UAV_ACTION, uav)
        td.set(BS_ACTION, bs)
        return td


class RandomPolicy(HeuristicPolicy):
    """Uniform actions in [−1, 1] from its own seeded generator."""

    def __init__(self, cfg: EnvConfig, *, seed: int = 0) -> None:
        super().__init__(cfg)
        self.seed = seed
        self._gen: torch.Generator | None = None

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        c = self.cfg
        ref = td.get(("info", "aoi_bs"))
        if self._gen is None or self._gen.device != ref.device:
            self._gen = torch.Generator(device=ref.device).manual_seed(self.seed)
        batch = ref.shape[:-1]
        kw = {"generator": self._gen, "device": ref.device, "dtype": ref.dtype}
        td.set(UAV_ACTION, torch.rand(*batch, c.num_uavs, c.uav_action_dim, **kw) * 2 - 1)
        td.set(BS_ACTION, torch.rand(*batch, 1, c.bs_action_dim, **kw) * 2 - 1)
        return td


class ObservedGreedyPolicy(HeuristicPolicy):
    """Greedy's observation-only twin: every agent reads its own observation only.

    UAV m finds, from its observation, the stage-0 devices whose nearest UAV it is
    (device and UAV positions), flies toward the one with the largest UAV-tier age
    A^U (ties: lower index; hovers if none) and scores devices by A^U; full power,
    equal weights, full CPU. The BS scores UAV m's subcarriers by its observed
    stage-2 backlog and weights its CPU by the stage-3 backlog, as greedy does (the
    BS observes those). Where greedy reads A^B, which no UAV observes, this reads
    A^U ≤ A^B.
    """

    in_keys: list = [("uav", "observation"), ("bs", "observation")]

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        c = self.cfg
        uav_obs, bs_obs = td.get(("uav", "observation")), td.get(("bs", "observation"))
        feats = uav_device_features(uav_obs, c.num_devices)           # [*B, M, K, 8]
        aoi, stage0 = feats[..., 0], feats[..., 4] > 0.5               # [*B, M, K]
        own, dev_xy, uav_xy = uav_observed_positions(c, uav_obs)
        near = horizontal_distance(uav_xy, dev_xy).argmin(dim=-2)      # [*B, M, K]
        me = torch.arange(c.num_uavs, device=near.device).unsqueeze(-1)
        mine = (near == me) & stage0
        age = torch.where(mine, aoi, torch.full_like(aoi, -1.0))
        best = age.argmax(dim=-1)                                      # first maximum
        target = torch.gather(dev_xy, -2, best[..., None, None].expand(*best.shape, 1, 2)
                              ).squeeze(-2)
        move = self._toward(own, target, mine.any(-1), c.max_step_m)
        batch = aoi.shape[:-2]
        ones = torch.ones(*batch, c.num_uavs, 1, dtype=aoi.dtype, device=aoi.device)
        uav = torch.cat([move, priority_to_action(aoi), ones,
                         ones.expand(*batch, c.num_uavs, c.hop2_subcarriers), ones], dim=-1)
        _, hop2, stage3 = bs_observed_backlogs(c, bs_obs)
        sub = hop2.unsqueeze(-1).expand(*batch, c.num_uavs, c.hop2_subcarriers)
        sub = priority_to_action(sub, dim=(-2, -1)).flatten(-2)
        bs = torch.cat([sub, priority_to_action(stage3)], dim=-1).unsqueeze(-2)
        td.set(UAV_ACTION, uav)
        td.set(BS_ACTION, bs)
        return td


class ObservedStaticPolicy(ObservedGreedyPolicy):
    """Static's observation-only twin (the ``static`` prior): UAV m runs k-means on the
    device positions it observes, assigns the UAVs it observes to the centres, and flies
    to its own; scores and the BS as :class:`ObservedGreedyPolicy`."""

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        c = self.cfg
        super().forward(td)                                             # scores, BS parts
        own, dev_xy, uav_xy = uav_observed_positions(c, td.get(("uav", "observation")))
        centres = kmeans_centres(dev_xy, c.num_uavs)                    # [*B, M, M, 2]
        which = assign_centres(uav_xy, centres)                         # [*B, M(observer), M]
        mine = which.diagonal(dim1=-2, dim2=-1)                         # [*B, M]
        target = torch.gather(centres, -2, mine[..., None, None].expand(*mine.shape, 1, 2)
                              ).squeeze(-2)
        active = torch.ones(mine.shape, dtype=torch.bool, device=mine.device)
        uav = td.get(UAV_ACTION).clone()
        uav[..., :2] = self._toward(own, target, active, c.max_step_m)
        td.set(UAV_ACTION, uav)
        return td


def register_heuristic(name: str, cls: type, *, seeded: bool = False) -> None:
    """Make ``cls`` (a :class:`HeuristicPolicy`) the heuristic ``name`` of the one policy
    registry (:mod:`uavmec.registry`): ``make_heuristic``, ``python -m uavmec.evaluate
    policy=<name>`` and, with a ``conf/algo/<name>.yaml`` holding ``name: <name>`` on the
    search path, the sweeps (``algo=<name>``). ``seeded``: ``cls(cfg, seed=…)`` gets the
    evaluation seed (a policy with its own randomness, as ``random``)."""
    if not (isinstance(cls, type) and issubclass(cls, TensorDictModuleBase)):
        raise TypeError(f"heuristic {name!r}: {cls!r} is not a TensorDictModuleBase class")
    _registry.register_heuristic(name, cls, seeded=seeded)


for _name, _cls in (("random", RandomPolicy), ("greedy", GreedyPolicy), ("static", StaticPolicy),
                    ("greedy_obs", ObservedGreedyPolicy)):
    register_heuristic(_name, _cls, seeded=_cls is RandomPolicy)
HEURISTICS = _registry.HEURISTICS
"""The registered heuristics by name (the registry's: :mod:`uavmec.registry`)."""


def make_heuristic(name: str, cfg: EnvConfig, *, seed: int = 0) -> HeuristicPolicy:
    """Build a registered heuristic by name (``seed``: the evaluation seed, for a seeded
    one); refuses unknown names listing the choices."""
    entry = HEURISTICS.get(name)
    if entry is None:
        raise ValueError(f"unknown policy `{name}`; choices: {', '.join(sorted(HEURISTICS))}")
    return entry.cls(cfg, seed=seed) if entry.seeded else entry.cls(cfg)

"""Federated aggregation of the UAV actors (SPEC §10, FRL).

Every ``E_f`` actor updates the UAV actors are mixed **synchronously**:
``θ_m ← Σ_j Ω_mj θ_j`` with ``Ω_mm = w`` and ``Ω_mj = (1 − w)/(M − 1)``, every
``θ_j`` read from one snapshot taken before any agent is overwritten. With
``StackedMLP`` (:mod:`uavmec.models.stacked`) each parameter leaf is stacked along a
leading agent dim ``[M, ...]``, so one round is an einsum over that dim per leaf.

Decisions (documented in ``docs/algorithms.md``):

* only the **online** UAV actor is mixed; target actors are not — they follow
  the mixed weights through the soft updates that come after;
* the BS actor and all critics are untouched;
* the write is in place (``param.data.copy_``), so the optimizer's references and
  its state (Adam moments per agent slice) are kept as they are.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torch import Tensor


def federation_matrix(num_agents: int, weight: float, *, dtype: torch.dtype = torch.float32,
                      device: torch.device | str | None = None) -> Tensor:
    """Ω ``[M, M]``: ``w`` on the diagonal, ``(1 − w)/(M − 1)`` elsewhere; rows sum to 1.

    ``w = 1`` is no federation, ``w = 1/M`` full averaging; ``M = 1`` gives ``[[1]]``.

    Examples:
        >>> federation_matrix(3, 0.5)
        tensor([[0.5000, 0.2500, 0.2500],
                [0.2500, 0.5000, 0.2500],
                [0.2500, 0.2500, 0.5000]])
    """
    if isinstance(num_agents, bool) or not isinstance(num_agents, int) or num_agents < 1:
        raise ValueError(f"num_agents must be an integer ≥ 1, got {num_agents!r}")
    if not 0.0 <= float(weight) <= 1.0:
        raise ValueError(f"federation weight w must be in [0, 1], got {weight}")
    if num_agents == 1:
        return torch.ones(1, 1, dtype=dtype, device=device)
    off = (1.0 - float(weight)) / (num_agents - 1)
    omega = torch.full((num_agents, num_agents), off, dtype=dtype, device=device)
    omega.fill_diagonal_(float(weight))
    return omega


@torch.no_grad()
def federate_(params: TensorDictBase, omega: Tensor) -> TensorDictBase:
    """Mix agent-stacked parameters in place, synchronously: ``θ_m ← Σ_j Ω_mj θ_j``.

    Args:
        params: a TensorDict whose every leaf has the agent dim first, ``[M, ...]``
            (e.g. ``loss.uav_actor_params``).
        omega: ``[M, M]`` mixing matrix (:func:`federation_matrix`).

    Returns:
        ``params``, updated in place (same tensors, new values).
    """
    m = omega.shape[0]
    leaves = list(params.items(include_nested=True, leaves_only=True))
    for key, leaf in leaves:
        if leaf.ndim == 0 or leaf.shape[0] != m:
            raise ValueError(f"federation needs every leaf stacked on a leading agent dim of "
                             f"size {m}; {key} has shape {tuple(leaf.shape)}")
    snapshot = {key: leaf.detach().clone() for key, leaf in leaves}   # one snapshot, all leaves
    for key, leaf in leaves:
        theta = snapshot[key]
        mixed = torch.einsum("mj,jk->mk", omega.to(theta), theta.reshape(m, -1))
        leaf.data.copy_(mixed.reshape(theta.shape))
    return params


class Federation:
    """Schedule of federation rounds: every ``every`` actor updates, mix with Ω(w).

    Args (keyword-only):
        num_agents: M.
        weight: w ∈ [0, 1] (self weight).
        every: E_f ≥ 1, actor updates between rounds.
    """

    def __init__(self, *, num_agents: int, weight: float = 0.5, every: int = 10) -> None:
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise ValueError(f"federation_every must be an integer ≥ 1, got {every!r}")
        self.weight = float(weight)
        self.every = every
        self.omega = federation_matrix(num_agents, weight)

    def due(self, actor_updates: int) -> bool:
        """Whether a round follows actor update number ``actor_updates`` (1-based)."""
        return actor_updates > 0 and actor_updates % self.every == 0

    def __call__(self, params: TensorDictBase) -> TensorDictBase:
        """One synchronous round on ``params`` (in place)."""
        return federate_(params, self.omega)

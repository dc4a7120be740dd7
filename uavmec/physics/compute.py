"""Work-conserving FIFO service of queued work (SPEC §3, §5, §7), batched.

Every task sits in exactly one stage with some remaining work. A *server* is a
(stage, UAV) pair: UAV m's CPU serves its stage-1 tasks, its hop-2 link its
stage-2 tasks, its BS CPU share its stage-3 tasks. Within one slot a server
works on its queue in FIFO order — by the slot the task entered the stage, ties
by lower device index — passing leftover capacity to the next task.
"""

from __future__ import annotations

import torch
from torch import Tensor


def fifo_service(remaining: Tensor, server: Tensor, order_key: Tensor, capacity: Tensor) -> Tensor:
    """Work done on each task this slot under FIFO with carry-over.

    Args:
        remaining: ``[*B, K]`` remaining work of each task (bits or cycles).
        server: ``[*B, K]`` long, the server id of each task; −1 = not queued.
        order_key: ``[*B, K]`` FIFO key (smaller first); must be distinct within a server.
        capacity: ``[*B, K]`` capacity of each task's server this slot (same unit as
            ``remaining``; equal for tasks of the same server).

    Returns:
        ``[*B, K]`` work served: ``clamp(capacity − work ahead in the queue, 0, remaining)``.
    """
    queued = server >= 0
    same = (server.unsqueeze(-1) == server.unsqueeze(-2)) & queued.unsqueeze(-1) & queued.unsqueeze(-2)
    ahead = same & (order_key.unsqueeze(-1) < order_key.unsqueeze(-2))  # [.., j, k]: j before k
    work_ahead = (ahead.to(remaining.dtype) * remaining.unsqueeze(-1)).sum(dim=-2)
    served = torch.minimum((capacity - work_ahead).clamp_min(0.0), remaining)
    return torch.where(queued, served, torch.zeros_like(served))


def bs_cpu_shares(weights: Tensor, busy: Tensor) -> Tensor:
    """Fractions of the BS CPU per UAV (SPEC §7): ``[*B, M]``.

    UAVs holding a stage-3 task share the capacity in proportion to their weight
    u_m; equal shares when all busy UAVs have weight 0; idle UAVs get nothing.
    """
    w = torch.where(busy, weights, torch.zeros_like(weights))
    total = w.sum(dim=-1, keepdim=True)
    n_busy = busy.sum(dim=-1, keepdim=True).to(weights.dtype)
    equal = busy.to(weights.dtype) / n_busy.clamp_min(1.0)
    return torch.where(total > 0, w / total.clamp_min(1e-30), equal)

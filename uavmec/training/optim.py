"""Adam for the learner: torch's fused kernel where it runs (CPU, CUDA), public API only.

A lean subclass that called ``torch._fused_adam_`` itself saved ≈ 1 ms of a 15–20 ms update at
the quick sizes (≈ 5 % of a step, less of a run), below the 10 % end to end that a private
torch API must buy here; ``torch.optim.Adam(fused=True)`` gives the same values bit for bit.
"""

from __future__ import annotations

import torch

__all__ = ["adam"]


def adam(params: list[torch.nn.Parameter], *, lr: float) -> torch.optim.Adam:
    """Adam over ``params``: the fused kernel on CPU and CUDA, torch's default elsewhere.

    On a CPU torch's default is the per-tensor loop, which costs ≈ 3× the fused step at the
    sizes trained here (``docs/performance.md``); the maths is the same.
    """
    if all(p.device.type in ("cpu", "cuda") and p.dtype.is_floating_point for p in params):
        return torch.optim.Adam(params, lr=lr, fused=True)
    return torch.optim.Adam(params, lr=lr)

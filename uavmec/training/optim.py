"""Adam for the learner: torch's fused kernel with its per-step Python bookkeeping done once.

At the sizes a 2-core CPU trains (``quick`` nets, batch 128) one update is ≈ 15–20 ms, and
``torch.optim.Adam(fused=True).step`` spends ≈ 1 ms of it per optimizer step: ≈ 0.3 ms in the
fused kernel and the rest in Python (regrouping the tensors by device and dtype, the step
counters' ``_foreach_add_``, ≈ 4 µs per tensor on a CPU, profiler records, hooks).
:class:`LeanAdam` is that optimizer, the same state and the same kernel call, with the
lists the kernel takes built once and the step counters held as views of one buffer, so a
step is one ``add_`` and one ``torch._fused_adam_`` (``docs/performance.md``).

Anything the lean path does not cover (a closure, hooks, amsgrad, maximize, capturable,
differentiable, a parameter without a gradient, mixed devices or dtypes, a state not yet
made) goes through ``torch.optim.Adam.step`` itself.
"""

from __future__ import annotations

from typing import Any

import torch
from torch.optim.optimizer import (_global_optimizer_post_hooks,
                                   _global_optimizer_pre_hooks)


class LeanAdam(torch.optim.Adam):
    """``torch.optim.Adam(params, lr=lr, fused=True)`` with a lean :meth:`step` and
    :meth:`zero_grad`; the same values, bit for bit (``tests/test_optim.py``).

    The step counters ``state[p]["step"]`` (float32, as the fused Adam keeps them) become
    0-d views of one buffer after the first step, so that one ``add_`` advances them all;
    :meth:`state_dict` and :meth:`load_state_dict` see ordinary tensors.
    """

    def __init__(self, params: Any, *, lr: float = 1e-3, **options: Any) -> None:
        super().__init__(params, lr=lr, fused=True, **options)
        self._lean: list[tuple[dict, list, list, list, list, torch.Tensor]] | None = None

    # ------------------------------------------------------------------ cache
    def _lean_groups(self) -> list[tuple[dict, list, list, list, list, torch.Tensor]] | None:
        """Per param group ``(group, params, exp_avgs, exp_avg_sqs, steps, step buffer)``, or
        ``None`` where the lean path does not apply. Built once; dropped by
        :meth:`load_state_dict` and :meth:`add_param_group`."""
        if self._lean is not None:
            return self._lean
        groups = []
        for group in self.param_groups:
            if (group["amsgrad"] or group["maximize"] or group["capturable"]
                    or group["differentiable"] or not group["fused"]):
                return None
            params = list(group["params"])
            if not params:
                continue
            states = [self.state.get(p) for p in params]
            if any(not s or "exp_avg" not in s for s in states):
                return None                      # made by the first (ordinary) step
            if len({(p.device, p.dtype) for p in params}) != 1:
                return None
            steps_now = [s["step"] for s in states]
            buffer = torch.stack([t.detach().to(torch.float32) for t in steps_now])
            steps = list(buffer.unbind(0))       # 0-d views of the one buffer
            for s, view in zip(states, steps):
                s["step"] = view
            groups.append((group, params, [s["exp_avg"] for s in states],
                           [s["exp_avg_sq"] for s in states], steps, buffer))
        self._lean = groups
        return groups

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self._lean = None
        super().load_state_dict(state_dict)

    def add_param_group(self, param_group: dict[str, Any]) -> None:
        self._lean = None
        super().add_param_group(param_group)

    def _hooked(self) -> bool:
        return bool(self._optimizer_step_pre_hooks or self._optimizer_step_post_hooks
                    or _global_optimizer_pre_hooks or _global_optimizer_post_hooks)

    # ------------------------------------------------------------------ steps
    def _torch_step(self, closure):
        """``torch.optim.Adam.step`` with the hooks and profiler record torch wraps it in
        (one wrapping: torch wraps ``Adam.step`` itself once a plain Adam exists)."""
        step = torch.optim.Adam.step
        if getattr(step, "hooked", False):
            step = step.__wrapped__
        return torch.optim.Optimizer.profile_hook_step(step)(self, closure)

    def step(self, closure=None):  # noqa: D102 (torch.optim.Adam.step)
        groups = None if closure is not None or self._hooked() else self._lean_groups()
        if groups is None or any(p.grad is None for g in groups for p in g[1]):
            self._lean = None                    # the ordinary step may remake the state
            return self._torch_step(closure)
        with torch.no_grad():
            for group, params, exp_avgs, exp_avg_sqs, steps, buffer in groups:
                buffer.add_(1)
                beta1, beta2 = group["betas"]
                kernel = (torch._fused_adamw_ if group["decoupled_weight_decay"]
                          else torch._fused_adam_)
                kernel(params, [p.grad for p in params], exp_avgs, exp_avg_sqs, [], steps,
                       amsgrad=False, lr=group["lr"], beta1=float(beta1), beta2=float(beta2),
                       weight_decay=group["weight_decay"], eps=group["eps"], maximize=False,
                       grad_scale=None, found_inf=None)
        return None

    step.hooked = True  # torch would wrap it in hooks and a profiler record: done above

    def zero_grad(self, set_to_none: bool = True) -> None:
        """``set_to_none=True`` (the learner's) drops every ``.grad`` in one Python loop."""
        if not set_to_none:
            return super().zero_grad(set_to_none)
        for group in self.param_groups:
            for p in group["params"]:
                p.grad = None


def adam(params: list[torch.nn.Parameter], *, lr: float) -> torch.optim.Adam:
    """Adam over ``params``: :class:`LeanAdam` (the fused kernel) on CPU and CUDA, torch's
    default Adam elsewhere.

    On a CPU torch's default is the per-tensor loop, which costs ≈ 3× the fused step at the
    sizes trained here (``docs/performance.md``); the maths is the same.
    """
    if all(p.device.type in ("cpu", "cuda") and p.dtype.is_floating_point for p in params):
        return LeanAdam(params, lr=lr)
    return torch.optim.Adam(params, lr=lr)

"""Independent MLPs, one per agent, run as batched matrix products (``torch.baddbmm``).

:class:`StackedMLP` is what the actors and per-agent critics use in place of
``torchrl.modules.MultiAgentMLP(share_params=False)``: the same maths (agent ``m``'s
MLP on its own slice ``x[..., m, :]``), the same initial weights (it draws them by
building the very same ``torchrl.modules.MLP``s, one per agent, in the same order),
and the same leading agent dim on every parameter (what federation mixes). It runs
each layer as one ``baddbmm`` over all agents instead of ``torch.vmap`` over a
functional call, which on a CPU costs more than the products themselves at the
sizes a 2-core machine trains (``docs/performance.md``, "Learner speed").

Parameters are stacked on a leading agent dim: weight ``[n, in, out]`` (input-major: the
transpose of ``nn.Linear``'s ``[out, in]`` per agent, so that ``x·W`` runs on dense
operands and its gradient comes out in the parameter's own layout), bias ``[n, out]``
(LayerNorm: weight and bias ``[n, h]``). Learner checkpoints written with the earlier
``[n, out, in]`` layout are transposed on load (``training.learner.WEIGHT_LAYOUT``).
"""

from __future__ import annotations

from typing import Sequence

import torch
from torch import Tensor, nn
from torchrl.modules import MLP


class StackedLinear(nn.Module):
    """``n`` affine maps on ``[n, B, in]`` -> ``[n, B, out]``: ``x·W + b``.

    Args:
        weight: ``[n, out, in]`` (``nn.Linear`` layout, as drawn); stored transposed,
            ``[n, in, out]``, contiguous.
        bias: ``[n, out]``.
    """

    def __init__(self, weight: Tensor, bias: Tensor) -> None:
        super().__init__()
        self.weight = nn.Parameter(weight.detach().transpose(1, 2).contiguous())
        self.bias = nn.Parameter(bias)

    def forward(self, x: Tensor) -> Tensor:
        return torch.baddbmm(self.bias.unsqueeze(-2), x, self.weight)


class StackedLayerNorm(nn.Module):
    """``n`` LayerNorms over the last dim of ``[n, B, h]``, each with its own affine."""

    def __init__(self, weight: Tensor, bias: Tensor, eps: float) -> None:
        super().__init__()
        self.weight = nn.Parameter(weight)
        self.bias = nn.Parameter(bias)
        self.eps = float(eps)

    def forward(self, x: Tensor) -> Tensor:
        y = nn.functional.layer_norm(x, x.shape[-1:], eps=self.eps)
        return y * self.weight.unsqueeze(-2) + self.bias.unsqueeze(-2)


class StackedMLP(nn.Module):
    """``n_agents`` independent MLPs: ``[*, n_agents, n_in]`` -> ``[*, n_agents, n_out]``.

    Args:
        n_agents: n, the stacked dim of every parameter.
        n_in, n_out: input and output sizes of one agent's MLP.
        hidden: hidden sizes (units per layer); the output layer is linear.
        activation_class: hidden activation (a module class, e.g. ``nn.ReLU``).
        layernorm: a LayerNorm after every hidden layer, before the activation
            (``torchrl.modules.MLP``'s order).
        device: where the parameters live.

    Several inputs are concatenated on the last dim first (as ``MultiAgentMLP``).

    Examples:
        >>> net = StackedMLP(3, 4, 2, hidden=(8,), activation_class=nn.ReLU)
        >>> net(torch.zeros(5, 3, 4)).shape
        torch.Size([5, 3, 2])
        >>> [tuple(p.shape) for p in net.parameters()]
        [(3, 4, 8), (3, 8), (3, 8, 2), (3, 2)]
    """

    def __init__(self, n_agents: int, n_in: int, n_out: int, *, hidden: Sequence[int],
                 activation_class: type[nn.Module] = nn.ReLU, layernorm: bool = False,
                 device: torch.device | str | None = None) -> None:
        super().__init__()
        hidden = [int(h) for h in hidden]
        norm = ({"norm_class": nn.LayerNorm,
                 "norm_kwargs": [{"normalized_shape": h} for h in hidden]} if layernorm else {})
        # the same construction (and so the same random draws) as MultiAgentMLP's
        nets = [MLP(in_features=n_in, out_features=n_out, depth=len(hidden), num_cells=hidden,
                    activation_class=activation_class, device=device, **norm)
                for _ in range(n_agents)]
        layers: list[nn.Module] = []
        for i, first in enumerate(nets[0]):
            if isinstance(first, nn.Linear):
                layers.append(StackedLinear(torch.stack([net[i].weight.detach() for net in nets]),
                                            torch.stack([net[i].bias.detach() for net in nets])))
            elif isinstance(first, nn.LayerNorm):
                layers.append(StackedLayerNorm(
                    torch.stack([net[i].weight.detach() for net in nets]),
                    torch.stack([net[i].bias.detach() for net in nets]), first.eps))
        self.layers = nn.ModuleList(layers)
        self.activation = activation_class()
        self.n_agents = n_agents
        self.n_in = n_in
        self.n_out = n_out
        # The layer sequence, resolved once: per linear layer, its parameter dict and the
        # LayerNorm after it (or None). The dicts, not the tensors: a loss swaps other
        # parameters into the same slots for a call (``TwoGroupLoss._call``), so the tensors
        # are read at every call.
        plan: list[list] = []
        for layer in layers:
            if isinstance(layer, StackedLinear):
                plan.append([layer._parameters, None])
            else:
                plan[-1][1] = layer
        self._linear_params = [params for params, _ in plan]
        self._norms = [norm for _, norm in plan]
        self._plain = all(norm is None for norm in self._norms)

    def last_layer(self) -> list[nn.Parameter]:
        """Weight and bias of the output layer (zeroed by a residual policy)."""
        last = self.layers[-1]
        return [last.weight, last.bias]

    def forward(self, *inputs: Tensor) -> Tensor:
        n = self.n_agents
        for x in inputs:
            if x.ndim < 2 or x.shape[-2] != n:
                raise ValueError(f"StackedMLP expected input with shape[-2]={n} "
                                 f"agents, got {tuple(x.shape)}")
        layers = [(p["weight"], p["bias"]) for p in self._linear_params]
        return stacked_apply(layers, inputs, n, inplace_activation(self.activation),
                             norms=None if self._plain else self._norms)

    @property
    def plain(self) -> bool:
        """No LayerNorm: the network is :func:`stacked_apply` of its ``(weight, bias)``
        pairs alone, in :meth:`parameters` order."""
        return self._plain


def agent_leading(inputs: Sequence[Tensor], n_agents: int) -> Tensor:
    """``[*, n, in_i]`` inputs -> ``[n, B, Σ in_i]`` (``B`` the flattened ``*``).

    One input is returned as a view (its rows stay contiguous, which is all the row-major
    product needs: a copy measured slower); several are concatenated (one copy).
    """
    flat = [x if x.ndim == 3 else x.reshape(-1, n_agents, x.shape[-1]) for x in inputs]
    if len(flat) == 1:
        return flat[0].transpose(0, 1)
    return torch.cat([x.transpose(0, 1) for x in flat], dim=-1)


def stacked_apply(layers: Sequence[tuple[Tensor, Tensor]], inputs: Sequence[Tensor],
                  n_agents: int, activation,
                  norms: Sequence[nn.Module | None] | None = None) -> Tensor:
    """A :class:`StackedMLP` as a function of its parameters.

    ``layers``: ``[(weight [n, in, out], bias [n, out]), …]``; ``inputs``: ``[*, n, in_i]``,
    concatenated on the last dim; ``activation``: a callable applied after every hidden
    layer (:func:`inplace_activation` of the network's); ``norms``: the LayerNorm after each
    linear layer, or None (per layer, or for all). Returns ``[*, n, out]``.

    ``h ← h·W + b`` per layer, W the dense ``[n, in, out]`` block: no transposed operand,
    and W's gradient ``hᵀ·g`` comes out in W's own layout. A loss calls it with target or
    detached parameters directly (``TwoGroupLoss._call``): no module call, no swap.
    """
    h = agent_leading(inputs, n_agents)
    last = len(layers) - 1
    for i, (w, b) in enumerate(layers):
        h = torch.baddbmm(b.unsqueeze(-2), h, w)
        if norms is not None and norms[i] is not None:
            h = norms[i](h)
        if i < last:
            h = activation(h)
    return h.transpose(0, 1).reshape(*inputs[0].shape[:-2], n_agents, h.shape[-1])


_INPLACE: dict[type[nn.Module], object] = {nn.ReLU: torch.relu_, nn.Tanh: torch.tanh_}
"""Parameter-free activations as in-place functions."""


def inplace_activation(module: nn.Module):
    """``module``'s activation as an in-place function (ReLU, Tanh), else ``module`` itself.

    For a hidden layer's pre-activation only, a fresh tensor that nothing else reads: the
    product or normalisation that made it does not need it for its backward, and ReLU's and
    tanh's backward read their output, so the in-place form gives the same values and
    gradients with one allocation and one pass fewer.
    """
    return _INPLACE.get(type(module), module)


def plain_mlp_activation(module: nn.Module) -> type[nn.Module] | None:
    """The hidden activation class if ``module`` is a plain ``torchrl.modules.MLP`` (biased
    ``nn.Linear`` layers with one activation class between them, nothing else), else ``None``.

    Such a network can be run from its stacked parameters by :func:`stacked_mlp_forward`.
    """
    if not isinstance(module, MLP):
        return None
    kinds = [type(m) for m in module]
    if len(kinds) < 3 or kinds[0] is not nn.Linear:
        return None
    act = kinds[1]
    n_linear = (len(kinds) + 1) // 2
    if (act not in (nn.ReLU, nn.Tanh, nn.ELU, nn.LeakyReLU)
            or kinds != [nn.Linear, *[act, nn.Linear] * (n_linear - 1)]
            or any(m.bias is None for m in module if isinstance(m, nn.Linear))):
        return None
    return act


def linear_pairs(leaves: Sequence[Tensor]) -> list[tuple[Tensor, Tensor]]:
    """``[(weight [J, out, in], bias [J, out]), ...]`` from a plain MLP's stacked leaves."""
    if len(leaves) % 2:
        raise ValueError(f"expected (weight, bias) pairs, got {len(leaves)} leaves")
    return list(zip(leaves[0::2], leaves[1::2]))


def stacked_mlp_forward(layers: Sequence[tuple[Tensor, Tensor]], x: Tensor,
                        activation: nn.Module) -> Tensor:
    """J copies of a plain MLP at once: ``x [J, B, in]`` -> ``[J, B, out]`` (one ``baddbmm``
    per layer); ``layers`` from :func:`linear_pairs` (``nn.Linear`` layout, ``[J, out, in]``).

    Feature-major products ``h ← W·h + b`` on ``h [J, features, B]``: the weights enter as
    stored, so their gradients come out contiguous (``x·Wᵀ`` would give the gradient of a
    transposed view, which autograd copies into the parameter's layout: measured 2× the
    whole backward at the paper's sizes).
    """
    last = len(layers) - 1
    h = x.transpose(-1, -2)                                                  # [J, in, B]
    act = inplace_activation(activation)
    for i, (w, b) in enumerate(layers):
        h = torch.baddbmm(b.unsqueeze(-1), w, h)
        if i < last:
            h = act(h)
    return h.transpose(-1, -2)

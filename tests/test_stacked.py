"""``StackedMLP`` against torchrl's ``MultiAgentMLP(share_params=False)``, which it replaces.

``StackedMLP`` stores each linear weight input-major, ``[n, in, out]``: the transpose of
``MultiAgentMLP``'s ``[n, out, in]``, with the same values."""

from __future__ import annotations

import pytest
import torch
from torch import nn
from torchrl.modules import MultiAgentMLP

from uavmec.models.stacked import StackedMLP

HIDDEN = [16, 8]


def _pair(layernorm: bool, n_agents: int = 4, n_in: int = 5, n_out: int = 3):
    norm = ({"norm_class": nn.LayerNorm,
             "norm_kwargs": [{"normalized_shape": h} for h in HIDDEN]} if layernorm else {})
    torch.manual_seed(0)
    theirs = MultiAgentMLP(n_agent_inputs=n_in, n_agent_outputs=n_out, n_agents=n_agents,
                           centralized=False, share_params=False, depth=len(HIDDEN),
                           num_cells=HIDDEN, activation_class=nn.Tanh, **norm)
    torch.manual_seed(0)
    ours = StackedMLP(n_agents, n_in, n_out, hidden=HIDDEN, activation_class=nn.Tanh,
                      layernorm=layernorm)
    return ours, theirs


@pytest.mark.parametrize("layernorm", [False, True])
def test_same_initial_weights_and_outputs_as_multiagent_mlp(layernorm):
    ours, theirs = _pair(layernorm)
    leaves = list(theirs.params.values(True, True))
    linear_weights = {id(layer.weight) for layer in ours.layers
                      if type(layer).__name__ == "StackedLinear"}

    def theirs_as_ours(p, q):  # MultiAgentMLP's leaf q in the layout of our parameter p
        return q.detach().transpose(1, 2) if id(p) in linear_weights else q.detach()

    assert len(linear_weights) == len(HIDDEN) + 1
    assert [p.shape for p in ours.parameters()] == [theirs_as_ours(p, q).shape
                                                   for p, q in zip(ours.parameters(), leaves)]
    for p, q in zip(ours.parameters(), leaves):
        torch.testing.assert_close(p.detach(), theirs_as_ours(p, q), rtol=0, atol=0)
        assert p.is_contiguous()
    if layernorm:  # non-trivial affine parameters, so the LayerNorm's affine is checked too
        with torch.no_grad():
            for p, q in zip(ours.parameters(), leaves):
                noise = torch.randn_like(q)
                p.add_(noise.transpose(1, 2) if id(p) in linear_weights else noise)
                q.add_(noise)
    x = torch.randn(7, 2, 4, 5)
    torch.testing.assert_close(ours(x), theirs(x), rtol=1e-6, atol=1e-6)
    # two inputs are concatenated first
    torch.testing.assert_close(ours(x[..., :2], x[..., 2:]), ours(x))


def test_each_agent_has_its_own_network():
    ours, _ = _pair(False)
    x = torch.randn(6, 4, 5, requires_grad=True)
    ours(x)[:, 2].sum().backward()
    assert x.grad[:, 2].abs().sum() > 0
    assert x.grad[:, [0, 1, 3]].abs().sum() == 0
    for p in ours.parameters():
        assert p.grad[2].abs().sum() > 0 and p.grad[[0, 1, 3]].abs().sum() == 0
        # the gradient comes out in the parameter's own (contiguous) layout: no copy
        assert p.grad.stride() == p.stride()


def test_wrong_agent_count_is_refused():
    ours, _ = _pair(False)
    with pytest.raises(ValueError, match="shape\\[-2\\]=4"):
        ours(torch.zeros(3, 5, 5))


def test_plain_mlp_detection_and_stacked_forward():
    from torchrl.modules import MLP

    from uavmec.models.stacked import (StackedLinear, linear_pairs, plain_mlp_activation,
                                       stacked_mlp_forward)

    mlps = [MLP(in_features=4, out_features=2, depth=2, num_cells=[8, 6],
                activation_class=nn.ReLU) for _ in range(2)]
    assert plain_mlp_activation(mlps[0]) is nn.ReLU
    ln = MLP(in_features=4, out_features=2, depth=1, num_cells=[8], norm_class=nn.LayerNorm,
             norm_kwargs=[{"normalized_shape": 8}])
    assert plain_mlp_activation(ln) is None and plain_mlp_activation(nn.Linear(4, 2)) is None
    leaves = [torch.stack([dict(m.named_parameters())[k] for m in mlps]).detach()
              for k in dict(mlps[0].named_parameters())]
    x = torch.randn(5, 4)
    out = stacked_mlp_forward(linear_pairs(leaves), x.expand(2, 5, 4), nn.ReLU())
    for j, m in enumerate(mlps):
        torch.testing.assert_close(out[j], m(x))
    w_out_in = torch.randn(3, 5, 4)                 # nn.Linear layout, as drawn
    lin = StackedLinear(w_out_in, torch.randn(3, 5))
    assert lin.weight.shape == (3, 4, 5) and lin.weight.is_contiguous()
    xs = torch.randn(3, 7, 4)
    torch.testing.assert_close(lin(xs), xs @ w_out_in.transpose(1, 2) + lin.bias[:, None])


def test_per_agent_linear_is_the_per_agent_affine_map():
    from uavmec.models.actors import PerAgentLinear

    torch.manual_seed(0)
    lin = PerAgentLinear(3, 4, 5)
    with torch.no_grad():
        lin.bias.normal_()
    x = torch.randn(2, 6, 3, 7, 4, requires_grad=True)     # [*, M, K, n_in]
    y = lin(x)
    expected = torch.einsum("...mkf,mfh->...mkh", x, lin.weight) + lin.bias
    assert y.shape == (2, 6, 3, 7, 5)
    torch.testing.assert_close(y, expected, rtol=1e-5, atol=1e-6)
    g = torch.randn_like(y)
    grads = torch.autograd.grad(y, (x, lin.weight, lin.bias), g)
    grads_ref = torch.autograd.grad(expected, (x, lin.weight, lin.bias), g)
    for a, b in zip(grads, grads_ref):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-5)
    # agent m's output depends on agent m's slice only
    x2 = x.detach().clone()
    x2[..., 1, :, :] += 1.0
    diff = (lin(x2) - y).abs().sum((0, 1, 3, 4))
    assert diff[1] > 0 and diff[0] == 0 and diff[2] == 0

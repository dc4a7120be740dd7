"""The learner's Adam (uavmec.training.optim): torch's fused kernel, the maths of plain Adam,
and a state that resumes exactly."""

from __future__ import annotations

import io

import torch

from uavmec.training.optim import adam

SHAPES = [(5, 7, 3), (5, 3), (2, 11), (4,)]


def _params(seed: int = 0) -> list[torch.nn.Parameter]:
    gen = torch.Generator().manual_seed(seed)
    return [torch.nn.Parameter(torch.randn(s, generator=gen)) for s in SHAPES]


def _run(optim: torch.optim.Optimizer, params: list[torch.nn.Parameter], steps: range) -> None:
    for k in steps:
        optim.zero_grad(set_to_none=True)
        gen = torch.Generator().manual_seed(100 + k)
        for p in params:
            p.grad = torch.randn(p.shape, generator=gen)
        optim.step()


def test_adam_is_fused_on_cpu_and_plain_adam_to_rounding():
    ours, plain = _params(), _params()
    optim = adam(ours, lr=1e-2)
    assert isinstance(optim, torch.optim.Adam) and optim.param_groups[0]["fused"]
    _run(optim, ours, range(6))
    _run(torch.optim.Adam(plain, lr=1e-2, foreach=False), plain, range(6))
    for x, y in zip(ours, plain):
        torch.testing.assert_close(x, y, rtol=1e-5, atol=1e-6)
    assert not torch.equal(ours[0], _params()[0])  # it moved


def test_state_dict_round_trip_resumes_exactly():
    straight = _params()
    _run(adam(straight, lr=1e-2), straight, range(8))
    first = _params()
    before = adam(first, lr=1e-2)
    _run(before, first, range(3))
    buffer = io.BytesIO()
    torch.save({"optim": before.state_dict(), "params": [p.detach() for p in first]}, buffer)
    buffer.seek(0)
    saved = torch.load(buffer)
    resumed_params = [torch.nn.Parameter(p.clone()) for p in saved["params"]]
    resumed = adam(resumed_params, lr=1e-2)
    resumed.load_state_dict(saved["optim"])
    _run(resumed, resumed_params, range(3, 8))
    for x, y in zip(straight, resumed_params):
        assert torch.equal(x, y)

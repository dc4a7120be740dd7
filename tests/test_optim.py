"""LeanAdam (uavmec.training.optim) against torch's own Adam: the same values, bit for bit."""

from __future__ import annotations

import io

import pytest
import torch

from uavmec.training.optim import LeanAdam, adam

SHAPES = [(5, 7, 3), (5, 3), (2, 11), (4,)]


def _params(seed: int = 0) -> list[torch.nn.Parameter]:
    gen = torch.Generator().manual_seed(seed)
    return [torch.nn.Parameter(torch.randn(s, generator=gen)) for s in SHAPES]


def _grads(step: int) -> list[torch.Tensor]:
    gen = torch.Generator().manual_seed(100 + step)
    return [torch.randn(s, generator=gen) for s in SHAPES]


def _run(optim: torch.optim.Optimizer, params: list[torch.nn.Parameter], steps: range,
         skip: dict[int, int] | None = None) -> None:
    """``optim.step()`` on the fixed gradients of ``steps``; ``skip[step] = i`` leaves
    parameter ``i`` without a gradient at that step."""
    for k in steps:
        optim.zero_grad(set_to_none=True)
        for i, (p, g) in enumerate(zip(params, _grads(k))):
            if skip is None or skip.get(k) != i:
                p.grad = g.clone()
        optim.step()


def _assert_same(a: list[torch.Tensor], b: list[torch.Tensor]) -> None:
    for x, y in zip(a, b):
        assert torch.equal(x, y), (x - y).abs().max()


def _moments(optim: torch.optim.Optimizer, params) -> list[torch.Tensor]:
    return [t for p in params for t in (optim.state[p]["exp_avg"], optim.state[p]["exp_avg_sq"],
                                        optim.state[p]["step"].reshape(()))]


@pytest.mark.parametrize("options", [{}, {"weight_decay": 0.1},
                                     {"weight_decay": 0.1, "decoupled_weight_decay": True},
                                     {"betas": (0.8, 0.9), "eps": 1e-6}])
def test_lean_adam_equals_fused_adam_bit_for_bit(options):
    ours, theirs = _params(), _params()
    lean = LeanAdam(ours, lr=1e-2, **options)
    fused = torch.optim.Adam(theirs, lr=1e-2, fused=True, **options)
    _run(lean, ours, range(6))
    _run(fused, theirs, range(6))
    _assert_same(ours, theirs)
    _assert_same(_moments(lean, ours), _moments(fused, theirs))
    # and the plain (per-tensor) Adam to float rounding: the same maths
    plain_params = _params()
    _run(torch.optim.Adam(plain_params, lr=1e-2, foreach=False, **options), plain_params,
         range(6))
    for x, y in zip(ours, plain_params):
        torch.testing.assert_close(x, y, rtol=1e-5, atol=1e-6)


def test_lean_path_is_taken_and_counts_steps():
    params = _params()
    lean = LeanAdam(params, lr=1e-2)
    _run(lean, params, range(4))
    steps = [lean.state[p]["step"] for p in params]
    assert all(float(s) == 4.0 for s in steps)
    # after the first (ordinary) step the counters are views of one buffer
    base = steps[0]._base
    assert base is not None and all(s._base is base for s in steps)
    assert lean._lean is not None


def test_learning_rate_changed_between_steps_is_used():
    ours, theirs = _params(), _params()
    lean, fused = LeanAdam(ours, lr=1e-2), torch.optim.Adam(theirs, lr=1e-2, fused=True)
    _run(lean, ours, range(3))
    _run(fused, theirs, range(3))
    for optim in (lean, fused):  # what a scheduler does
        optim.param_groups[0]["lr"] = 3e-3
    _run(lean, ours, range(3, 6))
    _run(fused, theirs, range(3, 6))
    _assert_same(ours, theirs)


def test_parameter_without_gradient_falls_back_like_torch():
    """A step where one parameter has no gradient skips that parameter (its counter stays),
    as torch's Adam does; the lean path resumes afterwards."""
    ours, theirs = _params(), _params()
    lean, fused = LeanAdam(ours, lr=1e-2), torch.optim.Adam(theirs, lr=1e-2, fused=True)
    skip = {2: 1, 4: 3}
    _run(lean, ours, range(7), skip=skip)
    _run(fused, theirs, range(7), skip=skip)
    _assert_same(ours, theirs)
    _assert_same(_moments(lean, ours), _moments(fused, theirs))
    assert float(lean.state[ours[1]]["step"]) == 6.0


def test_state_dict_round_trip_resumes_exactly():
    straight = _params()
    lean = LeanAdam(straight, lr=1e-2)
    _run(lean, straight, range(8))

    first = _params()
    before = LeanAdam(first, lr=1e-2)
    _run(before, first, range(3))
    buffer = io.BytesIO()
    torch.save({"optim": before.state_dict(), "params": [p.detach() for p in first]}, buffer)
    buffer.seek(0)
    saved = torch.load(buffer)
    resumed_params = [torch.nn.Parameter(p.clone()) for p in saved["params"]]
    resumed = LeanAdam(resumed_params, lr=1e-2)
    resumed.load_state_dict(saved["optim"])
    _run(resumed, resumed_params, range(3, 8))
    _assert_same(straight, resumed_params)
    # the saved counters were plain values, not the buffer's
    assert [float(s["step"]) for s in saved["optim"]["state"].values()] == [3.0] * len(SHAPES)


def test_hooks_and_closures_take_torch_step():
    params = _params()
    lean = LeanAdam(params, lr=1e-2)
    _run(lean, params, range(2))
    calls = []
    handle = lean.register_step_post_hook(lambda opt, args, kwargs: calls.append(1))
    _run(lean, params, range(2, 4))
    handle.remove()
    assert calls == [1, 1]

    def closure():
        return torch.tensor(5.0)

    assert float(lean.step(closure)) == 5.0


def test_adam_factory_picks_lean_adam_on_cpu():
    assert isinstance(adam(_params(), lr=1e-3), LeanAdam)

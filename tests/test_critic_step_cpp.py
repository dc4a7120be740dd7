"""``experiments/csrc/frl_critic_step.cpp`` (issue 8's measurement of a critic step without
Python or autograd) computes the reference's critic step: the same losses and gradients as
``experiments/reference_learner.py`` under autograd, on one batch. Slow: it builds its own
C++ extension (≈ 40 s once). Its speed is measured by ``bench_critic_step_cpp.py``, never here.
"""

from __future__ import annotations

import pytest
import torch

from test_experiments import load_script

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("needs_kernel")]


@pytest.mark.parametrize("variant", [0, 2])
def test_cpp_critic_step_equals_reference_autograd(variant):
    bench, bl = load_script("bench_critic_step_cpp"), load_script("bench_learner")
    mod = bench.load()
    mod.set_variant(variant)
    learner, batch = bl.make("frl", "quick", "default", 16)
    ref = bl.reference_for(learner)
    b = ref.unpack(batch)
    params = bench.critic_params(ref)
    torch.manual_seed(3)
    for p in params:
        p.grad = None
    losses = ref.critic_loss(b)
    losses["loss_critic"].backward()
    torch.manual_seed(3)
    got_losses, got = bench.cpp_step(mod, ref, b)
    assert len(got) == len(params)
    for g, p in zip(got, params):
        assert g.shape == p.shape
        if variant == 0:  # the reference's products: bit for bit
            assert torch.equal(g, p.grad)
        else:
            torch.testing.assert_close(g, p.grad, rtol=1e-4, atol=1e-6)
    for g, key in zip(got_losses, ("loss_global", "loss_local_uav", "loss_local_bs")):
        torch.testing.assert_close(g, losses[key].detach(), rtol=1e-5, atol=1e-7)
    mod.set_variant(0)

"""The FRL learner against an independent plain-PyTorch implementation of the same math.

``tests/reference_learner.py`` computes FRL's losses on plain stacked tensors
(``baddbmm``, no TensorDict, no TorchRL); on one batch and the same weights both
must give the same losses and the same gradients to 1e-5, and the same weights
after updates that include actor steps, soft updates and federation rounds.
"""

from __future__ import annotations

import pytest
import torch

import reference_learner
from uavmec.env.config import EnvConfig
from uavmec.objectives.common import fake_batch
from uavmec.training.learner import make_learner

NET = {"actor_hidden": [24, 16], "local_critic_hidden": [20, 12],
       "global_critic_hidden": [28, 20]}
TOL = {"rtol": 1e-5, "atol": 1e-5}


@pytest.fixture(scope="module")
def ref_mod():
    return reference_learner


def _setup(ref_mod, **hyper):
    cfg = EnvConfig(num_uavs=3, num_devices=6, hop2_subcarriers=2)
    learner = make_learner("frl", cfg, net=NET, seed=3, **hyper)
    gen = torch.Generator().manual_seed(7)
    batch = fake_batch(cfg, 24, generator=gen, terminated=torch.rand(24, generator=gen) < 0.25)
    keys = ("policy_delay", "federation_every")
    ref = ref_mod.ReferenceFRL.from_loss(learner.loss, **{k: hyper[k] for k in keys if k in hyper})
    return learner, ref, batch


def _param_groups(loss):
    return {"uav_actor": loss.uav_actor_params, "bs_actor": loss.bs_actor_params,
            "global": loss.global_critic_params, "uav_local": loss.uav_local_critic_params,
            "bs_local": loss.bs_local_critic_params}


def _leaves(params, grad=False):
    leaves = list(params.values(include_nested=True, leaves_only=True))
    return [leaf.grad if grad else leaf.detach() for leaf in leaves]


def _ref_leaves(layers, grad=False, *, input_major=True):
    """The reference's ``(W [n,in,out], b [n,1,out])`` in the project's layout: StackedMLP's
    ``[n, in, out]`` (``input_major``: actors, local critics) or ``nn.Linear``'s ``[n, out, in]``
    (the global critics)."""
    out = []
    for w, b in layers:
        w, b = (w.grad, b.grad) if grad else (w.detach(), b.detach())
        out += [w if input_major else w.transpose(1, 2), b.squeeze(1)]
    return out


def _assert_same(project, reference):
    assert len(project) == len(reference)
    for p, r in zip(project, reference):
        assert p is not None and r is not None
        torch.testing.assert_close(p, r, **TOL)


def test_critic_loss_and_gradients_match_the_reference(ref_mod):
    learner, ref, batch = _setup(ref_mod)
    torch.manual_seed(11)        # the same smoothing-noise draw in both
    ours = learner.loss.critic_loss(batch)
    torch.manual_seed(11)
    theirs = ref.critic_loss(ref.unpack(batch))
    for key in ("loss_global", "loss_local_uav", "loss_local_bs", "loss_critic"):
        torch.testing.assert_close(ours[key].detach(), theirs[key].detach(), **TOL)
    ours["loss_critic"].backward()
    theirs["loss_critic"].backward()
    for name in ("global", "uav_local", "bs_local"):
        _assert_same(_leaves(_param_groups(learner.loss)[name], grad=True),
                     _ref_leaves(ref.nets[name], grad=True, input_major=name != "global"))
    # the critic loss gives the actors no gradient in either
    assert all(p.grad is None for p in learner.loss.actor_parameters())


def test_smoothing_noise_reaches_the_target(ref_mod):
    """Contrast: with different seeds the global losses differ (the noise is in the target)."""
    learner, ref, batch = _setup(ref_mod)
    torch.manual_seed(11)
    a = learner.loss.critic_loss(batch)["loss_global"].detach()
    torch.manual_seed(12)
    b = ref.critic_loss(ref.unpack(batch))["loss_global"].detach()
    assert not torch.allclose(a, b, rtol=1e-5, atol=1e-5)


def test_actor_loss_and_gradients_match_the_reference(ref_mod):
    learner, ref, batch = _setup(ref_mod)
    ours = learner.loss.actor_loss(batch)
    theirs = ref.actor_loss(ref.unpack(batch))
    for key in ("loss_actor_global", "loss_actor_local", "loss_actor"):
        torch.testing.assert_close(ours[key].detach(), theirs[key].detach(), **TOL)
    ours["loss_actor"].backward()
    theirs["loss_actor"].backward()
    for name in ("uav_actor", "bs_actor"):
        _assert_same(_leaves(_param_groups(learner.loss)[name], grad=True),
                     _ref_leaves(ref.nets[name], grad=True, input_major=name != "global"))
    # both terms reach the actor: the global term alone gives another gradient
    learner.loss.zero_grad()
    learner.loss.actor_loss(batch)["loss_actor_global"].backward()
    alone = _leaves(learner.loss.uav_actor_params, grad=True)[0]
    assert not torch.allclose(alone, _ref_leaves(ref.nets["uav_actor"], grad=True)[0])
    # and no critic gets an actor gradient
    assert all(p.grad is None for p in learner.loss.critic_parameters())


@pytest.fixture
def float64():
    """Adam normalises each gradient entry, so a 1e-9 difference of a near-zero gradient moves
    a weight by ±lr: trajectories are compared in float64, where such ties do not arise."""
    old = torch.get_default_dtype()
    torch.set_default_dtype(torch.float64)
    yield
    torch.set_default_dtype(old)


def test_updates_follow_the_reference(ref_mod, float64):
    """Six updates with policy delay 2 and a federation round every 2 actor steps: the same
    online and target weights (Adam, soft updates and the synchronous merge included)."""
    learner, ref, batch = _setup(ref_mod, policy_delay=2, federation_every=2, tau=0.1)
    assert learner.loss.uav_actor_params.dtype == torch.float64
    ref.tau = 0.1
    for step in range(6):
        torch.manual_seed(100 + step)
        learner.update(batch)
        torch.manual_seed(100 + step)
        ref.update(batch)
    assert (learner.actor_updates, learner.federation_rounds) == (3, 1)
    loss = learner.loss
    for name, params in _param_groups(loss).items():
        _assert_same(_leaves(params), _ref_leaves(ref.nets[name], input_major=name != "global"))
    targets = {"uav_actor": loss.target_uav_actor_params, "bs_actor": loss.target_bs_actor_params,
               "global": loss.target_global_critic_params,
               "uav_local": loss.target_uav_local_critic_params,
               "bs_local": loss.target_bs_local_critic_params}
    for name, params in targets.items():
        _assert_same(_leaves(params), _ref_leaves(ref.targets[name], input_major=name != "global"))
    # the updates moved the weights (a test of something that could fail)
    fresh = make_learner("frl", EnvConfig(num_uavs=3, num_devices=6, hop2_subcarriers=2),
                         net=NET, seed=3)
    assert not torch.allclose(_leaves(fresh.loss.uav_actor_params)[0],
                              _leaves(loss.uav_actor_params)[0])

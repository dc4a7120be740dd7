"""The losses' fast paths give what their plain versions give (docs/performance.md).

* ``FRLLoss.global_qs``: all twin global critics in one stacked product vs one call each;
* ``FRLLoss._actor_global_q``: the actor loss's first global-critic layer computed once and
  corrected per agent vs the M+1 full joint-action rows;
* ``TwoGroupLoss._call``: an online call runs the module as it is (it holds the online
  parameters), other parameters are swapped in and the online ones put back;
* ``TwoGroupLoss._functional``: plain ``StackedMLP`` networks (and ``tanh`` of one) computed
  from the parameter leaves directly vs the module with those leaves swapped in.
"""

from __future__ import annotations

import pytest
import torch

from uavmec.env.config import EnvConfig
from uavmec.objectives.common import fake_batch, per_agent_joint_actions
from uavmec.training.learner import make_learner

CFG = EnvConfig(num_uavs=3, num_devices=6, hop2_subcarriers=2)
NET = {"actor_hidden": [24, 16], "local_critic_hidden": [20, 12],
       "global_critic_hidden": [28, 20]}


def _batch(n=16, seed=0):
    return fake_batch(CFG, n, generator=torch.Generator().manual_seed(seed))


def _slow(loss, monkeypatch):
    """Make ``loss`` take its plain paths (as for a non-MLP global critic)."""
    monkeypatch.setattr(loss, "_plain_global", lambda: None)


def test_stacked_twin_critics_equal_one_call_each(monkeypatch):
    loss = make_learner("frl", CFG, net=NET, seed=1).loss
    assert loss._plain_global() is not None
    b = _batch()
    state, joint = b.get("state"), torch.rand(16, 3 * CFG.uav_action_dim + CFG.bs_action_dim)
    fast = loss.global_qs(loss.global_critic_params, state, joint)
    _slow(loss, monkeypatch)
    slow = loss.global_qs(loss.global_critic_params, state, joint)
    assert fast.shape == slow.shape == (2, 16, 1)
    torch.testing.assert_close(fast, slow, rtol=1e-5, atol=1e-6)
    assert not torch.allclose(fast[0], fast[1])       # two critics, not one twice


def test_actor_first_layer_once_equals_full_rows(monkeypatch):
    loss = make_learner("frl", CFG, net=NET, seed=2).loss
    b = _batch(seed=3)
    state = b.get("state")
    uav_a, bs_a = loss.batch_actions(b)
    uav_pi = torch.rand_like(uav_a).mul(2).sub(1).requires_grad_(True)
    bs_pi = torch.rand_like(bs_a).mul(2).sub(1).requires_grad_(True)
    fast = loss._actor_global_q(state, (uav_a, bs_a), (uav_pi, bs_pi))
    g_fast = torch.autograd.grad(fast.sum(), (uav_pi, bs_pi))
    # the plain computation: M+1 full rows through critic 1
    rows = per_agent_joint_actions(uav_a, bs_a, uav_pi, bs_pi)
    state_rows = state.unsqueeze(-2).expand(*rows.shape[:-1], state.shape[-1])
    slow = loss.global_q(loss.global_critic_params.detach()[0], state_rows, rows).squeeze(-1)
    g_slow = torch.autograd.grad(slow.sum(), (uav_pi, bs_pi))
    assert fast.shape == slow.shape == (16, 4)
    torch.testing.assert_close(fast, slow, rtol=1e-5, atol=1e-6)
    for a, c in zip(g_fast, g_slow):
        torch.testing.assert_close(a, c, rtol=1e-5, atol=1e-6)
    # row i moves only with agent i's action: a change of UAV 0's action leaves rows 1..M
    with torch.no_grad():
        bumped = uav_pi.clone()
        bumped[:, 0] = -bumped[:, 0]
        other = loss._actor_global_q(state, (uav_a, bs_a), (bumped, bs_pi))
    torch.testing.assert_close(other[:, 1:], fast.detach()[:, 1:])
    assert not torch.allclose(other[:, 0], fast.detach()[:, 0])


def test_actor_loss_is_the_same_on_both_paths(monkeypatch):
    learner = make_learner("frl", CFG, net=NET, seed=4)
    b = _batch(seed=5)
    fast = learner.loss.actor_loss(b)["loss_actor"]
    _slow(learner.loss, monkeypatch)
    slow = learner.loss.actor_loss(b)["loss_actor"]
    torch.testing.assert_close(fast, slow, rtol=1e-5, atol=1e-6)


def test_non_mlp_global_critics_take_the_plain_path():
    for options in ({"critic_layernorm": True}, {"critic_arch": "device_select"},
                    {"critic_move_features": True}):
        loss = make_learner("frl", CFG, net=NET, seed=0, **options).loss
        assert loss._plain_global() is None, options
        assert loss.actor_loss(_batch())["loss_actor"].isfinite()


@pytest.mark.parametrize("algo", ["frl", "maddpg"])
@pytest.mark.parametrize("options", [{}, {"critic_arch": "device_select", "score_head": "cell",
                                          "move_head": "cell", "prior": "greedy",
                                          "learn": ["score"]}])
def test_modules_hold_their_online_parameters(algo, options):
    """The online fast path of ``_call`` relies on it: every unstacked network's module
    holds the very tensors of its ``<name>_params``; after a call with other parameters
    (targets, detached copies) the online ones are back in place."""
    loss = make_learner(algo, CFG, net=NET, seed=0, **options).loss
    names = [*loss.critic_names, "uav_actor", "bs_actor"]
    for name in names:
        inner, online, slots, holds = loss._slots(name)
        assert inner is getattr(loss, name).module and online is getattr(loss, f"{name}_params")
        stacked = getattr(loss, f"{name}_params").batch_size != torch.Size([])
        assert holds != stacked, name                       # only twin stacks are swapped
        before = [sub._parameters[attr] for sub, attr in slots]
        params = getattr(loss, f"target_{name}_params")
        if stacked:
            params = params[0]
        module = getattr(loss, name)
        inputs = [torch.zeros(2, *spec) for spec in _input_shapes(loss, module)]
        loss._call(name, params, *inputs)
        assert all(sub._parameters[attr] is p for (sub, attr), p in zip(slots, before)), name


def _input_shapes(loss, module):
    b = _batch(2)
    return [tuple(b.get(key).shape[1:]) if key in b.keys(True, True)
            else _shape_of(loss, key) for key in module.in_keys]


def _shape_of(loss, key):
    b = _batch(2)
    n = 3 * CFG.uav_action_dim + CFG.bs_action_dim
    key = key if isinstance(key, tuple) else (key,)
    group = key[0] if len(key) > 1 else None
    if key[-1] == "prior_action":
        return tuple(b.get((group, "action")).shape[1:])
    if key[-1] == "critic_state":
        return (b.get((group, "action")).shape[1], CFG.state_dim)
    if key[-1] == "joint_action":
        return ((b.get((group, "action")).shape[1], n) if group else (n,))
    raise KeyError(key)


@pytest.mark.parametrize("algo", ["frl", "maddpg"])
def test_functional_networks_equal_the_modules(algo):
    """For every network with a functional form, online, target and detached leaves give
    the module's values, and the online leaves its gradients."""
    loss = make_learner(algo, CFG, net=NET, seed=2).loss
    names = [n for n in ("uav_actor", "bs_actor", *loss.critic_names) if loss._functional(n)]
    assert {"uav_actor", "bs_actor"} <= set(names) and len(names) >= 4   # actors + critics
    for name in names:
        module = getattr(loss, name)
        fn = loss._functional(name)
        inputs = [torch.randn(5, *spec) for spec in _input_shapes(loss, module)]
        for params in (getattr(loss, f"{name}_params"), getattr(loss, f"target_{name}_params")):
            with params.to_module(module):
                want = module.module(*inputs)
            torch.testing.assert_close(fn(loss.param_leaves(params), *inputs), want,
                                       rtol=1e-6, atol=1e-6)
        online = loss.param_leaves(getattr(loss, f"{name}_params"))
        got = fn(online, *inputs)
        grads = torch.autograd.grad(got.square().sum(), online)
        want = torch.autograd.grad(module.module(*inputs).square().sum(), online)
        for a, b in zip(grads, want):
            torch.testing.assert_close(a, b, rtol=1e-6, atol=1e-6)
        # the loss's call takes the functional path and gives the same
        torch.testing.assert_close(loss._call(name, loss.detached_leaves(name), *inputs),
                                   got.detach(), rtol=1e-6, atol=1e-6)
        with pytest.raises(ValueError, match="parameters given"):
            loss._call(name, loss.detached_leaves(name)[:-2], *inputs)


def test_no_functional_form_where_the_network_is_not_plain():
    """A residual actor (on a prior), LayerNorm critics and the global critic run as
    modules."""
    loss = make_learner("frl", CFG, net=NET, seed=0, critic_layernorm=True).loss
    assert loss._functional("uav_local_critic") is None
    assert loss._functional("global_critic") is None
    assert loss._functional("uav_actor") is not None
    prior = make_learner("frl", CFG, net=NET, seed=0, prior="greedy").loss
    assert prior._functional("uav_actor") is None

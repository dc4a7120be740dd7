"""MADDPG and FRL losses (SPEC §10): gradient paths, TD targets by hand, ablations, keys."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from uavmec.env.config import EnvConfig
from uavmec.models import NetworkConfig, make_joint_policy, make_actors
from uavmec.objectives import (
    FRLLoss,
    MADDPGLoss,
    fake_batch,
    flat_joint_action,
    per_agent_joint_actions,
)

CFG = EnvConfig(num_uavs=3, num_devices=4, hop2_subcarriers=2)
NET = NetworkConfig(actor_hidden=(32, 32), local_critic_hidden=(32,), global_critic_hidden=(32,))
M = CFG.num_uavs
GAMMA = 0.9


# The losses are used here without a SoftUpdate; TorchRL warns about that.
pytestmark = pytest.mark.filterwarnings("ignore:No target network updater")


def _batch(n: int = 6, seed: int = 0, **flags: torch.Tensor) -> TensorDict:
    return fake_batch(CFG, n, generator=torch.Generator().manual_seed(seed), **flags)


def _frl(**kw) -> FRLLoss:
    torch.manual_seed(1)
    return FRLLoss.from_config(CFG, net=NET, gamma=GAMMA, **kw)


def _maddpg() -> MADDPGLoss:
    torch.manual_seed(2)
    return MADDPGLoss.from_config(CFG, net=NET, gamma=GAMMA)


def _zero_grads(loss) -> None:
    for p in loss.parameters():
        p.grad = None


def agents_reached(loss, scalar: torch.Tensor) -> list[bool]:
    """For each of the M UAV actors and the BS actor: does ``scalar`` give it a non-zero gradient?

    An agent counts as reached if some leaf of its parameter slice has a non-zero
    gradient. A scalar that does not require grad reaches nobody.
    """
    _zero_grads(loss)
    if not scalar.requires_grad:
        return [False] * (M + 1)
    scalar.backward()
    reached = [False] * (M + 1)
    for leaf in loss.uav_actor_params.values(True, True):
        if leaf.grad is not None:
            for m in range(M):
                reached[m] |= bool(leaf.grad[m].abs().sum() > 0)
    for leaf in loss.bs_actor_params.values(True, True):
        if leaf.grad is not None:
            reached[M] |= bool(leaf.grad.abs().sum() > 0)
    return reached


# ------------------------------------------------------------------ networks
def test_actors_shapes_bounds_and_own_parameters() -> None:
    uav_actor, bs_actor = make_actors(CFG, net=NET)
    policy = make_joint_policy(uav_actor, bs_actor)
    td = policy(_batch(5).select(("uav", "observation"), ("bs", "observation")))
    assert td["uav", "action"].shape == (5, M, CFG.uav_action_dim)
    assert td["bs", "action"].shape == (5, 1, CFG.bs_action_dim)
    assert td["uav", "action"].abs().max() <= 1 and td["bs", "action"].abs().max() <= 1
    # Own parameters per UAV: stacked on a leading agent dim, initialised differently.
    for leaf in uav_actor.module.body.parameters():
        assert leaf.shape[0] == M
        assert not torch.equal(leaf[0], leaf[1])


def test_per_agent_joint_actions_replaces_only_own_slot() -> None:
    b = _batch(4)
    ua, ba = b["uav", "action"], b["bs", "action"]
    upi, bpi = torch.randn_like(ua), torch.randn_like(ba)
    rows = per_agent_joint_actions(ua, ba, upi, bpi)
    assert rows.shape == (4, M + 1, M * CFG.uav_action_dim + CFG.bs_action_dim)
    for i in range(M + 1):
        u = ua.clone()
        bb = ba.clone()
        if i < M:
            u[:, i] = upi[:, i]
        else:
            bb = bpi
        torch.testing.assert_close(rows[:, i], flat_joint_action(u, bb))


# ------------------------------------------------------------------ gradient paths
def test_frl_global_term_reaches_every_actor_and_detached_variant_does_not() -> None:
    loss = _frl()
    b = _batch()
    reached = agents_reached(loss, loss.actor_terms(b)["global"].sum())
    assert reached == [True] * (M + 1), reached

    # The bug we guard against: the action detached inside the global term.
    def detached_global_term() -> torch.Tensor:
        uav_pi, bs_pi = loss.online_actions(b)
        uav_a, bs_a = loss.batch_actions(b)
        rows = per_agent_joint_actions(uav_a, bs_a, uav_pi.detach(), bs_pi.detach())
        state = b["state"].unsqueeze(-2).expand(-1, M + 1, -1)
        return loss.global_q(loss.global_critic_params.detach()[0], state, rows).sum()

    assert agents_reached(loss, detached_global_term()) == [False] * (M + 1)


def test_frl_global_row_i_reaches_only_agent_i() -> None:
    loss = _frl()
    b = _batch()
    for i in range(M + 1):
        reached = agents_reached(loss, loss.actor_terms(b)["global"][:, i].sum())
        assert reached == [j == i for j in range(M + 1)], (i, reached)


def test_frl_local_term_and_full_actor_loss_reach_every_actor() -> None:
    loss = _frl()
    b = _batch()
    assert agents_reached(loss, loss.actor_terms(b)["local"].sum()) == [True] * (M + 1)
    assert agents_reached(loss, loss.actor_loss(b)["loss_actor"]) == [True] * (M + 1)
    out = loss.actor_loss(b)
    torch.testing.assert_close(out["loss_actor"], out["loss_actor_global"] + out["loss_actor_local"])


def test_maddpg_actor_term_reaches_every_actor() -> None:
    loss = _maddpg()
    assert agents_reached(loss, loss.actor_loss(_batch())["loss_actor"]) == [True] * (M + 1)


@pytest.mark.parametrize("make", [_frl, _maddpg], ids=["frl", "maddpg"])
def test_actor_loss_gives_critics_no_gradient(make) -> None:
    loss = make()
    _zero_grads(loss)
    loss.actor_loss(_batch())["loss_actor"].backward()
    assert all(p.grad is None for p in loss.critic_parameters())
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in loss.actor_parameters())
    for name in loss.critic_names:   # target copies are buffers, never in a graph
        assert not any(t.requires_grad for t in getattr(loss, f"target_{name}_params").values(True, True))


@pytest.mark.parametrize("make", [_frl, _maddpg], ids=["frl", "maddpg"])
def test_critic_loss_gives_actors_no_gradient(make) -> None:
    loss = make()
    _zero_grads(loss)
    loss.critic_loss(_batch())["loss_critic"].backward()
    assert all(p.grad is None for p in loss.actor_parameters())
    assert all(p.grad is not None for p in loss.critic_parameters())


# ------------------------------------------------------------------ TD targets by hand
# Rows: 0 = ongoing, 1 = truncated only (bootstraps), 2 = terminated (does not).
TERM = torch.tensor([False, False, True])
TRUNC = torch.tensor([False, True, False])


def _hand_batch() -> TensorDict:
    b = _batch(3, seed=7, terminated=TERM, truncated=TRUNC)
    b["next", "uav", "reward"] = torch.arange(3 * M, dtype=torch.float32).reshape(3, M, 1) / 10
    b["next", "bs", "reward"] = torch.tensor([[[-0.5]], [[0.25]], [[1.0]]])
    return b


def _perturb_targets(loss) -> None:
    """Make target copies differ from the online nets, so a mix-up cannot pass."""
    gen = torch.Generator().manual_seed(3)
    for name in ("uav_actor", "bs_actor", *loss.critic_names):
        for t in getattr(loss, f"target_{name}_params").values(True, True):
            t.data.add_(0.2 * torch.randn(t.shape, generator=gen))


def _run(module, params, inputs: dict, out_key):
    td = TensorDict(inputs, batch_size=[next(iter(inputs.values())).shape[0]])
    with params.to_module(module):
        return module(td)[out_key]


def _target_actions(loss, b):
    ua = _run(loss.uav_actor, loss.target_uav_actor_params,
              {("uav", "observation"): b["next", "uav", "observation"]}, ("uav", "action"))
    ba = _run(loss.bs_actor, loss.target_bs_actor_params,
              {("bs", "observation"): b["next", "bs", "observation"]}, ("bs", "action"))
    return ua, ba


def _not_term(b, group: str) -> torch.Tensor:
    return 1.0 - b["next", group, "terminated"].float()


@torch.no_grad()
def test_maddpg_critic_loss_equals_hand_td_targets() -> None:
    loss = _maddpg()
    _perturb_targets(loss)
    b = _hand_batch()
    n = 3
    ua, ba = _target_actions(loss, b)
    joint_next = torch.cat([ua.reshape(n, -1), ba.reshape(n, -1)], -1)
    joint = torch.cat([b["uav", "action"].reshape(n, -1), b["bs", "action"].reshape(n, -1)], -1)
    expected = {}
    for group, count in (("uav", M), ("bs", 1)):
        critic = getattr(loss, f"{group}_critic")

        def q(params, state, act):
            return _run(critic, params, {
                (group, "critic_state"): state[:, None].expand(n, count, -1),
                (group, "joint_action"): act[:, None].expand(n, count, -1)},
                (group, "state_action_value"))

        q_next = q(getattr(loss, f"target_{group}_critic_params"), b["next", "state"], joint_next)
        r = b["next", group, "reward"]
        y = r + GAMMA * _not_term(b, group) * q_next
        # truncated-but-not-terminated bootstraps, terminated does not
        torch.testing.assert_close(y[2], r[2])
        torch.testing.assert_close(y[1], r[1] + GAMMA * q_next[1])
        pred = q(getattr(loss, f"{group}_critic_params"), b["state"], joint)
        expected[group] = sum(((pred[:, i] - y[:, i]) ** 2).mean() for i in range(count))
        torch.testing.assert_close(loss.target_values(b)[group], y)
    out = loss.critic_loss(b)
    torch.testing.assert_close(out["loss_critic_uav"], expected["uav"])
    torch.testing.assert_close(out["loss_critic_bs"], expected["bs"])
    torch.testing.assert_close(out["loss_critic"], expected["uav"] + expected["bs"])


@torch.no_grad()
@pytest.mark.parametrize("twin", [True, False], ids=["twin", "single"])
def test_frl_critic_loss_equals_hand_td_targets(twin: bool) -> None:
    loss = _frl(policy_noise=0.0, twin_global=twin)
    _perturb_targets(loss)
    b = _hand_batch()
    n = 3
    ua, ba = _target_actions(loss, b)            # with σ = 0, ã' = μ'(o')
    joint_next = torch.cat([ua.reshape(n, -1), ba.reshape(n, -1)], -1)
    joint = torch.cat([b["uav", "action"].reshape(n, -1), b["bs", "action"].reshape(n, -1)], -1)
    g = loss.global_critic

    def gq(params, state, act):
        return _run(g, params, {"state": state, "joint_action": act}, "global_value")

    q_next = [gq(p, b["next", "state"], joint_next) for p in loss.target_global_critic_params.unbind(0)]
    assert len(q_next) == (2 if twin else 1)
    q_min = torch.minimum(q_next[0], q_next[-1])
    r_g = b["next", "bs", "reward"].reshape(n, 1)
    y_g = r_g + GAMMA * _not_term(b, "bs").reshape(n, 1) * q_min
    torch.testing.assert_close(y_g[2], r_g[2])
    torch.testing.assert_close(y_g[1], r_g[1] + GAMMA * q_min[1])
    torch.testing.assert_close(loss.global_target(b), y_g)
    if twin:   # the min matters: the twins disagree on this batch
        assert not torch.allclose(q_next[0], q_next[1])
    expected_global = sum(((gq(p, b["state"], joint) - y_g) ** 2).mean()
                          for p in loss.global_critic_params.unbind(0))

    expected_local = {}
    for group, obs_key, act, count in (("uav", ("uav", "observation"), ua, M),
                                       ("bs", ("bs", "observation"), ba, 1)):
        critic = getattr(loss, f"{group}_local_critic")
        q_loc_next = _run(critic, getattr(loss, f"target_{group}_local_critic_params"),
                          {obs_key: b["next", *obs_key], (group, "action"): act},
                          (group, "local_value"))
        r = b["next", group, "reward"]
        y = r + GAMMA * _not_term(b, group) * q_loc_next
        torch.testing.assert_close(y[2], r[2])
        torch.testing.assert_close(loss.local_targets(b)[group], y)
        pred = _run(critic, getattr(loss, f"{group}_local_critic_params"),
                    {obs_key: b[obs_key], (group, "action"): b[group, "action"]},
                    (group, "local_value"))
        expected_local[group] = sum(((pred[:, i] - y[:, i]) ** 2).mean() for i in range(count))

    out = loss.critic_loss(b)
    torch.testing.assert_close(out["loss_global"], expected_global)
    torch.testing.assert_close(out["loss_local_uav"], expected_local["uav"])
    torch.testing.assert_close(out["loss_local_bs"], expected_local["bs"])
    torch.testing.assert_close(out["loss_critic"],
                               expected_global + expected_local["uav"] + expected_local["bs"])


@torch.no_grad()
def test_frl_target_smoothing_noise_is_clipped() -> None:
    b = _batch(64)
    loss = _frl(policy_noise=0.0)
    mu_uav, mu_bs = loss.target_policy_actions(b)
    ua, ba = loss.smoothed_target_actions(b)
    torch.testing.assert_close(ua, mu_uav)
    torch.testing.assert_close(ba, mu_bs)

    loss.policy_noise, loss.noise_clip = 100.0, 0.3     # huge noise: nearly always clipped
    for mu, smoothed in zip((mu_uav, mu_bs), loss.smoothed_target_actions(b)):
        assert smoothed.abs().max() <= 1.0
        delta = smoothed - mu
        assert delta.abs().max() <= 0.3 + 1e-6
        inside = delta[mu.abs() < 0.7].abs()             # not hit by the ±1 action clip
        at_clip = (inside - 0.3).abs() < 1e-5            # P(|N(0, 100)| < 0.3) ≈ 0.24 %
        assert at_clip.float().mean() > 0.97


# ------------------------------------------------------------------ ablations and keys
def test_frl_without_local_critics() -> None:
    loss = _frl(use_local_critics=False)
    assert not loss.use_local_critics
    assert loss.critic_names == ("global_critic",)
    children = dict(loss.named_children())
    assert not any("local" in name for name in children), sorted(children)
    b = _batch()
    out = loss.actor_loss(b)
    assert "loss_actor_local" not in out.keys()
    torch.testing.assert_close(out["loss_actor"], out["loss_actor_global"])
    assert set(loss.critic_loss(b).keys()) >= {"loss_critic", "loss_global"}
    assert "loss_local_uav" not in loss.critic_loss(b).keys()
    assert agents_reached(loss, loss.actor_loss(b)["loss_actor"]) == [True] * (M + 1)


def test_frl_single_global_critic() -> None:
    loss = _frl(twin_global=False)
    assert loss.num_global_critics == 1 and not loss.twin_global
    assert loss.global_critic_params.batch_size == torch.Size([1])
    assert torch.isfinite(loss(_batch())["loss_critic"])


def test_twin_global_critics_are_independently_initialised() -> None:
    loss = _frl()
    for leaf in loss.global_critic_params.values(True, True):
        assert leaf.shape[0] == 2 and not torch.equal(leaf[0], leaf[1])


@pytest.mark.parametrize("make", [_frl, _maddpg], ids=["frl", "maddpg"])
def test_set_keys_renames_what_the_loss_reads(make) -> None:
    loss = make()
    b = _batch()
    torch.manual_seed(0)
    ref = loss.critic_loss(b)["loss_critic"]
    renamed = b.clone()
    renamed["next", "uav", "r"] = renamed["next", "uav"].pop("reward")
    renamed["joint_state"] = renamed.pop("state")
    renamed["next", "joint_state"] = renamed["next"].pop("state")
    loss.set_keys(uav_reward=("uav", "r"), state="joint_state")
    torch.manual_seed(0)
    torch.testing.assert_close(loss.critic_loss(renamed)["loss_critic"], ref)
    assert ("next", "uav", "r") in loss.in_keys
    with pytest.raises(ValueError):
        loss.set_keys(not_a_key="x")


@pytest.mark.parametrize("make", [_frl, _maddpg], ids=["frl", "maddpg"])
def test_forward_returns_both_losses_and_policy_shares_weights(make) -> None:
    loss = make()
    out = loss(_batch())
    assert {"loss_critic", "loss_actor"} <= set(out.keys())
    assert all(v.shape == () for v in out.values())
    policy_params = {id(p) for p in loss.policy.parameters()}
    assert policy_params == {id(p) for p in loss.actor_parameters()}
    assert not policy_params & {id(p) for p in loss.critic_parameters()}


def test_td0_target_by_hand():
    """``y = r + γ·(1 − terminated)·Q'``: 2 + 0.5·10 = 7 live; r = 3 terminated, whatever Q'
    is (a non-finite Q' of a terminated sample does not leak into its target)."""
    from uavmec.objectives import td0_target

    reward = torch.tensor([[2.0], [3.0]])
    terminated = torch.tensor([[False], [True]])
    q_next = torch.tensor([[10.0], [float("nan")]])
    want = torch.tensor([[7.0], [3.0]])
    torch.testing.assert_close(td0_target(reward, terminated, q_next, 0.5), want)
    torch.testing.assert_close(td0_target(reward, terminated, q_next, torch.tensor([[0.5], [0.25]])),
                               want)
    live = td0_target(reward, torch.zeros_like(terminated), torch.tensor([[10.0], [4.0]]),
                      torch.tensor([[0.5], [0.25]]))
    torch.testing.assert_close(live, torch.tensor([[7.0], [4.0]]))

"""Federated aggregation of the UAV actors (SPEC §10): synchronous θ_m ← Σ_j Ω_mj θ_j."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDictBase

from uavmec.env.config import EnvConfig
from uavmec.models import NetworkConfig
from uavmec.objectives import FRLLoss, Federation, fake_batch, federate_, federation_matrix
from uavmec.training.learner import make_learner

CFG = EnvConfig(num_uavs=3, num_devices=4, hop2_subcarriers=2)
NET = NetworkConfig(actor_hidden=(32, 32), local_critic_hidden=(32,), global_critic_hidden=(32,))
M = CFG.num_uavs

pytestmark = pytest.mark.filterwarnings("ignore:No target network updater")


def _loss() -> FRLLoss:
    torch.manual_seed(0)
    return FRLLoss.from_config(CFG, net=NET)


def _leaves(params: TensorDictBase) -> dict:
    return {k: v.detach().clone() for k, v in params.items(True, True)}


def test_federation_matrix_entries() -> None:
    omega = federation_matrix(4, 0.4)
    expected = torch.full((4, 4), 0.2)
    expected.fill_diagonal_(0.4)
    torch.testing.assert_close(omega, expected)
    torch.testing.assert_close(omega.sum(1), torch.ones(4))
    torch.testing.assert_close(federation_matrix(1, 0.3), torch.ones(1, 1))
    torch.testing.assert_close(federation_matrix(3, 1.0), torch.eye(3))
    torch.testing.assert_close(federation_matrix(3, 1 / 3), torch.full((3, 3), 1 / 3))
    for bad in (-0.1, 1.5):
        with pytest.raises(ValueError, match="w"):
            federation_matrix(3, bad)
    with pytest.raises(ValueError):
        federation_matrix(0, 0.5)


@pytest.mark.parametrize("w", [0.5, 0.0, 0.8])
def test_federation_is_omega_times_snapshot_for_every_leaf(w: float) -> None:
    loss = _loss()
    params = loss.uav_actor_params
    snapshot = _leaves(params)
    omega = federation_matrix(M, w)
    tensors_before = {k: v for k, v in params.items(True, True)}
    federate_(params, omega)
    assert len(snapshot) == 6   # 3 linear layers × (weight, bias)
    for key, theta in snapshot.items():
        mixed = params.get(key)
        assert mixed is tensors_before[key]          # in place: same tensors for the optimizer
        einsum = torch.einsum("mj,j...->m...", omega, theta)
        naive = torch.stack([sum(omega[m, j] * theta[j] for j in range(M)) for m in range(M)])
        torch.testing.assert_close(mixed, einsum)
        torch.testing.assert_close(mixed, naive)


def test_full_averaging_makes_agents_identical_and_w1_is_noop() -> None:
    loss = _loss()
    before = _leaves(loss.uav_actor_params)
    federate_(loss.uav_actor_params, federation_matrix(M, 1.0))
    for key, theta in before.items():
        assert torch.equal(loss.uav_actor_params.get(key), theta)
    federate_(loss.uav_actor_params, federation_matrix(M, 1.0 / M))
    for key, theta in before.items():
        mixed = loss.uav_actor_params.get(key)
        torch.testing.assert_close(mixed, theta.mean(0, keepdim=True).expand_as(theta))


def test_federation_leaves_bs_actor_critics_and_targets_alone() -> None:
    loss = _loss()
    before = {k: v.clone() for k, v in loss.state_dict().items()}
    federate_(loss.uav_actor_params, federation_matrix(M, 0.5))
    after = loss.state_dict()
    changed = {k for k in before if not torch.equal(before[k], after[k])}
    assert changed and all(k.startswith("uav_actor_params.") for k in changed), sorted(changed)


def test_sequential_in_place_mixing_differs_from_synchronous() -> None:
    """The bug we guard against: agent m mixing already-updated agents < m."""
    loss = _loss()
    omega = federation_matrix(M, 0.5)
    snapshot = _leaves(loss.uav_actor_params)
    sequential = {k: v.clone() for k, v in snapshot.items()}
    for theta in sequential.values():
        for m in range(M):
            theta[m] = sum(omega[m, j] * theta[j] for j in range(M))   # reads half-updated weights
    federate_(loss.uav_actor_params, omega)
    for key in snapshot:
        sync = loss.uav_actor_params.get(key)
        torch.testing.assert_close(sync[0], sequential[key][0])      # agent 0 sees no update yet
        assert not torch.allclose(sync[1:], sequential[key][1:]), key


def test_federation_reaches_collector_policy_and_keeps_optimizer_state() -> None:
    learner = make_learner("frl", CFG, net=NET, seed=0, policy_delay=1, federation_every=3,
                           federation_weight=0.5)
    batch = fake_batch(CFG, 8, generator=torch.Generator().manual_seed(0))
    for _ in range(2):
        learner.update(batch)
    assert learner.federation_rounds == 0
    obs = batch.select(("uav", "observation"), ("bs", "observation"))
    # Expected: the round after the 3rd actor step mixes the weights *after* that step.
    learner.actor_optim.step = _wrap_step(learner.actor_optim.step, learner)
    learner.update(batch)
    assert learner.federation_rounds == 1
    mixed = learner.policy(obs.clone())["uav", "action"]
    with learner.loss.uav_actor_params.to_module(learner.loss.uav_actor):
        direct = learner.loss.uav_actor(obs.clone())["uav", "action"]
    torch.testing.assert_close(mixed, direct)
    torch.testing.assert_close(mixed, learner.loss.policy(obs.clone())["uav", "action"])
    for key, theta in learner._pre_federation.items():  # type: ignore[attr-defined]
        torch.testing.assert_close(learner.loss.uav_actor_params.get(key),
                                   torch.einsum("mj,j...->m...", learner.federation.omega, theta))
    for p, state in learner.actor_optim.state.items():   # Adam state: exactly the step's state
        for k, v in state.items():
            torch.testing.assert_close(v, learner._post_step_state[id(p)][k])  # type: ignore[attr-defined]


def _wrap_step(step, learner):
    """Record the actor weights and Adam state right after the optimizer step (pre-federation)."""

    def wrapped(*args, **kwargs):
        out = step(*args, **kwargs)
        learner._pre_federation = _leaves(learner.loss.uav_actor_params)
        learner._post_step_state = {id(p): {k: v.clone() for k, v in s.items()}
                                    for p, s in learner.actor_optim.state.items()}
        return out

    return wrapped


def test_federation_schedule() -> None:
    fed = Federation(num_agents=M, weight=0.5, every=3)
    assert [fed.due(n) for n in range(7)] == [False, False, False, True, False, False, True]
    with pytest.raises(ValueError):
        Federation(num_agents=M, every=0)
    loss = _loss()
    with pytest.raises(ValueError, match="agent dim"):
        federate_(loss.bs_actor_params, federation_matrix(M, 0.5))


def test_frl_starts_from_one_common_initialisation() -> None:
    """SPEC §10: federated UAV actors start from one initialisation (FedAvg's broadcast):
    before the first round every UAV actor (and its target) is the same; with
    ``federation_weight=1`` a round leaves them as they are; ``independent`` is the
    ablation with M different initialisations."""
    from uavmec.objectives import fake_batch
    from uavmec.training.learner import make_learner

    learner = make_learner("frl", CFG, net=NET, seed=0)            # learning=paper: common
    for params in (learner.loss.uav_actor_params, learner.loss.target_uav_actor_params):
        for leaf in params.values(True, True):
            assert all(torch.equal(leaf[0], leaf[m]) for m in range(1, M))
    independent = make_learner("frl", CFG, net=NET, seed=0, federation_init="independent")
    assert any(not torch.equal(leaf[0], leaf[1])
               for leaf in independent.loss.uav_actor_params.values(True, True))
    lone = make_learner("frl", CFG, net=NET, seed=0, federation_weight=1.0, federation_every=1,
                        policy_delay=1, federation_init="independent")
    batch = fake_batch(CFG, 8, generator=torch.Generator().manual_seed(0))
    for _ in range(2):
        lone.update(batch)
    before = {k: v.clone() for k, v in lone.loss.uav_actor_params.items(True, True)}
    lone.federation(lone.loss.uav_actor_params)                 # one round at w = 1
    for key, leaf in before.items():
        assert torch.equal(lone.loss.uav_actor_params.get(key), leaf)
    assert lone.federation_rounds == 2

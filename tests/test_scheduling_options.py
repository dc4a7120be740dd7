"""The BS actor's per-UAV head (``bs_head=shared``, issue 26: one hop-2 subcarrier), on tiny
configs; the measurements are in docs/notes/learning-study.md ("Scarce subcarriers")."""

from __future__ import annotations

import pytest
import torch

import uavmec
from uavmec.env.config import EnvConfig
from uavmec.models import NetworkConfig
from uavmec.models.actors import make_bs_actor
from uavmec.objectives import fake_batch
from uavmec.training.learner import make_learner

CFG = EnvConfig(num_uavs=3, num_devices=4, hop2_subcarriers=2)
NET = NetworkConfig(actor_hidden=(16, 16), local_critic_hidden=(16,), global_critic_hidden=(16,))


def _permute_bs_observation(cfg: EnvConfig, obs: torch.Tensor, perm: torch.Tensor) -> torch.Tensor:
    """The BS observation ``[*, 1, O_B]`` with the UAVs reordered by ``perm`` (module
    uavmec.env.observations: A^B, gain M·L, interference M·L, backlogs 3·M, t/T)."""
    m, k, l_ = cfg.num_uavs, cfg.num_devices, cfg.hop2_subcarriers
    x = obs[..., 0, :]
    gain = x[..., k:k + m * l_].unflatten(-1, (m, l_))[..., perm, :].flatten(-2)
    interf = x[..., k + m * l_:k + 2 * m * l_].unflatten(-1, (m, l_))[..., perm, :].flatten(-2)
    start = k + 2 * m * l_
    back = x[..., start:start + 3 * m].unflatten(-1, (3, m))[..., perm].flatten(-2)
    return torch.cat([x[..., :k], gain, interf, back, x[..., -1:]], -1).unsqueeze(-2)


def test_shared_bs_head_treats_the_uavs_alike() -> None:
    """Permuting the UAVs in the BS observation permutes its scores' rows and its CPU
    weights the same way (an MLP head does not: it gives every UAV its own bias)."""
    env = uavmec.make_env(batch_size=(6,), seed=2, hop2_subcarriers=2)
    cfg = env.cfg
    td = env.rollout(5, break_when_any_done=False)               # random actions: busy queues
    obs = td["next", "bs", "observation"].reshape(-1, 1, cfg.bs_obs_dim)
    perm = torch.tensor([3, 0, 4, 1, 2])
    m, l_ = cfg.num_uavs, cfg.hop2_subcarriers
    for head, equivariant in (("shared", True), ("mlp", False)):
        torch.manual_seed(0)
        actor = make_bs_actor(cfg, net=NET, bs_head=head).module
        a, b = actor(obs), actor(_permute_bs_observation(cfg, obs, perm))
        scores_a = a[..., 0, :m * l_].unflatten(-1, (m, l_))[:, perm]
        cpu_a = a[..., 0, m * l_:][:, perm]
        same = (torch.allclose(scores_a, b[..., 0, :m * l_].unflatten(-1, (m, l_)), atol=1e-6)
                and torch.allclose(cpu_a, b[..., 0, m * l_:], atol=1e-6))
        assert same is equivariant, head
    with pytest.raises(ValueError, match="bs_head"):
        make_bs_actor(cfg, net=NET, bs_head="attention")


@pytest.mark.parametrize("algo", ["frl", "maddpg"])
def test_shared_bs_head_trains_in_both_algorithms_and_reaches_every_output(algo: str) -> None:
    """One actor step with ``bs_head=shared``: finite losses, and the actor gradient reaches
    both shared heads (the scores' and the CPU weights')."""
    learner = make_learner(algo, CFG, net=NET, seed=0, bs_head="shared", policy_delay=1)
    batch = fake_batch(CFG, 8, generator=torch.Generator().manual_seed(0))
    logs = learner.update(batch.clone())
    assert logs["actor_updated"] == 1.0 and all(torch.isfinite(torch.tensor(v)) for v in logs.values())
    loss = learner.loss
    loss.zero_grad(set_to_none=True)
    loss.actor_loss(batch)["loss_actor"].backward()
    grads = {k: p.grad for k, p in loss.bs_actor_params.items(True, True) if p.grad is not None}
    for head in ("score", "cpu_head"):
        assert any(head in ".".join(k) and bool(g.abs().sum() > 0) for k, g in grads.items()), head


def test_shared_bs_head_as_a_residual_starts_at_the_prior() -> None:
    """With a prior, the shared head's output layers start at zero, so the BS's untrained
    action is exactly the prior's (as for every other head, SPEC §10b)."""
    actor = make_bs_actor(CFG, net=NET, bs_head="shared", prior="greedy")
    obs = torch.randn(5, 1, CFG.bs_obs_dim)
    prior = torch.rand(5, 1, CFG.bs_action_dim) * 2 - 1
    torch.testing.assert_close(actor.module(obs, prior), prior)

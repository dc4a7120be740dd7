"""SPEC §10b learning options: n-step targets, reward centring, the greedy prior,
``algo.learn``, the shared score head, target updates per critic step, warm-up."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictSequential

import uavmec
from uavmec.env.config import EnvConfig
from uavmec.env.observations import uav_device_features
from uavmec.models import NetworkConfig
from uavmec.models.actors import action_part_masks, make_actors
from uavmec.objectives import fake_batch
from uavmec.policies import make_heuristic
from uavmec.policies.prior import with_prior
from uavmec.training.learner import make_learner
from uavmec.training.loop import Profile, _to_replay, make_multistep

CFG = EnvConfig(num_uavs=3, num_devices=4, hop2_subcarriers=2)
NET = NetworkConfig(actor_hidden=(16, 16), local_critic_hidden=(16,), global_critic_hidden=(16,))


# ------------------------------------------------------------------ n-step returns
def _trajectory_batch(rewards_bs: list[float], truncated_at: set[int]) -> TensorDict:
    """One env, T steps: BS reward r_t given, UAV rewards 10·r_t; ``obs_t = t`` as a marker."""
    t_len, m = len(rewards_bs), CFG.num_uavs
    r = torch.tensor(rewards_bs).reshape(1, t_len, 1, 1)
    trunc = torch.zeros(1, t_len, 1, dtype=torch.bool)
    for t in truncated_at:
        trunc[0, t] = True
    term = torch.zeros_like(trunc)
    marker = torch.arange(t_len, dtype=torch.float32).reshape(1, t_len, 1, 1)
    data = {
        ("uav", "observation"): marker.expand(1, t_len, m, 1).clone(),
        ("next", "uav", "observation"): (marker + 1).expand(1, t_len, m, 1).clone(),
        ("bs", "observation"): marker.clone(), ("next", "bs", "observation"): marker + 1,
        ("next", "bs", "reward"): r, ("next", "uav", "reward"): 10 * r.expand(1, t_len, m, 1),
        ("next", "done"): trunc, ("next", "truncated"): trunc.clone(),
        ("next", "terminated"): term,
    }
    for g, n in (("uav", m), ("bs", 1)):
        for key, v in (("done", trunc), ("truncated", trunc), ("terminated", term)):
            data[("next", g, key)] = v.unsqueeze(-2).expand(1, t_len, n, 1).clone()
    return TensorDict(data, batch_size=[1, t_len])


def test_n_step_targets_by_hand_with_truncation_and_reset() -> None:
    """n = 3, γ = 0.5; the episode is truncated at t = 3 and a new one starts at t = 4."""
    learner = make_learner("maddpg", CFG, net=NET, seed=0, n_step=3, gamma=0.5)
    ms = make_multistep(learner)
    r = [1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0]
    first = _to_replay(_trajectory_batch(r, {3}), ms)
    # the last n = 3 frames are held back until the next batch (their n-step future is unknown)
    assert first.shape == (5,)
    # the next batch continues the second episode (t = 8.. of the env's clock)
    second = _to_replay(_trajectory_batch([256.0] * 8, set()), ms)
    assert second.shape == (8,)
    g = 0.5
    expected = {
        0: (1 + g * 2 + g**2 * 4, 3, 3.0),      # r0 + γ r1 + γ² r2, bootstrap on obs 3
        1: (2 + g * 4 + g**2 * 8, 3, 4.0),      # ends exactly at the truncation step
        2: (4 + g * 8, 2, 4.0),                 # truncation inside the n steps: stops there
        3: (8.0, 1, 4.0),                       # the truncated step itself: one reward
        4: (16 + g * 32 + g**2 * 64, 3, 7.0),   # after the reset: a fresh sum
    }
    for t, (ret, k, next_obs) in expected.items():
        assert float(first["next", "bs", "reward"][t].squeeze()) == pytest.approx(ret)
        assert torch.allclose(first["next", "uav", "reward"][t], torch.tensor(10 * ret))
        assert int(first["steps_to_next_obs"][t]) == k
        assert float(first["next", "bs", "observation"][t].squeeze()) == next_obs
        # done flags stay those of step t (truncation is not termination: bootstrap)
        assert bool(first["next", "truncated"][t]) == (t == 3)
    # the held-back frames t = 5, 6, 7 of the first batch come out first, summing into batch 2
    assert float(second["next", "bs", "reward"][0].squeeze()) == pytest.approx(32 + g * 64 + g**2 * 128)
    assert float(second["next", "bs", "reward"][2].squeeze()) == pytest.approx(128 + g * 256 + g**2 * 256)


def test_n_step_loss_bootstraps_with_gamma_to_the_k() -> None:
    """y = R + γ^k·Q'(s_{t+k}); with k = 1 and R = r it is the TD(0) target."""
    learner = make_learner("maddpg", CFG, net=NET, seed=0, gamma=0.9)
    loss = learner.loss
    batch = fake_batch(CFG, 6, generator=torch.Generator().manual_seed(0))
    td0 = loss.target_values(batch.clone())
    batch["steps_to_next_obs"] = torch.tensor([1, 2, 3, 1, 2, 3])
    nstep = loss.target_values(batch)
    with torch.no_grad():
        q_next = (td0["bs"] - batch["next", "bs", "reward"]) / 0.9          # Q'(s', μ'(o'))
    gk = torch.tensor([0.9, 0.81, 0.729, 0.9, 0.81, 0.729]).reshape(6, 1, 1)
    torch.testing.assert_close(nstep["bs"], batch["next", "bs", "reward"] + gk * q_next)


def test_reward_centring_shifts_targets_by_the_running_mean() -> None:
    learner = make_learner("frl", CFG, net=NET, seed=0, gamma=0.5, reward_centering=True)
    loss = learner.loss
    batch = fake_batch(CFG, 8, generator=torch.Generator().manual_seed(1))
    batch["next", "bs", "reward"] = torch.full((8, 1, 1), -3.0)
    batch["steps_to_next_obs"] = torch.tensor([1, 2] * 4)
    # R is an n-step sum: a constant per-step reward -3 sums to -3·(1 − γ^k)/(1 − γ)
    horizon = torch.tensor([1.0, 1.5] * 4).reshape(8, 1, 1)
    batch["next", "bs", "reward"] = -3.0 * horizon
    centred = loss.centred_reward(batch, "bs", update=True)
    assert float(loss.reward_mean_bs) == pytest.approx(-3.0)       # first batch sets r̄
    torch.testing.assert_close(centred, torch.zeros(8, 1, 1))
    # later batches move r̄ by the EMA rate only
    batch["next", "bs", "reward"] = -1.0 * horizon
    loss.centred_reward(batch, "bs", update=True)
    assert float(loss.reward_mean_bs) == pytest.approx(-3.0 + loss.centering_rate * 2.0)


# ------------------------------------------------------------------ the greedy prior
@pytest.mark.parametrize("algo", ["frl", "maddpg"])
@pytest.mark.parametrize("score_head", ["mlp", "shared", "cell"])
def test_fresh_residual_policy_is_exactly_greedy(algo: str, score_head: str) -> None:
    """The untrained residual policy is the prior, and the prior (greedy's observation-only
    twin) plays greedy's episodes exactly: for stage-0 devices A^U = A^B (the last task
    delivered to the UAV is the last one delivered to the BS), and only stage-0 devices'
    scores and ages enter hop 1 and the move."""
    cfg = EnvConfig()
    learner = make_learner(algo, cfg, net=NET, seed=3, prior="greedy", score_head=score_head)
    with torch.no_grad():
        env = with_prior(uavmec.make_env(batch_size=(4,), seed=11), "greedy")
        ours = env.rollout(cfg.episode_slots, learner.policy, break_when_any_done=False)
        ref_env = uavmec.make_env(batch_size=(4,), seed=11)
        ref = ref_env.rollout(cfg.episode_slots, make_heuristic("greedy", cfg),
                              break_when_any_done=False)
        twin = make_heuristic("greedy_obs", cfg)(ours.select(("uav", "observation"),
                                                              ("bs", "observation")).clone())
    for key in (("next", "info", "aoi_bs"), ("next", "info", "aoi_uav"),
                ("next", "info", "delivered")):
        assert torch.equal(ours[key], ref[key]), key
    # positions read back from the observation (÷ area, × area): equal to rounding, in m
    torch.testing.assert_close(ours["next", "info", "uav_pos"], ref["next", "info", "uav_pos"],
                               rtol=0, atol=1e-3)
    # backlogs read back from the BS observation (÷ mean size): equal to rounding
    torch.testing.assert_close(ours["bs", "action"], ref["bs", "action"], rtol=0, atol=1e-5)
    assert torch.equal(ours["uav", "action"], ours["uav", "prior_action"])
    assert torch.equal(ours["uav", "prior_action"], twin["uav", "action"])
    torch.testing.assert_close(ours["uav", "action"][..., :2], ref["uav", "action"][..., :2],
                               rtol=0, atol=1e-5)  # moves: positions read back from obs


@pytest.mark.parametrize("prior", ["greedy", "static"])
def test_prior_ignores_what_the_agent_does_not_observe(prior: str) -> None:
    """SPEC §10b: the prior acts on the agent's own observation only. Changing the BS-tier
    age A^B (which no UAV observes) and every other privileged entry leaves every prior
    action unchanged; changing UAV 1's observation leaves UAV 0's prior unchanged."""
    env = with_prior(uavmec.make_env(batch_size=(3,), seed=5), prior)
    td = env.rollout(12, make_heuristic("random", env.cfg, seed=1), break_when_any_done=False)
    last = td["next"][:, -1]
    transform = env.transform
    base = transform._call(last.clone())
    moved = last.clone()
    moved["info", "aoi_bs"] = moved["info", "aoi_bs"] * 7.0 + torch.arange(env.cfg.num_devices)
    moved["info", "dev_pos"] = moved["info", "dev_pos"].flip(-2)
    moved["info", "hop2_backlog_bits"] = torch.rand_like(moved["info", "hop2_backlog_bits"])
    after = transform._call(moved)
    for key in (("uav", "prior_action"), ("bs", "prior_action")):
        assert torch.equal(after[key], base[key]), key
    other = last.clone()
    obs = other["uav", "observation"].clone()
    obs[:, 1] = torch.rand_like(obs[:, 1])
    other["uav", "observation"] = obs
    after = transform._call(other)
    assert torch.equal(after["uav", "prior_action"][:, 0], base["uav", "prior_action"][:, 0])
    assert not torch.equal(after["uav", "prior_action"][:, 1], base["uav", "prior_action"][:, 1])
    # and the A^B-reading greedy does move with A^B: the test can fail
    greedy = make_heuristic("greedy", env.cfg)
    a = greedy(last.clone())["uav", "action"]
    b = greedy(moved.clone())["uav", "action"]
    assert not torch.equal(a, b)


def test_learn_move_only_moves_and_gradient_reaches_only_move_outputs() -> None:
    learner = make_learner("frl", CFG, net=NET, seed=0, prior="greedy", learn=["move"],
                           prior_scale=1.0)
    loss = learner.loss
    env = with_prior(uavmec.make_env(batch_size=(6,), seed=2, num_uavs=3, num_devices=4,
                                     hop2_subcarriers=2), "greedy")
    td = env.reset()
    # give the residual body non-zero output weights so that it acts
    with torch.no_grad():
        for p in loss.uav_actor_params.values(True, True):
            p.add_(0.3 * torch.randn_like(p))
    uav_pi, bs_pi = loss.online_actions(td)
    prior_u, prior_b = td["uav", "prior_action"], td["bs", "prior_action"]
    uav_mask, _ = action_part_masks(CFG, ["move"])
    assert uav_mask.tolist() == [1, 1] + [0] * (CFG.uav_action_dim - 2)
    torch.testing.assert_close(uav_pi[..., 2:], prior_u[..., 2:], rtol=0, atol=0)
    torch.testing.assert_close(bs_pi, prior_b, rtol=0, atol=0)
    assert not torch.equal(uav_pi[..., :2], prior_u[..., :2])
    # ∂a/∂θ: only the move entries carry gradient
    for part, expect_grad in ((uav_pi[..., :2], True), (uav_pi[..., 2:], False), (bs_pi, False)):
        loss.zero_grad(set_to_none=True)
        if part.requires_grad:
            part.sum().backward(retain_graph=True)
        grads = [p.grad for p in loss.actor_parameters() if p.grad is not None]
        has = any(bool(g.abs().sum() > 0) for g in grads)
        assert has == expect_grad


def test_score_centring_removes_the_common_shift_of_the_score_residual() -> None:
    """Residual a = clip(prior + β·tanh(u)): with ``score_centring`` the score entries of the
    residual have zero mean over the K devices (no clipping at prior 0); the others are as
    without centring."""
    cfg = EnvConfig(num_uavs=3, num_devices=4, hop2_subcarriers=2)
    outs = {}
    for centring in (False, True):
        actor, _ = make_actors(cfg, net=NET, prior="greedy", score_head="shared",
                               score_centring=centring)
        torch.manual_seed(0)
        with torch.no_grad():
            for p in actor.parameters():
                p.copy_(0.5 * torch.randn_like(p))
        obs = torch.randn(6, 3, cfg.uav_obs_dim, generator=torch.Generator().manual_seed(1))
        prior = torch.zeros(6, 3, cfg.uav_action_dim)
        td = TensorDict({("uav", "observation"): obs, ("uav", "prior_action"): prior},
                        batch_size=[6])
        with torch.no_grad():
            outs[centring] = actor(td)["uav", "action"]
    k = cfg.num_devices
    plain, centred = outs[False], outs[True]
    torch.testing.assert_close(centred[..., 2:2 + k].mean(-1), torch.zeros(6, 3), atol=1e-6,
                               rtol=0)
    torch.testing.assert_close(centred[..., 2:2 + k],
                               plain[..., 2:2 + k] - plain[..., 2:2 + k].mean(-1, keepdim=True))
    torch.testing.assert_close(centred[..., :2], plain[..., :2])
    torch.testing.assert_close(centred[..., 2 + k:], plain[..., 2 + k:])
    assert plain[..., 2:2 + k].mean(-1).abs().max() > 1e-3   # the check has something to remove


def test_learn_needs_a_prior_and_names_valid_parts() -> None:
    with pytest.raises(ValueError, match="prior"):
        make_learner("frl", CFG, net=NET, learn=["move"])
    with pytest.raises(ValueError, match="unknown part 'speed'"):
        make_learner("frl", CFG, net=NET, prior="greedy", learn=["speed"])
    with pytest.raises(ValueError, match="unknown prior"):
        with_prior(uavmec.make_env(), "oracle")


# ------------------------------------------------------------------ shared score head
@pytest.mark.parametrize("score_head", ["shared", "cell"])
def test_shared_score_head_is_permutation_equivariant(score_head: str) -> None:
    cfg = EnvConfig(num_uavs=2, num_devices=6, hop2_subcarriers=2)
    uav_actor, _ = make_actors(cfg, net=NET, score_head=score_head)
    env = uavmec.make_env(batch_size=(3,), seed=5, num_uavs=2, num_devices=6, hop2_subcarriers=2)
    obs = env.reset()["uav", "observation"]
    perm = torch.tensor([3, 0, 5, 1, 4, 2])
    k = cfg.num_devices
    # permute the devices inside the observation (every per-device block, xy pairs together)
    blocks = [obs[..., i * k:(i + 1) * k][..., perm] for i in (0, 1)]
    rel = obs[..., 2 * k:4 * k].unflatten(-1, (k, 2))[..., perm, :].flatten(-2)
    more = [obs[..., (4 + i) * k:(5 + i) * k][..., perm] for i in range(4)]
    obs_p = torch.cat([*blocks, rel, *more, obs[..., 8 * k:]], -1)
    feats, feats_p = uav_device_features(obs, k), uav_device_features(obs_p, k)
    torch.testing.assert_close(feats_p, feats[..., perm, :])

    def act(o: torch.Tensor) -> torch.Tensor:
        return uav_actor(TensorDict({("uav", "observation"): o}, batch_size=[3]))["uav", "action"]

    a, a_p = act(obs), act(obs_p)
    torch.testing.assert_close(a_p[..., 2:2 + k], a[..., 2:2 + k][..., perm])


# ------------------------------------------------------------------ schedule options
def _td_equal(a, b) -> bool:
    return all(torch.equal(x, y) for x, y in zip(a.values(True, True), b.values(True, True)))


def test_target_update_per_critic_step_and_critic_warmup() -> None:
    batch = fake_batch(CFG, 16, generator=torch.Generator().manual_seed(0))
    learner = make_learner("frl", CFG, net=NET, seed=0, target_update="critic", critic_warmup=3,
                           tau=0.5, federation_every=None)
    loss = learner.loss
    before = loss.target_global_critic_params.detach().clone()
    logs = [learner.update(batch.clone()) for _ in range(6)]
    # no actor step during the first 3 critic steps, then every d = 2
    assert [int(x["actor_updated"]) for x in logs] == [0, 0, 0, 1, 0, 1]
    assert learner.actor_updates == 2
    assert not _td_equal(before, loss.target_global_critic_params)
    for mode, moved in (("critic", True), ("actor", False)):
        other = make_learner("frl", CFG, net=NET, seed=0, target_update=mode, tau=0.5)
        t0 = other.loss.target_global_critic_params.detach().clone()
        other.update(batch.clone())                  # one critic step, no actor step (d = 2)
        assert (not _td_equal(t0, other.loss.target_global_critic_params)) == moved


def test_learning_tracks_are_complete_and_typed() -> None:
    """Every learning track states every option (one value per key, no null) and the tracks
    differ only where their YAML says so; a wrong type or an unknown key is refused by name."""
    from hydra import compose

    from uavmec.sweeps.runs import compose_context
    from uavmec.training.config import LEARNING_KEYS, options_of, yaml_values

    paper, cpu, prior = (yaml_values("learning", n) for n in ("paper", "cpu", "cpu_prior"))
    for track in (paper, cpu, prior):
        assert set(track) - {"name"} == set(LEARNING_KEYS)
        assert None not in track.values()
    assert {k for k in cpu if cpu[k] != paper[k]} - {"name"} == {
        "uav_reward", "gamma", "n_step", "reward_centering", "critic_layernorm",
        "target_update", "critic_warmup", "score_head", "move_head", "critic_arch",
        "prefill_greedy", "prefill_random", "use_local_critics", "federation_init"}
    assert {k: prior[k] for k in prior if prior[k] != cpu[k] and k != "name"} == {
        "prior": "greedy", "learn": ["score"], "score_centring": True, "actor_lr": 1e-3,
        "score_head": "cell", "critic_arch": "device_select"}
    with compose_context():
        quick = compose("train", overrides=["profile=quick"])
        assert quick.learning.name == "cpu" and "learning" not in quick.profile
        assert compose("train", overrides=["profile=smoke"]).learning.name == "paper"
        assert compose("train", overrides=["profile=quick", "learning=paper"]).learning.gamma \
            == paper["gamma"]
        with pytest.raises(Exception, match="n_step"):
            compose("train", overrides=["learning.n_step=abc"])
        with pytest.raises(Exception, match="nstep"):
            compose("train", overrides=["learning.nstep=3"])
    # the merged options: FRL's structure keys only for FRL; a key in both groups is refused
    merged = options_of({"name": "maddpg", "critic_lr": 1e-3}, cpu)
    assert "use_local_critics" not in merged and merged["n_step"] == 5
    assert options_of({"name": "frl"}, cpu)["use_local_critics"] is False
    with pytest.raises(ValueError, match="gamma"):
        options_of({"name": "frl", "gamma": 0.9}, cpu)


def test_profile_has_no_learning_options() -> None:
    base = {"name": "x", "net": {}, "num_envs": 1, "steps_per_iter": 1, "iterations": 1,
            "warmup_iters": 0, "updates_per_iter": 1, "batch_size": 1, "buffer_size": 1,
            "tau": 0.1, "noise": {"sigma_init": 0.1, "sigma_end": 0.0}, "eval_every": 1,
            "eval_episodes": 1, "checkpoint_every": 1}
    assert math.isfinite(Profile.from_dict(base).tau)
    with pytest.raises(Exception, match="profile.learning"):
        Profile.from_dict({**base, "learning": {"n_step": 3}})


# ------------------------------------------------------------------ critic move features
def test_move_features_follow_the_geometry_by_hand() -> None:
    """One UAV at (100, 100) moving +x by a full step D = 2 m; a device at (150, 100)."""
    from uavmec.models.move_features import global_move_features, local_move_features

    cfg = EnvConfig(num_uavs=1, num_devices=1, hop2_subcarriers=1, noma_users=1)
    env = uavmec.make_env(num_uavs=1, num_devices=1, hop2_subcarriers=1, noma_users=1,
                          layout={"devices": [[150.0, 100.0]], "uavs": [[100.0, 100.0]]})
    td = env.reset()
    action = torch.zeros(cfg.uav_action_dim)
    action[0] = 3.0                     # longer than 1: rescaled to one step D
    joint = torch.cat([action, torch.zeros(cfg.bs_action_dim)])
    g = global_move_features(cfg, td["state"], joint)
    # distance after the move: 48 m = 0.24 area units; soft coverage σ((60 − 48)/4)
    assert float(g[0]) == pytest.approx(48.0 / 200.0, abs=1e-6)
    assert float(g[1]) == pytest.approx(torch.sigmoid(torch.tensor(3.0)).item(), abs=1e-6)
    loc = local_move_features(cfg, td["uav", "observation"][0], action)
    assert float(loc[0]) == pytest.approx(48.0 / 200.0, abs=1e-6)
    # the gradient of the distance w.r.t. the move points away from the device
    a = torch.tensor([0.5, 0.0], requires_grad=True)
    full = torch.cat([a, action[2:], torch.zeros(cfg.bs_action_dim)])
    global_move_features(cfg, td["state"], full)[0].backward()
    assert a.grad[0] < 0 and abs(float(a.grad[1])) < 1e-6


@pytest.mark.parametrize("algo", ["frl", "maddpg"])
def test_move_feature_critics_train_and_pass_gradient_to_moves(algo: str) -> None:
    learner = make_learner(algo, CFG, net=NET, seed=0, critic_move_features=True, policy_delay=1)
    batch = fake_batch(CFG, 8, generator=torch.Generator().manual_seed(0))
    logs = [learner.update(batch.clone()) for _ in range(2)]
    assert all(math.isfinite(v) for log in logs for v in log.values())
    loss = learner.loss
    loss.zero_grad(set_to_none=True)
    loss.actor_loss(batch)["loss_actor"].backward()
    grads = [p.grad for p in loss.uav_actor_params.values(True, True) if p.grad is not None]
    assert grads and any(bool(g.abs().sum() > 0) for g in grads)


def test_afterstate_matches_the_next_observation_and_state() -> None:
    """Without collisions or clipping, the afterstate's geometry is the next slot's."""
    from uavmec.models.move_features import global_afterstate, local_afterstate, state_positions

    cfg = EnvConfig(num_uavs=2, num_devices=3, hop2_subcarriers=2)
    env = uavmec.make_env(num_uavs=2, num_devices=3, hop2_subcarriers=2,
                          layout={"devices": [[50.0, 50.0], [120.0, 60.0], [150.0, 150.0]],
                                  "uavs": [[60.0, 70.0], [140.0, 120.0]]})
    td = env.reset()
    action = torch.zeros(2, cfg.uav_action_dim)
    action[0, :2] = torch.tensor([0.6, -0.8])
    action[1, :2] = torch.tensor([-1.0, 0.3])
    td["uav", "action"] = action
    td["bs", "action"] = torch.zeros(1, cfg.bs_action_dim)
    nxt = env.step(td)["next"]
    joint = torch.cat([action.flatten(), td["bs", "action"].flatten()])
    after, joint0 = global_afterstate(cfg, td["state"], joint)
    _, uav_after = state_positions(cfg, after)
    _, uav_next = state_positions(cfg, nxt["state"])
    torch.testing.assert_close(uav_after, uav_next, atol=1e-6, rtol=0)
    assert float(joint0[:2].abs().sum()) == 0 and torch.equal(joint0[2:9], joint[2:9])
    obs_after, a0 = local_afterstate(cfg, td["uav", "observation"], action)
    obs_next = nxt["uav", "observation"]
    k = cfg.num_devices
    for lo, hi in ((k, 2 * k), (2 * k, 4 * k), (8 * k, 8 * k + 4)):   # rates, offsets, pos, vel
        torch.testing.assert_close(obs_after[..., lo:hi], obs_next[..., lo:hi], atol=1e-5, rtol=0)
    assert torch.equal(obs_after[..., 7 * k:8 * k].round(), obs_next[..., 7 * k:8 * k])
    assert float(a0[..., :2].abs().sum()) == 0


# ------------------------------------------------------------------ device-decomposed critics
def _permute_devices_state(cfg: EnvConfig, state: torch.Tensor, perm: torch.Tensor) -> torch.Tensor:
    """The global state with devices reordered by ``perm`` (every per-device block)."""
    k, m = cfg.num_devices, cfg.num_uavs
    blocks = [state[..., :k][..., perm], state[..., k:2 * k][..., perm],
              state[..., 2 * k:4 * k].unflatten(-1, (k, 2))[..., perm, :].flatten(-2),
              state[..., 4 * k:8 * k].unflatten(-1, (4, k))[..., perm].flatten(-2),
              state[..., 8 * k:9 * k][..., perm],
              state[..., 9 * k:9 * k + m * k].unflatten(-1, (m, k))[..., perm].flatten(-2),
              state[..., 9 * k + m * k:]]
    return torch.cat(blocks, -1)


@pytest.mark.parametrize("select", [False, True])
@pytest.mark.parametrize("weighting", ["mean", "voronoi"])
def test_device_critic_is_invariant_to_the_device_order(weighting: str, select: bool) -> None:
    from uavmec.models.device_critic import DeviceCritic

    cfg = EnvConfig(num_uavs=3, num_devices=5, hop2_subcarriers=2)
    env = uavmec.make_env(batch_size=(4,), seed=1, num_uavs=3, num_devices=5, hop2_subcarriers=2)
    with torch.no_grad():
        td = env.rollout(7, make_heuristic("random", cfg, seed=2))[:, -1]
    critic = DeviceCritic(cfg, n_agents=3, hidden=(16, 16), activation=torch.nn.ReLU,
                          weighting=weighting, select=select)
    state = td["state"].unsqueeze(-2).expand(4, 3, -1)
    joint = torch.cat([td["uav", "action"].flatten(-2), td["bs", "action"].flatten(-2)], -1)
    joint = joint.unsqueeze(-2).expand(4, 3, -1)
    perm = torch.tensor([2, 4, 0, 1, 3])
    k, a_u = cfg.num_devices, cfg.uav_action_dim
    uav = joint[..., :3 * a_u].unflatten(-1, (3, a_u)).clone()
    uav[..., 2:2 + k] = uav[..., 2:2 + k][..., perm]
    joint_p = torch.cat([uav.flatten(-2), joint[..., 3 * a_u:]], -1)
    q = critic(state, joint)
    q_p = critic(_permute_devices_state(cfg, state, perm), joint_p)
    assert q.shape == (4, 3, 1)
    torch.testing.assert_close(q_p, q, atol=1e-5, rtol=1e-5)
    # and it depends on the moves (through the positions after the move)
    moved = uav.clone()
    moved[..., :2] = 1.0
    joint_m = torch.cat([moved.flatten(-2), joint[..., 3 * a_u:]], -1)
    assert not torch.allclose(critic(_permute_devices_state(cfg, state, perm), joint_m), q_p)


def test_soft_selection_by_hand() -> None:
    """Two UAVs, two devices. Device 0: both in range, equal scores -> each UAV takes it with
    probability ½; device 1: only UAV 1 in range -> UAV 1, whatever the scores."""
    from uavmec.models.device_critic import SELECT_TEMPERATURE, soft_selection
    score = torch.tensor([[0.5, 1.0], [0.5, -1.0]])          # [M=2, K=2]
    cov = torch.tensor([[1.0, 0.0], [1.0, 1.0]])
    dist = torch.tensor([[0.1, 0.5], [0.3, 0.2]])
    stage0 = torch.tensor([1.0, 1.0])
    out = soft_selection(score, cov, dist, stage0)           # [K, 3]
    # device 0: p = (½, ½); UAV 0 is its nearest; loads: UAV 0 takes ½ device, UAV 1 takes 1½
    torch.testing.assert_close(out[0], torch.tensor([0.2, 0.5, 0.5 * 0.5 + 0.5 * 1.5]))
    torch.testing.assert_close(out[1], torch.tensor([0.2, 1.0, 1.5]), atol=1e-4, rtol=0)
    # a score gap of one temperature on device 0 tilts it by the logistic of 1
    score2 = score.clone()
    score2[0, 0] += SELECT_TEMPERATURE
    p0 = torch.sigmoid(torch.tensor(1.0))
    torch.testing.assert_close(soft_selection(score2, cov, dist, stage0)[0, 1], p0)


@pytest.mark.parametrize("arch", ["device", "device_select"])
@pytest.mark.parametrize("algo", ["frl", "maddpg"])
def test_device_critics_train_and_pass_gradient_to_every_actor(algo: str, arch: str) -> None:
    learner = make_learner(algo, CFG, net=NET, seed=0, critic_arch=arch, policy_delay=1)
    batch = fake_batch(CFG, 8, generator=torch.Generator().manual_seed(0))
    logs = [learner.update(batch.clone()) for _ in range(2)]
    assert all(math.isfinite(v) for log in logs for v in log.values())
    loss = learner.loss
    loss.zero_grad(set_to_none=True)
    loss.actor_loss(batch)["loss_actor"].backward()
    for params in (loss.uav_actor_params, loss.bs_actor_params):
        grads = [p.grad for p in params.values(True, True) if p.grad is not None]
        assert grads and any(bool(g.abs().sum() > 0) for g in grads)


def test_algo_uav_reward_picks_the_training_reward() -> None:
    from uavmec.training.loop import training_env_config

    base = EnvConfig()
    assert training_env_config(base, {"name": "frl"}) is base
    assert training_env_config(base, {"uav_reward": "team"}).uav_reward == "team"
    with pytest.raises(ValueError, match="uav_reward"):
        training_env_config(base, {"uav_reward": "selfish"})


# ------------------------------------------------------------------ move_head=cell
def test_own_cell_from_the_observation_is_the_voronoi_cell() -> None:
    from uavmec.models.actors import own_cell
    from uavmec.physics import nearest_uav
    cfg = EnvConfig()
    env = uavmec.make_env(batch_size=(5,), seed=11)
    td = env.reset()
    obs = td["uav", "observation"]
    cell = own_cell(obs, uav_device_features(obs, cfg.num_devices), cfg.num_devices, cfg.num_uavs)
    near = nearest_uav(td["info", "uav_pos"], td["info", "dev_pos"])
    assert torch.equal(cell, near.unsqueeze(-2) == torch.arange(cfg.num_uavs).unsqueeze(-1))


def test_cell_move_head_steps_toward_a_device_of_its_own_cell() -> None:
    """Whatever the logits, the attended point is a convex mix of own-cell devices: with one
    device per cell the head's move direction points at that device (before the trunk's part)."""
    from uavmec.models.actors import SharedScoreUavNet
    cfg = EnvConfig(num_uavs=2, num_devices=2, hop2_subcarriers=2, noma_users=1,
                    layout={"devices": [[20.0, 20.0], [180.0, 180.0]],
                            "uavs": [[60.0, 40.0], [150.0, 120.0]]})
    env = uavmec.make_env(seed=0, **cfg.to_dict())
    obs = env.reset()["uav", "observation"]
    net = SharedScoreUavNet(cfg, hidden=(8,), activation=torch.nn.Tanh, cell_move=True)
    with torch.no_grad():
        for p in net.trunk.parameters():
            p.zero_()   # isolate the attended part of the move
        move = net(obs)[..., :2]
    want = torch.tensor([[20.0 - 60.0, 20.0 - 40.0], [180.0 - 150.0, 180.0 - 120.0]])
    cos = torch.nn.functional.cosine_similarity(move, want, dim=-1)
    torch.testing.assert_close(cos, torch.ones(2), atol=1e-5, rtol=0)
    with pytest.raises(ValueError, match="score_head=shared"):
        make_actors(cfg, net=NET, move_head="cell")


def test_cell_score_head_reads_own_cell_membership() -> None:
    """score_head=cell: with the head reduced to one weight on the in-cell feature, a UAV's
    score is higher exactly for the devices of its own Voronoi cell (SPEC §4 tie rule aside)."""
    from uavmec.models.actors import SharedScoreUavNet, own_cell
    from uavmec.physics import nearest_uav
    cfg = EnvConfig()
    env = uavmec.make_env(batch_size=(4,), seed=3)
    td = env.reset()
    obs = td["uav", "observation"]
    net = SharedScoreUavNet(cfg, hidden=(8,), activation=torch.nn.Identity, head_hidden=1,
                            cell_score=True)
    with torch.no_grad():
        net.head_in.weight.zero_()
        net.head_in.bias.zero_()
        net.head_in.weight[:, 8, 0] = 1.0      # the 9th device feature: in my cell
        net.head_out.weight.fill_(2.0)
        net.head_out.bias.fill_(-1.0)
        scores = net(obs)[..., 2:2 + cfg.num_devices]
    near = nearest_uav(td["info", "uav_pos"], td["info", "dev_pos"])
    mine = near.unsqueeze(-2) == torch.arange(cfg.num_uavs).unsqueeze(-1)
    assert torch.equal(own_cell(obs, uav_device_features(obs, cfg.num_devices),
                                cfg.num_devices, cfg.num_uavs), mine)
    torch.testing.assert_close(scores, torch.where(mine, 1.0, -1.0), rtol=0, atol=1e-6)

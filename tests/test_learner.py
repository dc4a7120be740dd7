"""The update step (uavmec.training.learner): schedule, soft updates, checkpoints, factory."""

from __future__ import annotations

import copy
import io

import pytest
import torch

from uavmec.env.config import EnvConfig
from uavmec.models import NetworkConfig
from uavmec.objectives import FRLLoss, MADDPGLoss, fake_batch
from uavmec.training.learner import ALGOS, Learner, make_learner

CFG = EnvConfig(num_uavs=3, num_devices=4, hop2_subcarriers=2)
NET = NetworkConfig(actor_hidden=(32, 32), local_critic_hidden=(32,), global_critic_hidden=(32,))


def _batch(seed: int = 0, n: int = 8):
    return fake_batch(CFG, n, generator=torch.Generator().manual_seed(seed))


def _max_abs(td) -> float:
    return max(float(v.abs().max()) for v in td.values(True, True))


def test_factory_defaults() -> None:
    frl = make_learner("frl", CFG, net=NET)
    assert isinstance(frl.loss, FRLLoss) and frl.policy_delay == 2
    assert frl.federation is not None and frl.federation.every == 10
    torch.testing.assert_close(frl.federation.omega.diagonal(), torch.full((3,), 0.5))
    assert frl.critic_optim.param_groups[0]["lr"] == 1e-3
    assert frl.actor_optim.param_groups[0]["lr"] == 1e-4
    mad = make_learner("maddpg", CFG, net="quick")
    assert isinstance(mad.loss, MADDPGLoss) and mad.policy_delay == 2 and mad.federation is None
    assert make_learner("frl", CFG, net=NET, federation_every=None).federation is None
    assert set(ALGOS) == {"frl", "maddpg"}


def test_unknown_algo_and_hyper_are_refused() -> None:
    with pytest.raises(ValueError, match="nonexistent") as err:
        make_learner("nonexistent", CFG, net=NET)
    assert "frl" in str(err.value) and "maddpg" in str(err.value)
    with pytest.raises(ValueError, match="federation_every"):
        make_learner("maddpg", CFG, net=NET, federation_every=5)
    with pytest.raises(ValueError, match="learning_rate"):
        make_learner("frl", CFG, net=NET, learning_rate=1.0)
    with pytest.raises(ValueError):
        make_learner("frl", CFG, net=NET, policy_delay=0)


def test_policy_delay_counts() -> None:
    learner = make_learner("frl", CFG, net=NET, seed=0)
    b = _batch()
    flags = [learner.update(b)["actor_updated"] for _ in range(4)]
    assert flags == [0.0, 1.0, 0.0, 1.0]
    assert learner.counters() == {"critic_updates": 4, "actor_updates": 2, "federation_rounds": 0}
    mad = make_learner("maddpg", CFG, net=NET, seed=0, policy_delay=1)
    for _ in range(4):
        mad.update(b)
    assert (mad.critic_updates, mad.actor_updates, mad.federation_rounds) == (4, 4, 0)


@pytest.mark.parametrize("track", ["paper", "cpu", "cpu_prior"])
def test_frl_and_maddpg_of_a_track_make_the_same_updates(track: str) -> None:
    """SPEC §10 (fair comparison): FRL and MADDPG of one learning track make the same number
    of critic and actor updates (the policy delay and the critic warm-up are learning
    options, shared by construction)."""
    from uavmec.training.config import options_of, yaml_values

    learning = yaml_values("learning", track)
    counts = {}
    for algo in ("frl", "maddpg"):
        hp = options_of(yaml_values("algo", algo), learning)
        learner = make_learner(algo, CFG, net=NET, seed=0, policy_delay=hp["policy_delay"],
                               critic_warmup=2)
        b = _batch()
        for _ in range(7):
            learner.update(b)
        counts[algo] = (learner.critic_updates, learner.actor_updates)
    assert counts["frl"] == counts["maddpg"] and counts["frl"][1] > 0


def test_federation_rounds_every_ef_actor_updates() -> None:
    learner = make_learner("frl", CFG, net=NET, seed=0, policy_delay=2, federation_every=2)
    b = _batch()
    federated = [learner.update(b)["federated"] for _ in range(8)]
    # actor updates after critic updates 2, 4, 6, 8; rounds after actor updates 2 and 4
    assert federated == [0, 0, 0, 1, 0, 0, 0, 1]
    assert learner.counters() == {"critic_updates": 8, "actor_updates": 4, "federation_rounds": 2}


def test_soft_update_moves_targets_by_tau() -> None:
    tau = 0.25
    learner = make_learner("frl", CFG, net=NET, seed=0, tau=tau, policy_delay=2,
                           federation_every=None)
    loss = learner.loss
    key = ("module", "body", "layers", "0", "weight")
    b = _batch()

    def snap():
        return {name: (getattr(loss, f"{name}_params").detach().clone(),
                       getattr(loss, f"target_{name}_params").detach().clone())
                for name in ("uav_actor", "bs_actor", *loss.critic_names)}

    before = snap()
    learner.update(b)                       # critic step only: no target moves
    mid = snap()
    for name, (_, target) in before.items():
        assert _max_abs(mid[name][1] - target) == 0, name
    assert _max_abs(mid["global_critic"][0] - before["global_critic"][0]) > 0
    learner.update(b)                       # critic + actor step, then soft update
    after = snap()
    for name in before:
        online, target = after[name]
        expected = (1 - tau) * mid[name][1] + tau * online
        assert _max_abs(target - expected) < 1e-6, name
        assert _max_abs(target - mid[name][1]) > 0, name
    # one leaf by hand
    theta, theta_t = after["uav_actor"][0].get(key), after["uav_actor"][1].get(key)
    torch.testing.assert_close(theta_t, 0.75 * mid["uav_actor"][1].get(key) + 0.25 * theta)


def test_soft_update_after_load_and_dtype_change() -> None:
    """The updater lists the loss's leaves once (``ForeachSoftUpdate._pairs``); the list must
    still be the loss's tensors after ``load_state_dict`` and after ``loss.to(dtype)``."""
    tau = 0.5
    learner = make_learner("frl", CFG, net=NET, seed=0, tau=tau, federation_every=None)
    learner.target_updater.step()           # builds the cached lists
    other = make_learner("frl", CFG, net=NET, seed=1, tau=tau, federation_every=None)
    for _ in range(2):                      # online and target weights now differ
        other.update(_batch())
    learner.load_state_dict(other.state_dict())
    learner.loss.to(torch.float64)
    loss = learner.loss
    names = ("uav_actor", "bs_actor", *loss.critic_names)
    before = {n: getattr(loss, f"target_{n}_params").detach().clone() for n in names}
    learner.target_updater.step()
    for name in names:
        online = getattr(loss, f"{name}_params").detach()
        target = getattr(loss, f"target_{name}_params")
        assert all(v.dtype == torch.float64 for v in target.values(True, True)), name
        expected = (1 - tau) * before[name] + tau * online
        assert _max_abs(target - expected) < 1e-12, name
        assert _max_abs(target - before[name]) > 0, name


@pytest.mark.parametrize("algo", ALGOS)
def test_state_dict_round_trip(algo: str) -> None:
    hyper = {"policy_noise": 0.0, "federation_every": 2} if algo == "frl" else {}
    a = make_learner(algo, CFG, net=NET, seed=0, policy_delay=1, **hyper)
    b = _batch()
    for i in range(3):
        a.update(_batch(i))
    buf = io.BytesIO()
    torch.save(a.state_dict(), buf)
    buf.seek(0)
    fresh = make_learner(algo, CFG, net=NET, seed=123, policy_delay=1, **hyper)
    fresh.load_state_dict(torch.load(buf, weights_only=False))
    assert fresh.counters() == a.counters()
    obs = b.select(("uav", "observation"), ("bs", "observation"))
    for group in ("uav", "bs"):
        torch.testing.assert_close(fresh.policy(obs.clone())[group, "action"],
                                   a.policy(obs.clone())[group, "action"], rtol=0, atol=0)
    out_a, out_f = a.loss(b), fresh.loss(b)
    for k in out_a.keys():
        torch.testing.assert_close(out_f[k], out_a[k], rtol=0, atol=0)
    for t_a, t_f in zip(a.loss.state_dict().values(), fresh.loss.state_dict().values()):
        assert torch.equal(t_a, t_f)           # online and target copies
    # Optimizer state came back too: one more identical update keeps them identical.
    log_a, log_f = a.update(b), fresh.update(b)
    assert log_a == log_f
    for t_a, t_f in zip(a.loss.state_dict().values(), fresh.loss.state_dict().values()):
        assert torch.equal(t_a, t_f)


def test_grad_clipping_reports_norms_and_learner_from_loss() -> None:
    loss = FRLLoss.from_config(CFG, net=NET)
    learner = Learner(loss, policy_delay=1, max_grad_norm=1e-3)
    logs = learner.update(_batch())
    assert logs["grad_norm_critic"] > 0 and logs["grad_norm_actor"] > 0
    assert learner.policy is loss.policy
    assert logs["loss_critic"] == pytest.approx(logs["loss_global"] + logs["loss_local_uav"]
                                                + logs["loss_local_bs"], rel=1e-5)


def test_updates_change_only_what_they_should() -> None:
    learner = make_learner("maddpg", CFG, net=NET, seed=0, policy_delay=1)
    before = copy.deepcopy(learner.loss.state_dict())
    learner.update(_batch())
    after = learner.loss.state_dict()
    assert all(not torch.equal(before[k], after[k]) for k in before
               if not k.startswith("reward_mean"))   # d = 1: every network moves


def _old_layout(learner, state):
    """``state`` as written before ``weight_layout``: stacked weights and their Adam moments
    ``[n, out, in]``, no marker."""
    from uavmec.training.learner import stacked_linear_weights

    weights = stacked_linear_weights(learner.loss)
    old = {k: v for k, v in state.items() if k != "weight_layout"}
    old["loss"] = {k: v.transpose(-1, -2).contiguous() if k in weights else v
                   for k, v in state["loss"].items()}
    for name in ("critic_optim", "actor_optim"):
        optim = getattr(learner, name)
        params = [p for g in optim.param_groups for p in g["params"]]
        old[name] = {**state[name], "state": {
            i: {k: v.transpose(-1, -2).contiguous()
                if any(params[i] is w for w in weights.values()) and v.ndim == 3 else v
                for k, v in entry.items()}
            for i, entry in state[name]["state"].items()}}
    return old


def test_checkpoints_of_the_out_in_weight_layout_still_load() -> None:
    """A learner state written with ``[n, out, in]`` stacked weights (before ``weight_layout``)
    loads transposed: the same networks, targets and Adam moments, and the same next update."""
    learner = make_learner("frl", CFG, net=NET, seed=0)
    for _ in range(2):
        learner.update(_batch())
    state = copy.deepcopy(learner.state_dict())   # as written to disk (no shared moments)
    assert state["weight_layout"] == "input-major"
    old = _old_layout(learner, state)
    w = "uav_actor_params.module.body.layers.0.weight"
    assert old["loss"][w].shape == state["loss"][w].shape[:1] + state["loss"][w].shape[:0:-1]
    fresh = make_learner("frl", CFG, net=NET, seed=1)
    fresh.load_state_dict(old)
    for key, value in state["loss"].items():
        assert torch.equal(fresh.loss.state_dict()[key], value), key
    torch.manual_seed(5)                    # the same smoothing-noise draw in both
    logs_a = learner.update(_batch(3))
    torch.manual_seed(5)
    logs_b = fresh.update(_batch(3))
    assert logs_a == logs_b
    for (k, a), b in zip(learner.loss.state_dict().items(), fresh.loss.state_dict().values()):
        assert torch.equal(a, b), k
    # without the transposition the loaded networks would differ (the test can fail)
    wrong = make_learner("frl", CFG, net=NET, seed=1)
    with pytest.raises(RuntimeError):
        wrong.load_state_dict({**old, "weight_layout": "input-major"})


def test_checkpoints_of_multiagentmlp_networks_still_load() -> None:
    """A learner state written with torchrl's MultiAgentMLP names (``….params.<i>.…``, i the
    layer's index among the MLP's modules, activations included; weights ``[n, out, in]``)
    loads into StackedMLP."""
    from uavmec.training.learner import migrate_multiagent_keys

    learner = make_learner("frl", CFG, net=NET, seed=0, critic_layernorm=True)
    state = learner.state_dict()
    old = _old_layout(learner, state)
    new_keys = list(state["loss"])
    # write it as the old networks named it: layers 0, 1, 2, … -> the MLP's module indices
    import re
    old_loss = {}
    for key, value in old["loss"].items():
        m = re.match(r"^(.*)\.layers\.(\d+)\.(weight|bias)$", key)
        old_loss[f"{m.group(1)}.params.{3 * int(m.group(2))}.{m.group(3)}" if m else key] = value
    assert any(".params.3." in k for k in old_loss) and old_loss.keys() != set(new_keys)
    assert list(migrate_multiagent_keys(old_loss)) == new_keys
    fresh = make_learner("frl", CFG, net=NET, seed=1, critic_layernorm=True)
    fresh.load_state_dict({**old, "loss": old_loss})
    for a, b in zip(fresh.loss.state_dict().values(), state["loss"].values()):
        assert torch.equal(a, b)


def test_compile_update_must_be_a_bool() -> None:
    with pytest.raises(ValueError, match="compile_update"):
        make_learner("frl", CFG, net=NET, compile_update="yes")
    assert make_learner("maddpg", CFG, net=NET, seed=0).compile_update is False


@pytest.mark.slow
@pytest.mark.parametrize("algo", ALGOS)
def test_compiled_update_matches_eager(algo: str) -> None:
    """``compile_update=True`` against the eager learner from the same weights and seeds
    (so the smoothing noise is drawn alike), over 4 updates: every logged loss and the
    gradient of every parameter that the last optimizer steps left, to 1e-5; the weights
    to 1e-4 (Adam divides by √v, which turns a rounding difference in a near-zero
    gradient into up to ≈ lr·0.01 = 1e-5 per step)."""
    batch = fake_batch(CFG, 16, generator=torch.Generator().manual_seed(1))
    eager = make_learner(algo, CFG, net=NET, seed=0)
    compiled = make_learner(algo, CFG, net=NET, seed=0, compile_update=True)
    params = [(a, b) for a, b in zip(eager.loss.parameters(), compiled.loss.parameters())]
    for i in range(4):
        torch.manual_seed(10 + i)
        logs_eager = eager.update(batch)
        torch.manual_seed(10 + i)
        logs_compiled = compiled.update(batch)
        assert logs_eager.keys() == logs_compiled.keys()
        for key, value in logs_eager.items():
            assert logs_compiled[key] == pytest.approx(value, rel=1e-5, abs=1e-5), key
        grads = [(a.grad, b.grad) for a, b in params if a.grad is not None]
        assert grads and all(b is not None for _, b in grads)
        for a, b in grads:
            torch.testing.assert_close(b, a, rtol=1e-5, atol=1e-5)
    assert eager.actor_updates == compiled.actor_updates > 0
    ours, theirs = eager.loss.state_dict(), compiled.loss.state_dict()
    for key, value in ours.items():
        if value.dtype.is_floating_point:
            torch.testing.assert_close(theirs[key], value, rtol=0, atol=1e-4, msg=key)

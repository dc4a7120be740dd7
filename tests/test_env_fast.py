"""The fast modes of the env give the eager values (issue 8).

* ``compile_slot=True`` (the whole step ``torch.compile``d, pairwise rankings) against
  the default eager env on a 100-slot rollout with random actions, auto-reset included;
* the pairwise rankings against the sort-based ones on inputs full of ties;
* :meth:`TwoHopAoIEnv.step_tensors` (the lean path) against ``step``;
* ``make_env`` accepting ``compile_slot`` and refusing a non-bool, naming the key.

Speed is measured by ``experiments/bench_env.py`` (``make bench``), never here.
The compiled tests skip, with the reason, where ``torch.compile`` cannot build a
CPU kernel (no C compiler).
"""

from __future__ import annotations

import pytest
import torch

from uavmec import make_env
from uavmec.env import two_hop
from uavmec.env.config import ConfigError
from uavmec.physics import allocate_subcarriers, hop1_match


def random_actions(env, gen: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    c, bs = env.cfg, tuple(env.batch_size)
    ua = torch.rand((*bs, c.num_uavs, c.uav_action_dim), generator=gen) * 2.2 - 1.1
    ba = torch.rand((*bs, 1, c.bs_action_dim), generator=gen) * 2.2 - 1.1
    return ua, ba


def rollout_pair(env_a, env_b, steps: int, seed: int = 0):
    """Step both envs with the same actions via ``step_and_maybe_reset``; yield both outputs."""
    gen = torch.Generator().manual_seed(seed)
    td_a, td_b = env_a.reset(), env_b.reset()
    for _ in range(steps):
        ua, ba = random_actions(env_a, gen)
        for td in (td_a, td_b):
            td["uav", "action"], td["bs", "action"] = ua.clone(), ba.clone()
        out_a, td_a = env_a.step_and_maybe_reset(td_a)
        out_b, td_b = env_b.step_and_maybe_reset(td_b)
        yield out_a["next"], out_b["next"]


def assert_same_step(a, b, t: int, *, obs_atol: float) -> None:
    for key in (("info", "aoi_uav"), ("info", "aoi_bs"), ("info", "delivered"),
                ("info", "collisions"), ("info", "stage"), ("info", "owner"),
                ("info", "hop1_uav"), ("info", "hop2_alloc"), "done", "truncated",
                ("uav", "done"), ("bs", "truncated")):
        assert torch.equal(a[key], b[key]), f"{key} differs at step {t}"
    for key in (("uav", "reward"), ("bs", "reward")):
        assert torch.allclose(a[key], b[key], rtol=0.0, atol=1e-6), f"{key} differs at step {t}"
    for key in (("uav", "observation"), ("bs", "observation"), "state", ("info", "uav_pos")):
        assert torch.allclose(a[key], b[key], rtol=1e-5, atol=obs_atol), f"{key} at step {t}"


# ------------------------------------------------------------------ rankings
@pytest.mark.parametrize("seed", [0, 1])
def test_pairwise_rankings_equal_sorts(seed):
    gen = torch.Generator().manual_seed(seed)
    for _ in range(50):
        score = torch.randint(-1, 2, (32, 5, 15), generator=gen).float()  # many ties
        eligible = torch.rand(32, 5, 15, generator=gen) < 0.4
        for f in (1, 4, 15):
            assert torch.equal(hop1_match(score, eligible, num_subcarriers=f),
                               hop1_match(score, eligible, num_subcarriers=f, ranking="pairwise"))
        bs_score = torch.randint(-1, 2, (32, 5, 3), generator=gen).float()
        holders = torch.rand(32, 5, generator=gen) < 0.6
        for users in (1, 2, 5):
            assert torch.equal(
                allocate_subcarriers(bs_score, holders, noma_users=users),
                allocate_subcarriers(bs_score, holders, noma_users=users, ranking="pairwise"))


def test_unknown_ranking_is_refused():
    with pytest.raises(ValueError, match="ranking"):
        hop1_match(torch.zeros(2, 3), torch.ones(2, 3, dtype=torch.bool), num_subcarriers=1,
                   ranking="quick")


# ------------------------------------------------------------------ make_env
def test_make_env_accepts_compile_slot():
    env = make_env(batch_size=(2,), seed=0, compile_slot=True)
    assert env._compiled and env.fast_slot == "kernel"  # the CPU's; the first step builds it
    assert make_env(seed=0, compile_slot="inductor").fast_slot == "inductor"
    assert not make_env(seed=0)._compiled and make_env(seed=0).fast_slot is None


@pytest.mark.parametrize("bad", ["yes", 1, None, "Kernel"])
def test_make_env_refuses_bad_compile_slot(bad):
    with pytest.raises(ConfigError, match="compile_slot"):
        make_env(seed=0, compile_slot=bad)


def test_kernel_is_refused_off_the_cpu():
    with pytest.raises(ConfigError, match="compile_slot.*CPU only"):
        two_hop.fast_slot("kernel", torch.device("cuda"))
    assert two_hop.fast_slot(True, torch.device("cuda")) == "inductor"


# ------------------------------------------------------------------ lean path
def test_step_tensors_equals_step():
    env_a, env_b = make_env(batch_size=(3,), seed=5), make_env(batch_size=(3,), seed=5)
    env_a.reset(), env_b.reset()
    gen = torch.Generator().manual_seed(1)
    for t in range(30):
        ua, ba = random_actions(env_a, gen)
        td = env_a.full_action_spec.zero()
        td["uav", "action"], td["bs", "action"] = ua, ba
        want = env_a.step(td)["next"]
        got = env_b.step_tensors(ua, ba)
        assert torch.equal(got.pop("truncated"), want["truncated"])
        for key, value in got.items():
            assert torch.equal(value, want[tuple(key.split("."))]), f"{key} at step {t}"


# ------------------------------------------------------------------ compiled
OTHER_SCENARIO = {"uav_compute": False, "noma_users": 1, "num_devices": 9,
                  "hop1_subcarriers": 2, "hop2_subcarriers": 4, "uav_reward": "team",
                  "shaping": "coverage"}
"""Far from the default: relay-only, OFDMA, K = 9, F = 2, L = 4, team reward, shaping."""


@pytest.mark.parametrize("slot", ["kernel", "batch-first", "batch-last"])
def test_compile_slot_matches_eager_100_slots(needs_compile, monkeypatch, slot, request):
    """Identical AoI, flags and rewards over 100+ slots (an auto-reset included), with
    each fast slot: the C++ kernel, or the compiled graph (4 envs take the batch-first
    one unless the threshold is 1). The fast env runs on its own state: float32
    roundings that differ from eager's would compound here."""
    if slot == "kernel":
        request.getfixturevalue("needs_kernel")
    monkeypatch.setattr(two_hop, "BATCH_LAST_MIN_ENVS", 1 if slot == "batch-last" else 64)
    eager = make_env(batch_size=(4,), seed=11)
    fast = make_env(batch_size=(4,), seed=11,
                    compile_slot="kernel" if slot == "kernel" else "inductor")
    assert fast.batch_last is (slot == "batch-last")
    for t, (a, b) in enumerate(rollout_pair(eager, fast, 105)):
        assert_same_step(a, b, t, obs_atol=1e-5)


def test_compile_slot_matches_eager_other_scenario_without_recompiling(needs_compile,
                                                                       monkeypatch):
    """A scenario far from the default (relay-only, OFDMA, K = 9, F = 2, L = 4, team
    reward, shaping), batch (3,): the batch-last fast slot gives the eager values over
    105 slots and compiles once (its inputs are laid out batch-last before every call,
    so the auto-reset's new state does not change the strides it sees)."""
    from torch._dynamo.utils import counters

    cfg = OTHER_SCENARIO
    monkeypatch.setattr(two_hop, "BATCH_LAST_MIN_ENVS", 1)
    eager = make_env(batch_size=(3,), seed=5, **cfg)
    fast = make_env(batch_size=(3,), seed=5, compile_slot="inductor", **cfg)
    assert fast.batch_last
    graphs = None
    for t, (a, b) in enumerate(rollout_pair(eager, fast, 105, seed=2)):
        assert_same_step(a, b, t, obs_atol=1e-5)
        if t == 0:
            graphs = counters["stats"]["unique_graphs"]
    assert counters["stats"]["unique_graphs"] == graphs, "the fast slot recompiled"


def test_kernel_matches_eager_other_scenario(needs_kernel):
    """The C++ kernel on the scenario above and batch (3,), on its own state over 105
    slots with an auto-reset: the eager env's AoI, flags and rewards."""
    cfg = OTHER_SCENARIO
    eager = make_env(batch_size=(3,), seed=5, **cfg)
    fast = make_env(batch_size=(3,), seed=5, compile_slot=True, **cfg)
    assert fast.fast_slot == "kernel"
    for t, (a, b) in enumerate(rollout_pair(eager, fast, 105, seed=2)):
        assert_same_step(a, b, t, obs_atol=1e-5)

"""The counter-based action sampler (uavmec.env.action_sampler) and ``env.rand_action``.

Independent numbers: SplitMix64's published outputs for seed 1234567 (Vigna's
splitmix64.c; Rosetta Code "Pseudo-random numbers/Splitmix64"), and a pure-Python
transcription of the stream; the distribution against U[−1, 1).
"""

from __future__ import annotations

import pytest
import torch
from scipy import stats

from uavmec import make_env
from uavmec.env import action_sampler as sampler
from uavmec.env.cpu_kernel import missing_toolchain

needs_kernel = pytest.mark.skipif(missing_toolchain() is not None,
                                  reason=f"C++ sampler not buildable: {missing_toolchain()}")

PUBLISHED_1234567 = [6457827717110365317, 3203168211198807973, 9817491932198370423,
                     4593380528125082431, 16408922859458223821]


def python_stream(seed: int, offset: int, n: int, low: float, high: float) -> list[float]:
    """Numbers offset … offset + n − 1, in float64 arithmetic (exact: 24-bit u, span 2)."""
    out = []
    for j in range(offset, offset + n):
        z = sampler.mix64((seed & sampler.MASK64) + (j + 1) * sampler.GAMMA)
        out.append(low + (high - low) * ((z >> 40) * 2.0**-24))
    return out


def test_mix64_is_splitmix64_published_vector():
    seed = 1234567
    got = [sampler.mix64(seed + (j + 1) * sampler.GAMMA) for j in range(5)]
    assert got == PUBLISHED_1234567


@pytest.mark.parametrize("seed", [0, 1234567, -5, 2**63 - 1, sampler.stream_seed(3)])
@pytest.mark.parametrize("offset", [0, 17, 2**40 + 3])
def test_torch_transcription_matches_python(seed, offset):
    got = sampler.uniform_torch((4, 9), seed=seed, offset=offset)
    want = torch.tensor(python_stream(seed, offset, 36, -1.0, 1.0)).reshape(4, 9)
    assert got.dtype == torch.float32
    assert torch.equal(got, want)


@needs_kernel
@pytest.mark.parametrize("shape", [(1,), (3, 5, 22), (70_001,)])
@pytest.mark.parametrize("seed", [0, -123456789, sampler.stream_seed(11)])
def test_kernel_matches_torch_transcription(shape, seed):
    for low, high in ((-1.0, 1.0), (0.0, 1.0), (-0.3, 2.7)):
        got = sampler.uniform(shape, seed=seed, offset=5, low=low, high=high)
        want = sampler.uniform_torch(shape, seed=seed, offset=5, low=low, high=high)
        assert torch.equal(got, want), (shape, low, high)


@needs_kernel
def test_kernel_threads_and_offsets_compose():
    """A number depends on its index only: two threads = one, and a split draw = one draw."""
    n, seed = 300_000, sampler.stream_seed(0)
    threads = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        one = sampler.uniform((n,), seed=seed, offset=0)
        torch.set_num_threads(2)
        two = sampler.uniform((n,), seed=seed, offset=0)
    finally:
        torch.set_num_threads(threads)
    assert torch.equal(one, two)
    split = torch.cat([sampler.uniform((1000,), seed=seed, offset=0),
                       sampler.uniform((n - 1000,), seed=seed, offset=1000)])
    assert torch.equal(one, split)


def test_distribution_is_uniform_on_minus_one_one():
    x = sampler.uniform((1_000_000,), seed=sampler.stream_seed(0), offset=0).double()
    assert x.min() >= -1.0 and x.max() < 1.0
    n = x.numel()
    assert abs(x.mean().item()) < 5 * (1 / 3 / n) ** 0.5  # 5 sigma
    assert abs(x.var().item() - 1 / 3) < 5 * (4 / 45 / n) ** 0.5
    assert stats.kstest(x.numpy(), stats.uniform(loc=-1, scale=2).cdf).pvalue > 1e-3
    counts = torch.histc(x, bins=64, min=-1.0, max=1.0)
    assert stats.chisquare(counts.numpy()).pvalue > 1e-3
    lag1 = torch.corrcoef(torch.stack([x[:-1], x[1:]]))[0, 1].item()
    assert abs(lag1) < 5 / n**0.5


def test_rejects_negative_offset():
    with pytest.raises(ValueError, match="offset"):
        sampler.uniform((3,), seed=0, offset=-1)


@pytest.mark.parametrize("compile_slot", [False, True])
def test_env_rand_action_in_spec_and_reproducible(compile_slot):
    env = make_env(batch_size=(4,), seed=3, compile_slot=compile_slot)
    td = env.reset()
    a1 = env.rand_action(td.clone())
    a2 = env.rand_action(td.clone())
    spec = env.full_action_spec
    for a in (a1, a2):
        assert spec.is_in(a.select(*spec.keys(True, True)))
        assert a["uav", "action"].shape == (4, env.cfg.num_uavs, env.cfg.uav_action_dim)
        assert a["bs", "action"].shape == (4, 1, env.cfg.bs_action_dim)
        assert a["uav", "action"].dtype == torch.float32
    assert not torch.equal(a1["uav", "action"], a2["uav", "action"])  # the stream moves on
    # the UAV block, then the BS block, of the env's stream
    n_u = a1["uav", "action"].numel()
    want = sampler.uniform_torch((n_u,), seed=sampler.stream_seed(3), offset=0)
    assert torch.equal(a1["uav", "action"].flatten(), want)
    want_b = sampler.uniform_torch((a1["bs", "action"].numel(),),
                                   seed=sampler.stream_seed(3), offset=n_u)
    assert torch.equal(a1["bs", "action"].flatten(), want_b)
    env.set_seed(3)
    again = env.rand_action()
    assert torch.equal(again["uav", "action"], a1["uav", "action"])
    assert torch.equal(again["bs", "action"], a1["bs", "action"])


def test_env_rand_action_does_not_touch_slot_randomness():
    """Drawing actions leaves the env's own generator (fading, tasks) where it was."""
    a, b = make_env(batch_size=(2,), seed=5), make_env(batch_size=(2,), seed=5)
    ta, tb = a.reset(), b.reset()
    acts = a.rand_action(ta.clone())
    b.rand_action(tb.clone())
    b.rand_action(tb.clone())  # b has drawn more actions
    tb.update(acts.select(("uav", "action"), ("bs", "action")))
    oa, ob = a.step(acts), b.step(tb)
    assert torch.equal(oa["next", "state"], ob["next", "state"])


def test_env_rand_action_rejects_other_batch():
    env = make_env(batch_size=(3,), seed=0)
    td = env.reset()[:2]
    with pytest.raises(RuntimeError, match="batch size"):
        env.rand_action(td)


def test_cpu_without_the_kernel_gives_the_same_numbers(monkeypatch):
    want = sampler.uniform((5, 22), seed=sampler.stream_seed(2), offset=9)
    monkeypatch.setattr(sampler, "_kernel", lambda: None)  # as on a CPU where the build failed
    assert torch.equal(sampler.uniform((5, 22), seed=sampler.stream_seed(2), offset=9), want)


# ---------------------------------------------------------------- the env's rng option
@pytest.mark.parametrize("overrides", [{}, {"uav_compute": False, "noma_users": 1,
                                            "num_devices": 9, "hop1_subcarriers": 2,
                                            "hop2_subcarriers": 4}])
def test_splitmix64_env_kernel_equals_eager(overrides):
    """The fast mode and eager draw the same stream, so they step the same episodes: the
    same AoI, and the state and rewards within the kernel tests' 1e-5 (an auto-reset at
    slot 100 included)."""
    runs = [make_env(batch_size=(3,), seed=4, rng="splitmix64", compile_slot=fast, **overrides)
            .rollout(110, break_when_any_done=False) for fast in (False, True)]
    for key in (("next", "info", "aoi_bs"), ("next", "info", "aoi_uav")):
        assert torch.equal(runs[0][key], runs[1][key]), key
    for key in (("next", "state"), ("next", "uav", "reward"), ("next", "bs", "reward")):
        torch.testing.assert_close(runs[1][key], runs[0][key], rtol=1e-5, atol=1e-5, msg=str(key))


def test_splitmix64_env_seeds_and_state_draws():
    c = make_env(seed=0).cfg
    a = make_env(batch_size=(64,), seed=1, rng="splitmix64")
    s = a.reset()
    st = a.state
    assert (st.dev_xy >= 0).all() and (st.dev_xy <= c.area_m).all()
    d_lo, d_hi = c.task_data_kb
    assert (st.data_bits >= d_lo * 8192).all() and (st.data_bits <= d_hi * 8192).all()
    sep = torch.cdist(st.uav_xy, st.uav_xy) + torch.eye(c.num_uavs) * 1e9
    assert (sep >= c.min_separation_m).all()
    again = make_env(batch_size=(64,), seed=1, rng="splitmix64").reset()
    other = make_env(batch_size=(64,), seed=2, rng="splitmix64").reset()
    torch_rng = make_env(batch_size=(64,), seed=1).reset()
    assert torch.equal(s["state"], again["state"])
    assert not torch.equal(s["state"], other["state"])
    assert not torch.equal(s["state"], torch_rng["state"])


def test_splitmix64_env_runtime_state_resumes_exactly():
    env = make_env(batch_size=(2,), seed=6, rng="splitmix64", compile_slot=True)
    env.rollout(40, break_when_any_done=False)
    snap = env.runtime_state()
    acts = [env.rand_action() for _ in range(5)]
    ref = []
    for a in acts:
        td = a.clone()
        ref.append(env._step(td)["state"].clone())
    other = make_env(batch_size=(2,), seed=99, rng="splitmix64", compile_slot=True)
    other.reset()
    other.load_runtime_state(snap)
    for a, want in zip(acts, ref):
        assert torch.equal(other._step(a.clone())["state"], want)
    with pytest.raises(Exception, match="rng"):
        make_env(batch_size=(2,), seed=6).load_runtime_state(snap)


def test_rng_option_rejects_unknown_names():
    from uavmec.env import ConfigError

    with pytest.raises(ConfigError, match="rng"):
        make_env(rng="mt19937")


def test_env_and_action_streams_of_one_seed_differ():
    env_stream = sampler.CounterStream(7)  # the env's own (rng="splitmix64")
    action_stream = sampler.CounterStream(7, sampler.ACTIONS)
    a, b = env_stream.rand((1000,)), action_stream.rand((1000,))
    assert not torch.equal(a, b)
    assert abs(torch.corrcoef(torch.stack([a, b]))[0, 1].item()) < 0.2
    assert env_stream.drawn == 1000 and torch.equal(
        sampler.CounterStream(7).rand((1000,)), a)  # the same start for the same seed

"""Uniform random actions from a counter-based SplitMix64 stream: fast on any batch size.

torch's CPU generator (a Mersenne twister) fills a tensor one number at a time: at
B = 4096 the 130 uniform action numbers per env-step cost ≈ 2–4 ms per step on one core,
a third to a half of the fast mode's step (docs/performance.md). A random policy does not
need that generator. Here number ``j`` of a stream with seed ``s`` is

    z_j = mix64(s + (j + 1)·γ),   u_j = (z_j >> 40)·2⁻²⁴ ∈ [0, 1),   x_j = low + (high − low)·u_j

(SplitMix64: Steele, Lea & Flood, "Fast splittable pseudorandom number generators",
OOPSLA 2014; γ = 0x9E3779B97F4A7C15). A number depends on its index only, so the C++ loop
(``csrc/uniform_cpu.cpp``, built into the slot kernel's extension) splits a batch over
threads and vector lanes, and the torch transcription below (any device, or a CPU without
a compiler) gives the same numbers bit for bit: u_j has 24 bits, so ``low + span·u`` rounds
the same in both (exactly, for the actions' [−1, 1)). ``tests/test_action_sampler.py``
holds both to a pure-Python SplitMix64 and checks the distribution.

Used by :meth:`uavmec.env.two_hop.TwoHopAoIEnv.rand_action`, and, with
``make_env(rng="splitmix64")``, for all of the env's own draws (:class:`CounterStream`).
"""

from __future__ import annotations

import functools
import math

import torch
from torch import Tensor

GAMMA = 0x9E3779B97F4A7C15
MIX1 = 0xBF58476D1CE4E5B9
MIX2 = 0x94D049BB133111EB
MASK64 = (1 << 64) - 1


def mix64(z: int) -> int:
    """SplitMix64's output function on a Python int (mod 2⁶⁴)."""
    z &= MASK64
    z = ((z ^ (z >> 30)) * MIX1) & MASK64
    z = ((z ^ (z >> 27)) * MIX2) & MASK64
    return z ^ (z >> 31)


ACTIONS = 0x5DEECE66D
"""The domain of ``rand_action``'s stream."""
ENV = 0x2545F4914F6CDD1D
"""The domain of the env's own stream (``rng="splitmix64"``): another start than the actions'."""


def _signed(x: int) -> int:
    """A 64-bit pattern in [0, 2⁶⁴) as the signed int64 torch and the C++ loop take."""
    return x - (1 << 64) if x >= 1 << 63 else x


def stream_seed(seed: int, domain: int = ACTIONS) -> int:
    """The stream's start for an env seed in a domain (mixed, so that nearby seeds, and the
    actions' and the env's streams of one seed, start far apart), as a signed int64."""
    return _signed(mix64(int(seed) ^ domain))


def _shr(z: Tensor, k: int) -> Tensor:
    """Logical right shift of int64 (torch's ``>>`` is arithmetic)."""
    return (z >> k) & ((1 << (64 - k)) - 1)


def uniform_torch(shape: tuple[int, ...], *, seed: int, offset: int, low: float = -1.0,
                  high: float = 1.0, device: torch.device | str = "cpu") -> Tensor:
    """Numbers ``offset, offset + 1, …`` of stream ``seed`` as float32 of ``shape`` (torch ops;
    int64 products wrap mod 2⁶⁴ on every torch device)."""
    j = torch.arange(math.prod(shape), dtype=torch.int64, device=device) + (offset + 1)
    z = j * _signed(GAMMA) + _signed(seed & MASK64)
    z = (z ^ _shr(z, 30)) * _signed(MIX1)
    z = (z ^ _shr(z, 27)) * _signed(MIX2)
    z = z ^ _shr(z, 31)
    u = _shr(z, 40).to(torch.float32) * 2.0**-24
    return (u * (high - low) + low).reshape(shape)


@functools.cache
def _kernel():
    """The C++ sampler, or ``None`` where the extension cannot be built here (looked up once)."""
    from uavmec.env.cpu_kernel import load_kernel, missing_toolchain

    if missing_toolchain() is not None:
        return None
    try:
        return load_kernel()
    except Exception:  # a failed build: fall back to the torch ops (same numbers)
        return None


def uniform(shape: tuple[int, ...], *, seed: int, offset: int, low: float = -1.0,
            high: float = 1.0, device: torch.device | str = "cpu") -> Tensor:
    """Numbers ``offset …`` of stream ``seed`` in ``[low, high)``, float32 of ``shape``: the C++
    loop on the CPU (threads and lanes), the torch ops elsewhere; the same numbers."""
    if offset < 0:
        raise ValueError(f"offset must be >= 0, got {offset}")
    if device == "cpu" or torch.device(device).type == "cpu":
        kernel = _kernel()
        if kernel is not None:
            out = torch.empty(shape, dtype=torch.float32)
            kernel.uniform_(out, _signed(seed & MASK64), int(offset), float(low), float(high))
            return out
    return uniform_torch(shape, seed=seed, offset=offset, low=low, high=high, device=device)


class CounterStream:
    """One SplitMix64 stream used as a generator: each :meth:`rand` takes its next numbers.

    The env's ``rng="splitmix64"`` option (:class:`~uavmec.env.two_hop.TwoHopAoIEnv`) draws
    its positions, tasks and fading from one of these instead of a ``torch.Generator``: the
    same distributions (uniforms on a 2⁻²⁴ grid, as ``torch.rand``'s float32), ≈ 10× cheaper
    on the CPU and split over threads, and the same numbers on every device. Its state is
    ``(seed, numbers drawn)``.
    """

    def __init__(self, seed: int = 0, domain: int = ENV) -> None:
        self.domain = domain
        self.manual_seed(seed)

    def manual_seed(self, seed: int) -> "CounterStream":
        self.seed, self.drawn = stream_seed(int(seed), self.domain), 0
        return self

    def rand(self, shape: tuple[int, ...], *, device: torch.device | str = "cpu",
             low: float = 0.0, high: float = 1.0) -> Tensor:
        """The stream's next ``prod(shape)`` numbers as uniforms in [low, high), float32."""
        u = uniform(shape, seed=self.seed, offset=self.drawn, low=low, high=high, device=device)
        self.drawn += u.numel()
        return u

    def get_state(self) -> Tensor:
        """``[seed, drawn]`` as an int64 tensor (what a checkpoint stores)."""
        return torch.tensor([self.seed, self.drawn], dtype=torch.int64)

    def set_state(self, state: Tensor) -> None:
        if not (isinstance(state, Tensor) and state.dtype == torch.int64 and state.shape == (2,)):
            raise ValueError("a CounterStream state is an int64 tensor [seed, drawn]; got "
                             f"{getattr(state, 'dtype', type(state))} of shape "
                             f"{tuple(getattr(state, 'shape', ()))} (a torch.Generator's state?)")
        self.seed, self.drawn = int(state[0]), int(state[1])


__all__ = ["ACTIONS", "ENV", "GAMMA", "CounterStream", "mix64", "stream_seed", "uniform", "uniform_torch"]

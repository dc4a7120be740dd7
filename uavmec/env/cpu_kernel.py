"""The env's one fast path (``compile_slot=True``): the slot as one C++ loop over blocks of
16 (or 8) environments, on the CPU.

:class:`CpuKernelSlot` runs ``csrc/slot_cpu.cpp``, a transcription of
:meth:`TwoHopAoIEnv._transition` (slot, observations, state, rewards, the truncation
flag) that walks the batch in blocks of W environments, one per lane of a
vector (W = 16, a 512-bit vector, on a CPU with AVX-512F; else 8, 256-bit), so that each
instruction does its op for W environments. Lanes never mix: both widths give the same
numbers bit for bit. A block's state, actions and intermediates (≈ 7.5 kB per env) stay
in the L1/L2 caches and every output is written once, in the env's batch-first layout.
Measured in docs/performance.md ("The CPU kernel", "The kernel in lanes").

The eager slot (:meth:`TwoHopAoIEnv.simulate_slot`, :mod:`uavmec.physics`) is the
reference, the one a reader checks against SPEC; this is a second transcription of it,
``tests/test_env_cpu_kernel.py`` holds the two equal on every scenario family of the
sweeps, and a change to the model is made in both.

The C++ source is compiled on first use by :func:`torch.utils.cpp_extension.load`
(a C++ compiler and ninja are needed; the build is cached under
``TORCH_EXTENSIONS_DIR``, default ``~/.cache/torch_extensions``). It is built with
:data:`CFLAGS` (GCC; no multiply-add fusion, so float32 results round like the
tensor code's) and calls torch itself for the one op whose rounding depends on the CPU
(the UAV–BS distance's ``sqrt``, MKL's on an MKL build): every env's motion first, then
``at::sqrt_`` on the squared distances, then the rest of every env's slot.

Where it does not run, :func:`refusal` says why and :class:`CpuKernelSlot` raises
:class:`~uavmec.env.config.ConfigError` naming ``compile_slot``: off the CPU, above
:data:`MAX_UAVS` UAVs, and on a torch other than :data:`VERIFIED_TORCH` (the kernel mirrors
the roundings of ATen's CPU ops, which a torch release may change).
"""

from __future__ import annotations

import functools
import os
import shutil
import sys
from pathlib import Path
from types import ModuleType

import torch
from torch import Tensor

from uavmec.env.config import FINISH_TOL, KB_BITS, ConfigError, EnvConfig
from uavmec.env.observations import hop1_rate_ref, hop2_log_ref
from uavmec.env.state import EnvState

SOURCE = Path(__file__).with_name("csrc") / "slot_cpu.cpp"
SOURCES = (SOURCE, SOURCE.with_name("uniform_cpu.cpp"))
"""The extension's sources: the slot, and the counter-based uniform sampler of
:mod:`uavmec.env.action_sampler` (built into the same module)."""
STATE_FEATURE_DIMS: dict[str, int] = {
    "t": 0, "uav_xy": 2, "uav_vel": 2, "dev_xy": 2, "stage": 1, "remaining": 1,
    "entry_work": 1, "entry_slot": 1, "owner": 1, "data_bits": 1, "cycles": 1, "gen_slot": 1,
    "upload_gen": 1, "deliver_gen": 1, "hop2_gain": 2, "hop2_interference": 2}
"""Trailing (per-environment) dims of each :class:`EnvState` field, in the order the kernel
reads them."""
NEW_STATE_FIELDS = tuple(name for name in STATE_FEATURE_DIMS if name != "dev_xy")
"""The :class:`EnvState` fields the kernel returns, in its order (it reads all of them, in
:data:`STATE_FEATURE_DIMS` order; the devices do not move)."""
VERIFIED_TORCH = "2.13.0"
"""The torch release the kernel is verified on: equal to the eager slot, integers and flags
exactly, floats to float32 roundings (``tests/test_env_cpu_kernel.py``), and the reference
traces (``tests/test_env_reference.py``)."""
MAX_UAVS = 64
"""The most UAVs (``num_uavs``) the kernel's per-env bit masks hold."""


def refusal(cfg: EnvConfig, device: torch.device | str = "cpu") -> str | None:
    """Why the kernel cannot run ``cfg`` on ``device`` (the message of the
    :class:`ConfigError` naming ``compile_slot``), or ``None`` where it can."""
    device = torch.device(device)
    if device.type != "cpu":
        return (f"the C++ kernel runs on the CPU only, not on {device}; use compile_slot=false "
                "(the eager env runs on any device)")
    if cfg.num_uavs > MAX_UAVS:
        return (f"the C++ kernel covers at most {MAX_UAVS} UAVs, got num_uavs={cfg.num_uavs}; "
                "use compile_slot=false")
    version = torch.__version__.split("+")[0]
    if version != VERIFIED_TORCH:
        return (f"the C++ kernel mirrors ATen's CPU roundings and is verified against the "
                f"eager env on torch {VERIFIED_TORCH} only, this is torch {torch.__version__}; "
                f"install torch=={VERIFIED_TORCH} or use compile_slot=false")
    return None
INFO_KEYS = ("delivered", "collisions", "hop1_uav", "hop2_alloc", "hop2_power_w", "hop2_bits",
             "uav_backlog_cycles", "hop2_backlog_bits", "bs_backlog_cycles")
"""The slot's info entries, in the order of :meth:`TwoHopAoIEnv.simulate_slot`."""


CFLAGS = ("-O3", "-march=native", "-ffp-contract=off", "-mprefer-vector-width=512",
          "--param=vect-partial-vector-usage=2", "-fopenmp")
"""The kernel's compiler flags (GCC). No multiply-add contraction and no fast-math, so
float32 ops round as torch's do; full-width vectors with masked tails, so loops over
K = 15 or M·L = 15 run as one masked vector instead of a scalar remainder (-8 % per
step, measured once); OpenMP, so that ``at::parallel_for`` splits the environments over
torch's intra-op threads (without it the pragma is ignored and the loop runs on one).
``UAVMEC_KERNEL_CFLAGS`` appends flags (e.g. ``-g``, or the
``-DUAVMEC_STOP=i`` profiling hook of the source)."""


def _venv_bin() -> str:
    """The directory of this Python's scripts: where the venv's ``ninja`` (a dependency) is."""
    return os.path.dirname(sys.executable)


def missing_toolchain() -> str | None:
    """Why the kernel cannot be built here (no C++ compiler, no ninja on PATH or in the
    venv), or ``None`` when both are there."""
    compiler = os.environ.get("CXX", "c++")  # what torch.utils.cpp_extension calls
    if shutil.which(compiler) is None:
        return f"no C++ compiler ({compiler!r})"
    if shutil.which("ninja") is None and shutil.which("ninja", path=_venv_bin()) is None:
        return "no ninja"
    return None


@functools.cache
def load_kernel(lanes: int | None = None) -> ModuleType:
    """Build (first call in a machine's cache) and import the C++ slot.

    ``lanes`` (8 or 16) builds that block width instead of the machine's default (16 with
    AVX-512F, else 8), as a separate extension; the module's ``lanes`` attribute says
    which width it runs. For A/B measurements and the tests that hold the widths equal.
    """
    if lanes not in (None, 8, 16):
        raise ValueError(f"lanes must be 8 or 16, got {lanes!r}")
    from torch.utils import cpp_extension

    env_bin = _venv_bin()  # the venv's ninja, if none is on PATH
    if shutil.which("ninja") is None and shutil.which("ninja", path=env_bin) is not None:
        os.environ["PATH"] = env_bin + os.pathsep + os.environ.get("PATH", "")
    width = [] if lanes is None else [f"-DUAVMEC_LANES={lanes}"]
    return cpp_extension.load(
        name="uavmec_slot_cpu" if lanes is None else f"uavmec_slot_cpu_lanes{lanes}",
        sources=[str(x) for x in SOURCES],
        extra_cflags=[*CFLAGS, *width, *os.environ.get("UAVMEC_KERNEL_CFLAGS", "").split()],
        extra_ldflags=["-fopenmp"],
        verbose=os.environ.get("UAVMEC_KERNEL_VERBOSE") == "1")


OBS_CODES = {torch.float32: 0, torch.float16: 1, torch.bfloat16: 2}
"""The kernel's code for each observation dtype (it writes the observations in it)."""


def kernel_params(cfg: EnvConfig, bs_xy: tuple[float, float],
                  obs_dtype: torch.dtype = torch.float32) -> tuple[list[int], list[float]]:
    """The scenario as the kernel's integer and float parameter lists.

    ``obs_dtype`` (float32, float16 or bfloat16) is the dtype the kernel writes the UAV
    and BS observations and the state in: computed in float32 and rounded once, as the
    eager env rounds them.

    Every float is the double the tensor code hands to torch as a Python scalar
    (products of constants included, computed in Python's order), rounded to float32
    in the kernel as torch rounds a scalar operand of a float32 op.
    """
    c = cfg
    ints = [c.num_uavs, c.num_devices, c.hop2_subcarriers, c.hop1_subcarriers, c.noma_users,
            c.episode_slots, int(c.fading), int(c.uav_compute), int(c.uav_reward == "voronoi"),
            OBS_CODES[obs_dtype]]
    (d_lo, d_hi), (c_lo, c_hi) = c.task_data_kb, c.task_cycles
    lam, mu = c.offload_ratio, c.output_ratio
    floats = [c.max_step_m, c.area_m, c.min_separation_m, c.coverage_radius_m,
              c.uav_altitude_m**2, c.beta0, c.device_power_w, c.noise_w, c.hop1_bandwidth_hz,
              c.slot_s, bs_xy[0], bs_xy[1], (c.uav_altitude_m - c.bs_height_m) ** 2,
              c.uav_power_w, c.hop2_bandwidth_hz, c.uav_cpu_hz, c.bs_cpu_hz, FINISH_TOL,
              1.0 - lam, mu * lam, lam, d_lo * KB_BITS, (d_hi - d_lo) * KB_BITS, c_lo,
              c_hi - c_lo, c.obs_aoi_scale_slots, hop1_rate_ref(c), hop2_log_ref(c),
              0.5 * (c_lo + c_hi), 0.5 * (d_lo + d_hi) * KB_BITS, float(c.episode_slots),
              -(1.0 / c.reward_scale_slots), c.collision_penalty, 1e-12,
              1e-30]
    return ints, floats


class CpuKernelSlot:
    """One slot and its observation (:meth:`TwoHopAoIEnv._transition`) by the C++ kernel.

    Call with the batch-first state, actions and slot randomness (float32, on the CPU);
    returns the batch-first ``(state, info, flat)`` of ``_transition``, the same keys
    in the same order. Observations are computed in float32 and rounded once to
    ``obs_dtype`` (as the eager env does), by the kernel as it writes them.

    Raises :class:`ConfigError` naming ``compile_slot`` where the kernel does not run
    (:func:`refusal`: ``device`` not the CPU, too many UAVs, another torch).
    """

    def __init__(self, cfg: EnvConfig, *, bs_xy: tuple[float, float],
                 obs_dtype: torch.dtype, device: torch.device | str = "cpu") -> None:
        reason = refusal(cfg, device)
        if reason is not None:
            raise ConfigError("compile_slot", reason)
        self.cfg = cfg
        self.obs_dtype = obs_dtype
        self._ints, self._floats = kernel_params(cfg, bs_xy, obs_dtype)
        self._slot = None  # built or loaded on the first call, like a compiled graph

    def __call__(self, s: EnvState, uav_a: Tensor, bs_a: Tensor,
                 randomness: tuple[Tensor, Tensor]
                 ) -> tuple[EnvState, dict[str, Tensor], dict[str, Tensor]]:
        batch = tuple(s.t.shape)
        n = s.t.numel()

        def flat(x: Tensor, dims: int) -> Tensor:
            if x.dim() == dims + 1 and x.is_contiguous():  # [n, ...] already (a batch (n,))
                return x
            return x.reshape(n, *x.shape[x.dim() - dims:]).contiguous()

        fields = [flat(getattr(s, name), dims) for name, dims in STATE_FEATURE_DIMS.items()]
        fade_u, task_u = randomness
        if self._slot is None:
            self._slot = load_kernel().slot
        out = self._slot(fields, flat(uav_a, 2), flat(bs_a, 2), flat(fade_u, 2), flat(task_u, 2),
                         self._ints, self._floats)
        if batch != (n,):
            out = [x.reshape((*batch, *x.shape[1:])) for x in out]
        state = EnvState(**dict(zip(NEW_STATE_FIELDS, out[:15])), dev_xy=s.dev_xy)
        info = dict(zip(INFO_KEYS, out[15:24]))
        aoi_uav, aoi_bs, uav_obs, bs_obs, global_state, r_uav, r_bs, truncated = out[24:]
        result = {f"info.{key}": v for key, v in info.items()}
        result.update({"info.aoi_uav": aoi_uav, "info.aoi_bs": aoi_bs,
                       "info.uav_pos": state.uav_xy, "info.dev_pos": s.dev_xy,
                       "info.stage": state.stage, "info.owner": state.owner,
                       "uav.observation": uav_obs, "bs.observation": bs_obs,
                       "state": global_state, "uav.reward": r_uav, "bs.reward": r_bs,
                       "truncated": truncated})
        return state, info, result


__all__ = ["CFLAGS", "CpuKernelSlot", "INFO_KEYS", "MAX_UAVS", "NEW_STATE_FIELDS", "OBS_CODES",
           "SOURCES", "STATE_FEATURE_DIMS", "VERIFIED_TORCH", "kernel_params", "load_kernel",
           "missing_toolchain", "refusal"]

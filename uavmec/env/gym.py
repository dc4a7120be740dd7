"""Gymnasium facade: one :class:`~uavmec.env.two_hop.TwoHopAoIEnv` (batch ``()``) as a ``gymnasium.Env``.

For code that speaks Gymnasium rather than TorchRL (Stable-Baselines-style loops,
``gymnasium.utils.env_checker``, quick experiments). The simulation is the
batched TorchRL environment of SPEC §9 with an empty batch; this module only
converts between numpy and tensors and maps the multi-agent layout onto
Gymnasium's ``Dict`` spaces:

* observation ``{"uav": Box[M, O_U], "bs": Box[1, O_B], "state": Box[S]}`` (float32);
* action ``{"uav": Box(-1, 1, [M, 2+K+1+L+1]), "bs": Box(-1, 1, [1, M·L+M])}`` (float32);
* ``step`` → ``(obs, reward, terminated, truncated, info)`` with ``reward`` the BS
  (global) reward r_g as a Python float, ``terminated`` always False and
  ``truncated`` True after ``episode_slots`` steps (SPEC §2); ``info`` holds numpy
  copies of the per-UAV rewards (``reward_uav [M]``), ``aoi_uav [K]`` and
  ``aoi_bs [K]`` (slots, A(t+1)), ``delivered [K]`` (bool), ``uav_pos [M, 2]`` and
  ``dev_pos [K, 2]`` (m), ``collisions [M]`` (bool) and the slot counter ``t``.

Each ``step`` takes the env's lean path (:meth:`~uavmec.env.two_hop.TwoHopAoIEnv.step_tensors`:
the slot as tensors, no TensorDict built, no TorchRL bookkeeping); the facade checks
the actions itself. ``compile_slot=True`` runs the env's fast mode (the whole step by
the C++ CPU kernel, :mod:`uavmec.env.cpu_kernel`; the first step builds it), with the
same values.

Seeding follows Gymnasium's contract: ``reset(seed=s)`` reseeds the simulation's
torch generator with ``s`` (so the first observation equals that of
``uavmec.make_env(seed=s).reset()``), a later ``reset()`` without a seed goes on
with the same random stream, and a first ``reset()`` without any seed draws one
from ``self.np_random``.

Importing this module registers ``uavmec/TwoHopAoI-v0`` with Gymnasium
(importing :mod:`uavmec` itself registers nothing)::

    import gymnasium as gym
    import uavmec.env.gym  # noqa: F401  (registers the id; so does its first name uavmec.gym_env)
    env = gym.make("uavmec/TwoHopAoI-v0", num_devices=9)

    # or without the explicit import, Gymnasium's "module:id" form:
    env = gym.make("uavmec.env.gym:uavmec/TwoHopAoI-v0", num_devices=9)

Gymnasium 1.x (1.4 here) has no plugin loader: the ``gymnasium.envs`` entry-point
mechanism of 0.x was removed for 1.0, so a ``[project.entry-points."gymnasium.envs"]``
table would have no effect and the bare id needs the import (or the "module:id" form).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Mapping

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces

from uavmec.env.config import KB_BITS, EnvConfig

if TYPE_CHECKING:
    from uavmec.env.two_hop import TwoHopAoIEnv

__all__ = ["ENV_ID", "TwoHopAoIGymEnv", "observation_bounds", "register"]

ENV_ID = "uavmec/TwoHopAoI-v0"
"""The Gymnasium id (namespace ``uavmec``, version 0)."""

FADING_MAX = 53.0 * math.log(2.0)
"""Largest Rayleigh power draw X = −ln(1 − u) for a uniform u < 1 at ≤ double precision."""

BOUND_SLACK = 1e-4
"""Margin added to the analytic observation bounds so float rounding stays inside the box."""


# ---------------------------------------------------------------- observation bounds
def observation_bounds(cfg: EnvConfig) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per-entry ``(low, high)`` of every observation, from the layouts in :mod:`uavmec.env.observations`.

    Every entry there is a normalised quantity with an analytic range: ages are
    ≤ t ≤ T slots; positions / area, flags, one-hots and remaining fractions lie
    in [0, 1] (device positions relative to a UAV in [−1, 1]); hop-1 rates are at
    most the rate straight below the UAV; velocities are displacements / D of
    length ≤ 1; backlogs are ≤ K tasks of the largest size; the hop-2 terms are
    bounded by the closest possible UAV–BS distance |h − H| and the largest
    fading draw :data:`FADING_MAX` (1 without fading). Where h = H the hop-2
    terms are unbounded (a UAV right above the BS has zero distance) and get
    ``inf``. The bounds are loosened by :data:`BOUND_SLACK`.

    The layouts are mirrored here segment by segment; a size that no longer
    matches ``cfg.uav_obs_dim`` / ``bs_obs_dim`` / ``state_dim`` raises, and
    ``tests/test_gym_env.py`` rolls policies out to check the values.

    Returns:
        ``{"uav": (low, high) [M, O_U], "bs": (low, high) [1, O_B], "state": (low, high) [S]}``,
        float32 arrays.
    """
    from uavmec.env.observations import hop2_log_ref

    c = cfg
    m, k, l_ = c.num_uavs, c.num_devices, c.hop2_subcarriers
    aoi_hi = c.episode_slots / c.obs_aoi_scale_slots
    d_min = abs(c.uav_altitude_m - c.bs_height_m)
    if d_min > 0.0:
        x_max = FADING_MAX if c.fading else 1.0
        snr_max = c.uav_power_w * c.beta0 * x_max / (d_min * d_min * c.noise_w)
        gain_hi = math.log2(1.0 + snr_max) / hop2_log_ref(c)
        interf_hi = math.log2(1.0 + c.noma_users * snr_max) / hop2_log_ref(c)  # ≤ noma_users senders
    else:
        gain_hi = interf_hi = math.inf
    mean_c = 0.5 * (c.task_cycles[0] + c.task_cycles[1])
    mean_d = 0.5 * (c.task_data_kb[0] + c.task_data_kb[1]) * KB_BITS
    cycles_hi = k * c.task_cycles[1] / mean_c          # ≤ K tasks, each ≤ C_hi cycles
    bits_hi = k * c.task_data_kb[1] * KB_BITS / mean_d  # forward size D' ≤ D ≤ D_hi

    # (entries, low, high) per segment, in layout order
    hop2_and_backlogs = [
        (m * l_, 0.0, gain_hi),    # hop-2 channel, log scale
        (m * l_, 0.0, interf_hi),  # SIC interference, log scale
        (m, 0.0, cycles_hi),       # stage-1 backlog / mean C
        (m, 0.0, bits_hi),         # stage-2 backlog / mean D
        (m, 0.0, cycles_hi),       # stage-3 backlog / mean C
        (1, 0.0, 1.0),             # t / T
    ]
    uav = [
        (k, 0.0, aoi_hi),        # A^U / scale
        (k, 0.0, 1.0),           # hop-1 rate / rate straight below
        (2 * k, -1.0, 1.0),      # device positions relative to this UAV / area
        (k, 0.0, 1.0),           # stage-0 flag
        (k, 0.0, 1.0),           # locked-to-this-UAV flag
        (k, 0.0, 1.0),           # remaining upload fraction
        (k, 0.0, 1.0),           # covered flag
        (2, 0.0, 1.0),           # own position / area
        (2, -1.0, 1.0),          # own velocity = displacement / max_step
        (2 * m, 0.0, 1.0),       # all UAV positions / area
        (1, 0.0, 1.0),           # t / T
    ]
    bs = [(k, 0.0, aoi_hi)] + hop2_and_backlogs  # A^B / scale, then as above
    state = [
        (k, 0.0, aoi_hi),        # A^U / scale
        (k, 0.0, aoi_hi),        # A^B / scale
        (2 * k, 0.0, 1.0),       # device positions / area
        (4 * k, 0.0, 1.0),       # stage one-hot
        (k, 0.0, 1.0),           # remaining fraction of the current stage
        (m * k, 0.0, 1.0),       # owner one-hot
        (2 * m, 0.0, 1.0),       # UAV positions / area
        (2 * m, -1.0, 1.0),      # UAV velocities
    ] + hop2_and_backlogs        # the BS observation's tail

    def assemble(segments: list[tuple[int, float, float]], dim: int, name: str
                 ) -> tuple[np.ndarray, np.ndarray]:
        lo = np.concatenate([np.full(n, a) for n, a, _ in segments])
        hi = np.concatenate([np.full(n, b) for n, _, b in segments])
        if lo.shape != (dim,):
            raise RuntimeError(f"the {name} layout mirrored in uavmec.env.gym has {lo.shape[0]} "
                               f"entries but the env has {dim}; update observation_bounds() to "
                               f"match uavmec.env.observations")
        lo = lo - BOUND_SLACK * np.maximum(1.0, np.abs(lo))
        hi = hi + BOUND_SLACK * np.maximum(1.0, np.abs(hi))
        return lo.astype(np.float32), hi.astype(np.float32)

    u_lo, u_hi = assemble(uav, c.uav_obs_dim, "UAV observation")
    b_lo, b_hi = assemble(bs, c.bs_obs_dim, "BS observation")
    s_lo, s_hi = assemble(state, c.state_dim, "global state")
    return {"uav": (np.tile(u_lo, (m, 1)), np.tile(u_hi, (m, 1))),
            "bs": (b_lo[None], b_hi[None]), "state": (s_lo, s_hi)}


# ---------------------------------------------------------------------- the env
class TwoHopAoIGymEnv(gym.Env[dict[str, np.ndarray], dict[str, np.ndarray]]):
    """One two-hop UAV-MEC environment behind Gymnasium's API (see the module docstring).

    Args:
        render_mode: ``None`` or ``"rgb_array"`` (a matplotlib drawing of the area:
            devices coloured by BS-tier AoI, UAVs with coverage circles and their
            trajectory since reset, the BS).
        cfg: a base :class:`EnvConfig`; ``env_overrides`` are applied on top.
        device: torch device of the simulation (observations come back as numpy).
        compile_slot: run the env's fast mode (:func:`uavmec.make_env`'s key of that
            name: the C++ CPU kernel; same values, the first step builds it).
        rng: the env's generator, ``"torch"`` (default) or ``"splitmix64"``
            (:func:`uavmec.make_env`'s key of that name: the same distributions from a
            counter-based stream, the same random numbers on every device).
        **env_overrides: :class:`EnvConfig` keys (SPEC §14 names), validated;
            a bad key or value raises :class:`~uavmec.env.config.ConfigError` naming it.

    Examples:
        >>> env = TwoHopAoIGymEnv(num_devices=4, num_uavs=2, episode_slots=5)
        >>> obs, info = env.reset(seed=0)
        >>> obs["uav"].shape, obs["bs"].shape, obs["state"].shape == (env.cfg.state_dim,)
        ((2, 41), (1, 23), True)
        >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        >>> info["aoi_bs"].shape, terminated, truncated
        ((4,), False, False)
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, render_mode: str | None = None, *, cfg: EnvConfig | None = None,
                 device: str = "cpu", compile_slot: bool = False, rng: str = "torch",
                 **env_overrides: Any) -> None:
        from uavmec.env.two_hop import TwoHopAoIEnv

        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of "
                             f"{self.metadata['render_modes']}, got {render_mode!r}")
        base = cfg.to_dict() if cfg is not None else {}
        self.cfg = EnvConfig.from_dict(base, **env_overrides)
        self.render_mode = render_mode
        # seed=0 only avoids touching torch's global RNG; reset() always seeds first;
        # actions are checked by _action, so the env does not check them again
        self._env = TwoHopAoIEnv(self.cfg, batch_size=(), seed=0, device=device,
                                 validate_actions=False, compile_slot=compile_slot, rng=rng)
        self._seeded = False
        self._flat: dict[str, torch.Tensor] | None = None
        self._done = False
        self._trail: list[np.ndarray] = []
        c = self.cfg
        bounds = observation_bounds(c)
        self.observation_space = spaces.Dict({
            key: spaces.Box(low=lo, high=hi, dtype=np.float32) for key, (lo, hi) in bounds.items()
        })
        self.action_space = spaces.Dict({
            "uav": spaces.Box(-1.0, 1.0, shape=(c.num_uavs, c.uav_action_dim), dtype=np.float32),
            "bs": spaces.Box(-1.0, 1.0, shape=(1, c.bs_action_dim), dtype=np.float32),
        })

    # ------------------------------------------------------------------ API
    @property
    def torch_env(self) -> "TwoHopAoIEnv":
        """The wrapped :class:`~uavmec.env.two_hop.TwoHopAoIEnv` (batch size ``()``)."""
        return self._env

    def reset(self, *, seed: int | None = None, options: Mapping[str, Any] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode: new device/UAV positions and first tasks (SPEC §1, §3).

        Args:
            seed: reseed the simulation (same seed → same episode under the same actions).
            options: accepted for the Gymnasium API; no options are defined, so it must
                be ``None`` or empty.
        """
        super().reset(seed=seed)
        if options:
            raise ValueError(f"reset(options=...) takes no options, got keys {sorted(options)}")
        if seed is not None:
            self._env.set_seed(int(seed))
            self._seeded = True
        elif not self._seeded:
            self._env.set_seed(int(self.np_random.integers(0, 2**31 - 1)))
            self._seeded = True
        td = self._env.reset()
        self._flat = {".".join(key): td.get(key) for key in OBS_KEYS + INFO_KEYS}
        self._done = False
        info = self._info(self._flat)
        self._trail = [info["uav_pos"].copy()]
        return self._obs(self._flat), info

    def step(self, action: Mapping[str, Any]
             ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Simulate one slot (SPEC §9 "Order of one step") with raw actions in [−1, 1].

        Values outside [−1, 1] are clipped by the simulation. Raises if called
        before :meth:`reset` or after the episode has been truncated.
        """
        if self._flat is None:
            raise RuntimeError("call reset() before step()")
        if self._done:
            raise RuntimeError(f"the episode ended (truncated after episode_slots = "
                               f"{self.cfg.episode_slots} steps); call reset()")
        flat = self._env.step_tensors(self._action(action, "uav"), self._action(action, "bs"))
        self._flat = flat
        terminated = False  # SPEC §2: episodes end by truncation only
        truncated = bool(flat["truncated"].item())
        self._done = truncated
        reward = float(flat["bs.reward"].item())
        info = self._info(flat)
        info["reward_uav"] = _np(flat["uav.reward"].reshape(-1))
        self._trail.append(info["uav_pos"].copy())
        return self._obs(flat), reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        """``rgb_array``: an ``[H, W, 3]`` uint8 picture of the current slot; otherwise None."""
        if self.render_mode != "rgb_array":
            return None
        if self._flat is None:
            raise RuntimeError("call reset() before render()")
        return self._draw()

    def close(self) -> None:
        """Nothing to release (no windows, no worker processes); safe to call twice."""
        self._flat = None

    # -------------------------------------------------------------- helpers
    def _action(self, action: Mapping[str, Any], key: str) -> torch.Tensor:
        space = self.action_space[key]
        try:
            value = action[key]
        except (KeyError, TypeError, IndexError):
            raise ValueError(f"action must be a dict with keys 'uav' and 'bs', "
                             f"missing {key!r}") from None
        arr = np.asarray(value, dtype=np.float32)
        if arr.shape != space.shape:
            raise ValueError(f"action[{key!r}] must have shape {list(space.shape)}, "
                             f"got {list(arr.shape)}")
        if not np.isfinite(arr).all():
            raise ValueError(f"action[{key!r}] contains NaN or infinite values")
        return torch.as_tensor(arr.copy(), device=self._env.device)

    @staticmethod
    def _obs(flat: dict[str, torch.Tensor]) -> dict[str, np.ndarray]:
        return {"uav": _np(flat["uav.observation"]), "bs": _np(flat["bs.observation"]),
                "state": _np(flat["state"])}

    def _info(self, flat: dict[str, torch.Tensor]) -> dict[str, Any]:
        out: dict[str, Any] = {key[-1]: _np(flat[".".join(key)]) for key in INFO_KEYS}
        out["t"] = int(self._env.state.t.item())  # slots simulated since reset
        return out

    def _draw(self) -> np.ndarray:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.patches import Circle

        c = self.cfg
        dev = _np(self._flat["info.dev_pos"])
        aoi = _np(self._flat["info.aoi_bs"])
        uav = _np(self._flat["info.uav_pos"])
        fig = Figure(figsize=(4.8, 4.8), dpi=100)
        canvas = FigureCanvasAgg(fig)
        ax = fig.add_subplot(1, 1, 1)
        ax.set_xlim(0.0, c.area_m)
        ax.set_ylim(0.0, c.area_m)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        pts = ax.scatter(dev[:, 0], dev[:, 1], c=aoi, cmap="viridis", vmin=0.0,
                         vmax=max(1.0, float(c.episode_slots)), s=25, marker="o",
                         label=r"devices (colour: $A^B$)")
        fig.colorbar(pts, ax=ax, fraction=0.046, pad=0.04, label=r"$A^B$ (slots)")
        bx, by = self._env.bs_xy
        ax.scatter([bx], [by], marker="^", s=90, c="black", label="BS")
        trail = np.stack(self._trail)  # [t+1, M, 2]
        colours = [f"C{i % 10}" for i in range(c.num_uavs)]
        for i in range(c.num_uavs):
            ax.plot(trail[:, i, 0], trail[:, i, 1], "-", lw=1.0, color=colours[i])
            ax.add_patch(Circle((uav[i, 0], uav[i, 1]), c.coverage_radius_m, fill=False,
                                ls="--", lw=0.8, color=colours[i]))
        ax.scatter(uav[:, 0], uav[:, 1], marker="X", s=70, c=colours, label="UAVs")
        t = len(self._trail) - 1
        ax.set_title(f"slot {t}/{c.episode_slots}, mean $A^B$ = {aoi.mean():.2f} slots", fontsize=9)
        ax.legend(loc="upper right", fontsize=6)
        fig.tight_layout()
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()


OBS_KEYS = (("uav", "observation"), ("bs", "observation"), ("state",))
INFO_KEYS = tuple(("info", key) for key in ("aoi_uav", "aoi_bs", "delivered", "uav_pos", "dev_pos",
                                            "collisions"))
"""The env outputs the facade reads (as TensorDict keys; flat keys join them with dots)."""


def _np(x: torch.Tensor) -> np.ndarray:
    """A fresh numpy copy (never a view of simulation memory: Gymnasium users keep the data)."""
    return x.detach().cpu().numpy().copy()


# ------------------------------------------------------------------ registration
def register() -> None:
    """Register :data:`ENV_ID` with Gymnasium (idempotent; done when this module is imported)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="uavmec.env.gym:TwoHopAoIGymEnv",
                     nondeterministic=False, order_enforce=True)


register()

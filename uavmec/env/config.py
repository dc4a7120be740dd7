"""Environment configuration: every parameter of SPEC §1–§9 with its unit and default.

The Hydra/OmegaConf key names of SPEC §14 are the dataclass field names, so a
Hydra ``env`` group, :func:`uavmec.make_env` overrides and the reference cases
all speak the same language. :meth:`EnvConfig.from_dict` refuses unknown keys and
:meth:`EnvConfig.validate` refuses out-of-range values, each time naming the key.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Mapping

KB_BITS = 8192
"""Bits in one KB (SPEC §3: 1 KB = 8192 bit)."""

FINISH_TOL = 1e-6
"""A stage is finished when its remaining work is ≤ FINISH_TOL × its entry work (SPEC §3)."""


UAV_REWARDS = ("voronoi", "team")
"""Valid values of ``uav_reward`` (SPEC §9)."""
REMOVED_KEYS: dict[str, Any] = {"shaping": "none", "shaping_scale": 1.0, "shaping_gamma": 0.99}
"""Keys of older configs, records and checkpoints that are env keys no more, with the value
the env now always behaves as: the reward shaping is the training env's transform
(``learning.shaping``, :mod:`uavmec.env.shaping`). :meth:`EnvConfig.from_dict` drops them
with ``shaping`` at ``none`` and refuses any other ``shaping``, naming where it went."""


class ConfigError(ValueError):
    """A configuration value is unknown or out of range; the message names the key."""

    def __init__(self, key: str, message: str) -> None:
        self.key = key
        super().__init__(f"invalid config `{key}`: {message}")


@dataclass
class Layout:
    """Fixed positions (metres) instead of random draws at reset (SPEC §1)."""

    devices: list[list[float]] | None = None
    uavs: list[list[float]] | None = None


@dataclass
class EnvConfig:
    """All parameters of the two-hop UAV-MEC model (SPEC §1–§9), SI units unless named.

    Examples:
        >>> cfg = EnvConfig.from_dict({"num_devices": 9, "noma_users": 1})
        >>> cfg.uav_action_dim
        15
    """

    # --- entities and geometry (§1)
    num_uavs: int = 5
    num_devices: int = 15
    area_m: float = 200.0
    uav_altitude_m: float = 50.0
    bs_height_m: float = 25.0
    max_step_m: float = 2.0
    min_separation_m: float = 10.0
    coverage_radius_m: float = 60.0
    layout: Layout = field(default_factory=Layout)
    # --- time (§2)
    episode_slots: int = 100
    slot_s: float = 1e-3
    # --- tasks (§3)
    task_data_kb: tuple[float, float] = (20.0, 50.0)
    task_cycles: tuple[float, float] = (3e6, 3e7)
    offload_ratio: float = 0.5
    output_ratio: float = 0.1
    uav_compute: bool = True
    # --- hop 1 (§4)
    hop1_subcarriers: int = 4
    hop1_bandwidth_hz: float = 20e6
    device_power_w: float = 0.1
    noise_w: float = 1e-13
    beta0: float = 1e-5
    # --- compute (§5, §7)
    uav_cpu_hz: float = 5e9
    bs_cpu_hz: float = 30e9
    # --- hop 2 (§6)
    hop2_subcarriers: int = 3
    hop2_bandwidth_hz: float = 20e6
    uav_power_w: float = 1.0
    noma_users: int = 2
    fading: bool = True
    # --- rewards and observations (§9)
    reward_scale_slots: float = 10.0
    collision_penalty: float = 0.1
    obs_aoi_scale_slots: float = 20.0
    uav_reward: str = "voronoi"
    """UAV reward: ``voronoi`` (mean A^U over the UAV's Voronoi cell, SPEC §9, the
    reference traces') or ``team`` (mean A^U over all devices); both minus the
    collision penalty when the UAV was blocked."""

    # ------------------------------------------------------------------ build
    @classmethod
    def from_dict(cls, values: Mapping[str, Any] | None = None, **overrides: Any) -> "EnvConfig":
        """Build from a mapping (e.g. a Hydra ``env`` node) plus keyword overrides; validate."""
        merged: dict[str, Any] = dict(values or {})
        merged.update(overrides)
        if merged.get("shaping", "none") != "none":
            raise ConfigError("shaping", "is an env key no more: the reward shaping is a transform "
                                         "of the training env, set `learning.shaping` "
                                         f"(got {merged['shaping']!r})")
        for key in REMOVED_KEYS:
            merged.pop(key, None)
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(merged) - names)
        if unknown:
            raise ConfigError(
                unknown[0], f"unknown key; valid keys are: {', '.join(sorted(names))}"
            )
        layout = merged.pop("layout", None)
        cfg = cls(**merged)
        cfg.layout = _parse_layout(layout)
        for key in ("task_data_kb", "task_cycles"):
            value = getattr(cfg, key)
            try:
                lo, hi = (float(v) for v in value)
            except (TypeError, ValueError):
                raise ConfigError(key, f"expected [lo, hi], got {value!r}") from None
            setattr(cfg, key, (lo, hi))
        cfg.validate()
        return cfg

    def replace(self, **overrides: Any) -> "EnvConfig":
        """A validated copy with some keys changed."""
        return EnvConfig.from_dict(self.to_dict(), **overrides)

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python dict (lists, no tuples) suitable for YAML/JSON."""
        d = dataclasses.asdict(self)
        d["task_data_kb"] = list(self.task_data_kb)
        d["task_cycles"] = list(self.task_cycles)
        return d

    # ------------------------------------------------------------- validation
    def validate(self) -> None:
        """Raise :class:`ConfigError` naming the first offending key (SPEC §14)."""
        for key in ("num_uavs", "num_devices", "hop1_subcarriers", "hop2_subcarriers",
                    "episode_slots", "noma_users"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(key, f"must be an integer ≥ 1, got {value!r}")
            if value < 1:
                raise ConfigError(key, f"must be an integer ≥ 1, got {value}")
        if self.noma_users > self.num_uavs:
            raise ConfigError(
                "noma_users",
                f"must satisfy 1 ≤ noma_users ≤ num_uavs = {self.num_uavs}, got {self.noma_users}",
            )
        for key in ("uav_compute", "fading"):
            if not isinstance(getattr(self, key), bool):
                raise ConfigError(key, f"must be true or false, got {getattr(self, key)!r}")
        if not isinstance(self.uav_reward, str) or self.uav_reward not in UAV_REWARDS:
            raise ConfigError("uav_reward", f"must be one of {', '.join(UAV_REWARDS)}, "
                                            f"got {self.uav_reward!r}")
        positive = ("area_m", "uav_altitude_m", "max_step_m", "coverage_radius_m", "slot_s",
                    "hop1_bandwidth_hz", "device_power_w", "noise_w", "beta0", "uav_cpu_hz",
                    "bs_cpu_hz", "hop2_bandwidth_hz", "uav_power_w", "reward_scale_slots",
                    "obs_aoi_scale_slots")
        for key in positive:
            _check_real(key, getattr(self, key), low=0.0, low_open=True)
        for key in ("bs_height_m", "min_separation_m", "collision_penalty"):
            _check_real(key, getattr(self, key), low=0.0)
        if abs(self.uav_altitude_m - self.bs_height_m) < 1.0:
            # β₀ is the gain at 1 m: closer than that the far-field model (and |h|²) blows up
            raise ConfigError("uav_altitude_m", f"must differ from bs_height_m = {self.bs_height_m}"
                              f" by at least 1 m, got {self.uav_altitude_m}")
        for key in ("offload_ratio", "output_ratio"):
            _check_real(key, getattr(self, key), low=0.0, high=1.0)
        for key in ("task_data_kb", "task_cycles"):
            lo, hi = getattr(self, key)
            _check_real(key, lo, low=0.0, low_open=True)
            _check_real(key, hi, low=0.0, low_open=True)
            if lo > hi:
                raise ConfigError(key, f"needs lo ≤ hi, got [{lo}, {hi}]")
        self._validate_layout()

    def _validate_layout(self) -> None:
        for key, pts, n in (("layout.devices", self.layout.devices, self.num_devices),
                            ("layout.uavs", self.layout.uavs, self.num_uavs)):
            if pts is None:
                continue
            if len(pts) != n:
                count_key = "num_devices" if key.endswith("devices") else "num_uavs"
                raise ConfigError(key, f"needs exactly {count_key} = {n} points, got {len(pts)}")
            for i, p in enumerate(pts):
                if len(p) != 2 or not all(0.0 <= float(c) <= self.area_m for c in p):
                    raise ConfigError(
                        key, f"point {i} = {list(p)} must be [x, y] inside [0, {self.area_m}]²"
                    )
        uavs = self.layout.uavs
        if uavs is not None:
            for i in range(len(uavs)):
                for j in range(i + 1, len(uavs)):
                    d = math.dist(uavs[i], uavs[j])
                    if d < self.min_separation_m:
                        raise ConfigError(
                            "layout.uavs",
                            f"UAVs {i} and {j} are {d:.3f} m apart, closer than "
                            f"min_separation_m = {self.min_separation_m}",
                        )

    # ------------------------------------------------------------ derived sizes
    @property
    def uav_action_dim(self) -> int:
        """``[move_x, move_y, score_1..K, power, weight_1..L, cpu]`` (SPEC §9)."""
        return 2 + self.num_devices + 1 + self.hop2_subcarriers + 1

    @property
    def bs_action_dim(self) -> int:
        """``[s_{1,1}..s_{M,L}, u_1..u_M]`` (SPEC §9)."""
        return self.num_uavs * self.hop2_subcarriers + self.num_uavs

    @property
    def uav_obs_dim(self) -> int:
        """See :mod:`uavmec.env.observations`: 8K + 2M + 5."""
        return 8 * self.num_devices + 2 * self.num_uavs + 5

    @property
    def bs_obs_dim(self) -> int:
        """See :mod:`uavmec.env.observations`: K + 2ML + 3M + 1."""
        return self.num_devices + 2 * self.num_uavs * self.hop2_subcarriers + 3 * self.num_uavs + 1

    @property
    def state_dim(self) -> int:
        """Compact global state (see :mod:`uavmec.env.observations`): K(9 + M) + 7M + 2ML + 1."""
        m, k, l_ = self.num_uavs, self.num_devices, self.hop2_subcarriers
        return k * (9 + m) + 7 * m + 2 * m * l_ + 1


def _check_real(key: str, value: Any, *, low: float | None = None, high: float | None = None,
                low_open: bool = False) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(key, f"must be a finite number, got {value!r}")
    if low is not None and (value < low or (low_open and value == low)):
        rng = f"> {low}" if low_open else f"≥ {low}"
        if high is not None:
            rng = f"in [{low}, {high}]"
        raise ConfigError(key, f"must be {rng}, got {value}")
    if high is not None and value > high:
        raise ConfigError(key, f"must be in [{low}, {high}], got {value}")


def _parse_layout(layout: Any) -> Layout:
    if layout is None:
        return Layout()
    if isinstance(layout, Layout):
        return layout
    if not isinstance(layout, Mapping):
        raise ConfigError("layout", f"expected {{devices: ..., uavs: ...}}, got {layout!r}")
    unknown = sorted(set(layout) - {"devices", "uavs"})
    if unknown:
        raise ConfigError(f"layout.{unknown[0]}", "unknown key; valid keys are: devices, uavs")
    out = Layout()
    for key in ("devices", "uavs"):
        pts = layout.get(key)
        if pts is None:
            continue
        try:
            setattr(out, key, [[float(c) for c in p] for p in pts])
        except (TypeError, ValueError):
            raise ConfigError(f"layout.{key}", f"expected a list of [x, y], got {pts!r}") from None
    return out

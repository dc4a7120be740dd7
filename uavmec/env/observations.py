"""Observations and global state (SPEC §9), every entry normalised to O(1).

UAV m (``O_U = 8K + 2M + 5``), in this order:
    A^U_k / obs_aoi_scale (K) · R_{m,k}/R_max, the hop-1 rate normalised by the rate
    straight below the UAV — a monotone transform of g_{m,k} (K) · device positions
    relative to this UAV, (x̂_k − x_m, ŷ_k − y_m) / area (2K, x then y per device; with
    the own position below this is the absolute layout, in a frame where "fly toward
    device k" is a linear function) · stage-0 flag (K) · locked-to-this-UAV flag (K) ·
    remaining upload fraction (K) · covered flag, horizontal distance ≤ r_max (K) ·
    own position / area (2) · own velocity = displacement / max_step (2) · all UAV
    positions / area (2M) · t / T (1).
BS (``O_B = K + 2ML + 3M + 1``):
    A^B_k / obs_aoi_scale (K) · log₂(1 + P_max|h_{m,l}|²/σ²) / log₂(1 + P_max g_ref/σ²)
    with g_ref = β₀/(h−H)² (ML) · the SIC interference each UAV saw on each subcarrier
    in the last slot, log₂(1 + I/σ²) on the same scale (ML) · per-UAV backlog of
    stage 1 and stage 3 in cycles / mean C, stage 2 in bits / mean D (3M) · t / T (1).
State (``S = K(9 + M) + 7M + 2ML + 1``), a compact global view for centralised critics:
    A^U / scale (K) · A^B / scale (K) · device positions / area (2K) · stage one-hot
    (4K, stage-major) · remaining fraction of the current stage (K) · owner one-hot,
    the UAV holding or locked to each task (MK, UAV-major) · UAV positions / area (2M) ·
    UAV velocities (2M) · hop-2 channel and interference as in the BS observation (2ML)
    · per-UAV backlogs as in the BS observation (3M) · t / T (1).

Observations after a step carry A(t+1) and the channel of the slot just simulated.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from uavmec.env.config import KB_BITS, EnvConfig
from uavmec.env.state import STAGE_BS_COMPUTE, STAGE_FORWARD, STAGE_UAV_COMPUTE, EnvState
from uavmec.physics import hop1_rates, horizontal_distance


def hop1_rate_ref(cfg: EnvConfig) -> float:
    """Best hop-1 rate (bits/slot): a device straight below the UAV."""
    snr = cfg.device_power_w * cfg.beta0 / (cfg.uav_altitude_m**2 * cfg.noise_w)
    return cfg.hop1_bandwidth_hz * math.log2(1.0 + snr) * cfg.slot_s


def hop2_log_ref(cfg: EnvConfig) -> float:
    """log₂(1 + P_max β₀ / ((h−H)² σ²)), the hop-2 spectral efficiency over the BS."""
    d = max(abs(cfg.uav_altitude_m - cfg.bs_height_m), 1.0)
    return math.log2(1.0 + cfg.uav_power_w * cfg.beta0 / (d * d * cfg.noise_w))


def per_uav_sum(values: Tensor, owner: Tensor, mask: Tensor, num_uavs: int) -> Tensor:
    """Σ over devices of ``values`` where ``mask``, grouped by owner UAV: ``[*B, M]``."""
    one_hot = (owner.unsqueeze(-2) == torch.arange(num_uavs, device=owner.device).unsqueeze(-1))
    return (one_hot & mask.unsqueeze(-2)).to(values.dtype).mul(values.unsqueeze(-2)).sum(-1)


def backlogs(cfg: EnvConfig, s: EnvState) -> tuple[Tensor, Tensor, Tensor]:
    """Remaining work per UAV: stage-1 cycles, stage-2 bits, stage-3 cycles, each ``[*B, M]``."""
    m = cfg.num_uavs
    return (per_uav_sum(s.remaining, s.owner, s.stage == STAGE_UAV_COMPUTE, m),
            per_uav_sum(s.remaining, s.owner, s.stage == STAGE_FORWARD, m),
            per_uav_sum(s.remaining, s.owner, s.stage == STAGE_BS_COMPUTE, m))


def uav_observation(cfg: EnvConfig, s: EnvState, aoi_uav: Tensor, *,
                    hop1_bits: Tensor | None = None, covered: Tensor | None = None) -> Tensor:
    """``[*B, M, O_U]`` observation of every UAV (layout in the module docstring).

    ``hop1_bits`` (R_{m,k}, bits/slot) and ``covered`` (distance ≤ r_max) at the
    positions of ``s`` may be passed in when the step already computed them.
    """
    m, k = cfg.num_uavs, cfg.num_devices
    batch = s.uav_xy.shape[:-2]
    rate = hop1_bits
    if rate is None:
        _, rate = hop1_rates(s.uav_xy, s.dev_xy, altitude=cfg.uav_altitude_m, beta0=cfg.beta0,
                             power=cfg.device_power_w, noise=cfg.noise_w,
                             bandwidth=cfg.hop1_bandwidth_hz, slot=cfg.slot_s)
    if covered is None:
        covered = horizontal_distance(s.uav_xy, s.dev_xy) <= cfg.coverage_radius_m
    dtype = s.uav_xy.dtype

    def per_uav(x: Tensor) -> Tensor:  # [*B, K] shared → [*B, M, K]
        return x.unsqueeze(-2).expand(*batch, m, x.shape[-1])

    stage0 = (s.stage == 0).to(dtype)
    locked = (s.owner.unsqueeze(-2) == torch.arange(m, device=s.owner.device).unsqueeze(-1))
    locked = locked & (s.stage == 0).unsqueeze(-2)
    upload_left = torch.where(s.stage == 0, s.remaining / s.data_bits, torch.zeros_like(s.remaining))
    t_frac = (s.t.to(dtype) / cfg.episode_slots).reshape(*batch, 1, 1).expand(*batch, m, 1)
    parts = [
        per_uav(aoi_uav / cfg.obs_aoi_scale_slots),
        rate / hop1_rate_ref(cfg),
        ((s.dev_xy.unsqueeze(-3) - s.uav_xy.unsqueeze(-2)) / cfg.area_m).reshape(*batch, m, 2 * k),
        per_uav(stage0),
        locked.to(dtype),
        per_uav(upload_left),
        covered.to(dtype),
        s.uav_xy / cfg.area_m,
        s.uav_vel,
        per_uav(s.uav_xy.reshape(*batch, 2 * m) / cfg.area_m),
        t_frac,
    ]
    return torch.cat(parts, dim=-1)


UAV_DEVICE_FEATURES: tuple[str, ...] = ("aoi_uav", "rate", "rel_x", "rel_y", "stage0", "locked",
                                         "upload_left", "covered")
"""Per-device entries of the UAV observation, in the order :func:`uav_device_features` returns."""


def uav_device_features(obs: Tensor, num_devices: int) -> Tensor:
    """The per-device part of a UAV observation, ``[*, M, O_U] -> [*, M, K, 8]``.

    Feature order: :data:`UAV_DEVICE_FEATURES`. Used by permutation-equivariant
    actor heads (one small function applied to every device); it is the inverse of
    the first ``8K`` entries of :func:`uav_observation`'s layout.
    """
    k = num_devices
    aoi, rate = obs[..., 0:k], obs[..., k:2 * k]
    rel = obs[..., 2 * k:4 * k].unflatten(-1, (k, 2))
    rest = [obs[..., (4 + i) * k:(5 + i) * k] for i in range(4)]
    return torch.cat([aoi.unsqueeze(-1), rate.unsqueeze(-1), rel,
                      *(r.unsqueeze(-1) for r in rest)], dim=-1)


def uav_observed_positions(cfg: EnvConfig, obs: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Positions a UAV reads from its own observation, in metres.

    ``obs [*, M, O_U]`` -> ``(own_xy [*, M, 2], device_xy [*, M, K, 2], uav_xy [*, M, M, 2])``:
    UAV m's own position, the devices (relative position + own position) and every
    UAV as m observes them. The inverse of those blocks of :func:`uav_observation`.
    """
    m, k = cfg.num_uavs, cfg.num_devices
    own = obs[..., 8 * k:8 * k + 2] * cfg.area_m
    rel = obs[..., 2 * k:4 * k].unflatten(-1, (k, 2)) * cfg.area_m
    uavs = obs[..., 8 * k + 4:8 * k + 4 + 2 * m].unflatten(-1, (m, 2)) * cfg.area_m
    return own, rel + own.unsqueeze(-2), uavs


def bs_observed_channel(cfg: EnvConfig, obs: Tensor) -> tuple[Tensor, Tensor]:
    """Hop-2 channel entries the BS reads from its observation ``[*, 1, O_B]``: gain and SIC
    interference of every (UAV, subcarrier), each ``[*, M, L]`` on the log scale of
    :func:`bs_observation`."""
    m, k, l_sub = cfg.num_uavs, cfg.num_devices, cfg.hop2_subcarriers
    flat = obs[..., 0, k:k + 2 * m * l_sub]
    return flat[..., :m * l_sub].unflatten(-1, (m, l_sub)), flat[..., m * l_sub:].unflatten(-1, (m, l_sub))


def bs_observed_backlogs(cfg: EnvConfig, obs: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Per-UAV backlogs the BS reads from its observation ``[*, 1, O_B]``: stage-1 and
    stage-3 cycles / mean C, stage-2 bits / mean D, each ``[*, M]`` (see :func:`backlogs`)."""
    m, k, l_sub = cfg.num_uavs, cfg.num_devices, cfg.hop2_subcarriers
    start = k + 2 * m * l_sub
    flat = obs[..., 0, start:start + 3 * m]
    return flat[..., :m], flat[..., m:2 * m], flat[..., 2 * m:]


def bs_observation(cfg: EnvConfig, s: EnvState, aoi_bs: Tensor,
                   backlog: tuple[Tensor, Tensor, Tensor] | None = None) -> Tensor:
    """``[*B, 1, O_B]`` observation of the BS (layout in the module docstring).

    ``backlog``: the :func:`backlogs` of ``s`` if already computed.
    """
    batch = s.uav_xy.shape[:-2]
    dtype = s.uav_xy.dtype
    ref = hop2_log_ref(cfg)
    gain = torch.log2(1.0 + cfg.uav_power_w * s.hop2_gain / cfg.noise_w) / ref
    interf = torch.log2(1.0 + s.hop2_interference / cfg.noise_w) / ref
    b1, b2, b3 = backlogs(cfg, s) if backlog is None else backlog
    mean_c = 0.5 * (cfg.task_cycles[0] + cfg.task_cycles[1])
    mean_d = 0.5 * (cfg.task_data_kb[0] + cfg.task_data_kb[1]) * KB_BITS
    parts = [
        aoi_bs / cfg.obs_aoi_scale_slots,
        gain.reshape(*batch, -1),
        interf.reshape(*batch, -1),
        b1 / mean_c, b2 / mean_d, b3 / mean_c,
        (s.t.to(dtype) / cfg.episode_slots).unsqueeze(-1),
    ]
    return torch.cat(parts, dim=-1).unsqueeze(-2)


def global_state(cfg: EnvConfig, s: EnvState, aoi_uav: Tensor, aoi_bs: Tensor,
                 bs_obs: Tensor) -> Tensor:
    """``[*B, S]`` compact global state (layout in the module docstring).

    The hop-2 channel, interference, backlogs and t/T are taken from the BS
    observation ``bs_obs`` (its last 2ML + 3M + 1 entries) rather than recomputed.
    """
    m, k = cfg.num_uavs, cfg.num_devices
    batch = s.uav_xy.shape[:-2]
    dtype = s.uav_xy.dtype
    stage_hot = (s.stage.unsqueeze(-2) == torch.arange(4, device=s.stage.device).unsqueeze(-1))
    owner_hot = (s.owner.unsqueeze(-2) == torch.arange(m, device=s.owner.device).unsqueeze(-1))
    frac = s.remaining / s.entry_work.clamp_min(1e-30)
    parts = [
        aoi_uav / cfg.obs_aoi_scale_slots,
        aoi_bs / cfg.obs_aoi_scale_slots,
        s.dev_xy.reshape(*batch, 2 * k) / cfg.area_m,
        stage_hot.to(dtype).reshape(*batch, 4 * k),
        frac,
        owner_hot.to(dtype).reshape(*batch, m * k),
        s.uav_xy.reshape(*batch, 2 * m) / cfg.area_m,
        s.uav_vel.reshape(*batch, 2 * m),
        bs_obs[..., 0, k:],
    ]
    return torch.cat(parts, dim=-1)


def state_positions(cfg: EnvConfig, state: Tensor) -> tuple[Tensor, Tensor]:
    """``(device_xy [*, K, 2], uav_xy [*, M, 2])`` from a global state, in area units (÷ W).

    The inverse of those two blocks of :func:`global_state`'s layout.
    """
    m, k = cfg.num_uavs, cfg.num_devices
    dev = state[..., 2 * k:4 * k].unflatten(-1, (k, 2))
    start = 9 * k + m * k
    uav = state[..., start:start + 2 * m].unflatten(-1, (m, 2))
    return dev, uav

"""Lower bound on the mean AoI at the BS that no policy can beat (SPEC §11).

Two numbers come out of one configuration:

* ``S`` — the fewest slots any task can spend in the pipeline (4 with UAV
  compute, 3 relay-only, more where a stage cannot finish even the smallest
  task in one slot at its best rate);
* ``Λ`` — an upper bound on network deliveries per slot: the tightest stage
  capacity (best rates, mean task sizes) in tasks per slot.

Every policy then has long-run mean BS AoI ≥ φ(q) = q + S − S²/(2q) − ½ with
q = max(S, K/Λ) (:func:`sawtooth_bound`). The derivation, and why it holds only
in the long run and not strictly over a finite episode that starts at age 0,
are in ``docs/lower_bound.md``. :func:`finite_horizon_bound_bs_aoi` gives the
weaker number that does hold (in expectation) over one T-slot episode.

All rates are in work units per slot: bits for the two hops, CPU cycles for the
two compute stages. Tasks per slot are rates divided by the mean work of a task.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavmec.env.config import FINISH_TOL, KB_BITS, EnvConfig

__all__ = [
    "StageBound",
    "LowerBound",
    "lower_bound",
    "lower_bound_bs_aoi",
    "sawtooth_bound",
    "stage_slots",
    "finite_schedule_minimum",
    "finite_horizon_bound_bs_aoi",
]

INF = math.inf


@dataclass(frozen=True)
class StageBound:
    """What one pipeline stage contributes to the bound.

    Attributes:
        name: ``"upload"``, ``"uav_compute"``, ``"forward"`` or ``"bs_compute"``.
        unit: ``"bit"`` or ``"cycle"`` (``"subcarrier-slot"`` for the refined hop 1).
        best_rate: most work one task can receive in one slot (``inf``: unbounded).
        min_work: work of the smallest task in this stage (lower ends of the ranges).
        mean_work: mean work of a task in this stage.
        max_work: work of the largest task (used by the finite-horizon budget).
        slots: fewest slots the smallest task needs here, ≥ 1 (transitions only at slot ends).
        capacity: most work the whole network can do in this stage per slot.
        tasks_per_slot: ``capacity / mean_work`` (``inf`` if either is unbounded/zero).
    """

    name: str
    unit: str
    best_rate: float
    min_work: float
    mean_work: float
    max_work: float
    slots: int
    capacity: float
    tasks_per_slot: float


@dataclass(frozen=True)
class LowerBound:
    """Breakdown of :func:`lower_bound` (all times in slots).

    Attributes:
        num_devices: K.
        stages: the stages in pipeline order.
        S: fewest slots any task needs, Σ of the stages' ``slots``.
        Lambda: Λ, upper bound on network deliveries per slot (min over stages).
        binding: the stage that sets Λ.
        q: max(S, K/Λ), the least possible long-run mean inter-delivery time per device.
        regime: ``"latency"`` when q = S (the pipeline latency binds), else ``"throughput"``.
        bound: φ(q) = q + S − S²/(2q) − ½, long-run mean BS AoI lower bound.
    """

    num_devices: int
    stages: tuple[StageBound, ...]
    S: int
    Lambda: float
    binding: str
    q: float
    regime: str
    bound: float

    def stage(self, name: str) -> StageBound:
        """The stage called ``name`` (KeyError if absent, e.g. ``uav_compute`` relay-only)."""
        for s in self.stages:
            if s.name == name:
                return s
        raise KeyError(name)


def sawtooth_bound(q: float, S: float) -> float:
    """φ(q) = q + S − S²/(2q) − ½: least long-run mean age of one device.

    Over all delivery sequences whose system times Y_i are ≥ S slots with mean
    q ≥ S, in the closed loop of SPEC §3 (the next task is generated at the
    delivery instant, so the inter-delivery interval equals the next task's
    system time). Attained by alternating Y = S, 2q − S (see docs/lower_bound.md).
    """
    if q < S:
        raise ValueError(f"need q ≥ S, got q = {q}, S = {S}")
    return q + S - S * S / (2.0 * q) - 0.5


def stage_slots(work: float, rate: float) -> int:
    """Slots a stage needs for ``work`` at ``rate`` per slot, ≥ 1 (SPEC §3 finish tolerance).

    A stage finishes in the slot its remaining work reaches ≤ FINISH_TOL × entry
    work, so n slots suffice iff n·rate ≥ (1 − FINISH_TOL)·work.
    """
    if work <= 0.0 or math.isinf(rate):
        return 1
    if rate <= 0.0:
        raise ValueError(f"rate must be > 0, got {rate}")
    x = work * (1.0 - FINISH_TOL) / rate
    return max(1, math.ceil(x - 1e-9))


def _tasks_per_slot(capacity: float, mean_work: float) -> float:
    if math.isinf(capacity) or mean_work <= 0.0:
        return INF
    return capacity / mean_work


def _mean_ceil_uniform(lo: float, hi: float, rate: float) -> float:
    """E[max(1, ⌈(1−tol)·X/rate⌉)] for X ~ U[lo, hi] (exact, piecewise)."""
    a, b = lo * (1.0 - FINISH_TOL) / rate, hi * (1.0 - FINISH_TOL) / rate
    if b - a <= 1e-12 * max(1.0, b):
        return float(max(1, math.ceil(a - 1e-9)))
    total, n = 0.0, 1
    while n - 1 < b:
        left, right = max(a, n - 1.0), min(b, float(n))
        if right > left:
            total += n * (right - left)
        n += 1
    return total / (b - a)


def _stages(cfg: EnvConfig, *, hop1_slot_packing: bool) -> list[StageBound]:
    slot = cfg.slot_s
    lam, mu = cfg.offload_ratio, cfg.output_ratio
    d_lo, d_hi = (v * KB_BITS for v in cfg.task_data_kb)
    c_lo, c_hi = cfg.task_cycles
    d_mean, c_mean = 0.5 * (d_lo + d_hi), 0.5 * (c_lo + c_hi)
    stages: list[StageBound] = []

    # hop 1: the best rate is a device right below its UAV (distance = altitude);
    # F shared subcarriers, one device each, so the network uploads ≤ F·R1 bits/slot.
    g1 = cfg.beta0 / cfg.uav_altitude_m ** 2
    r1 = cfg.hop1_bandwidth_hz * math.log2(1.0 + cfg.device_power_w * g1 / cfg.noise_w) * slot
    f = cfg.hop1_subcarriers
    if hop1_slot_packing:
        # a served device occupies one whole subcarrier-slot however little it sends,
        # so count work in subcarrier-slots: each task needs ≥ ⌈D/R1⌉ of the F per slot.
        stages.append(StageBound(
            "upload", "subcarrier-slot", 1.0,
            float(stage_slots(d_lo, r1)), _mean_ceil_uniform(d_lo, d_hi, r1),
            float(stage_slots(d_hi, r1)), stage_slots(d_lo, r1), float(f),
            f / _mean_ceil_uniform(d_lo, d_hi, r1)))
    else:
        stages.append(StageBound("upload", "bit", r1, d_lo, d_mean, d_hi, stage_slots(d_lo, r1),
                                 f * r1, _tasks_per_slot(f * r1, d_mean)))

    # UAV compute: one UAV at full CPU does f_UAV·slot cycles per slot; M UAVs in total.
    if cfg.uav_compute:
        r = cfg.uav_cpu_hz * slot
        cap = cfg.num_uavs * r
        stages.append(StageBound("uav_compute", "cycle", r, lam * c_lo, lam * c_mean, lam * c_hi,
                                 stage_slots(lam * c_lo, r), cap,
                                 _tasks_per_slot(cap, lam * c_mean)))
        fwd = (1.0 - lam) + mu * lam
        bs_share = 1.0 - lam
    else:
        fwd, bs_share = 1.0, 1.0

    # hop 2: with Rayleigh fading the gain is unbounded, so neither the per-task
    # rate nor the network rate has a finite bound. Without fading the best gain
    # is a UAV right above the BS, g_max = β0/(h − H)².
    if cfg.fading:
        r2_one, cap2 = INF, INF
    else:
        dz = max(cfg.uav_altitude_m - cfg.bs_height_m, 0.0)
        # the UAVs fly at h, the BS antenna at H; if H ≥ h the closest is still ≥ 0 m —
        # guard the degenerate zero distance by an unbounded rate.
        if dz <= 0.0:
            r2_one, cap2 = INF, INF
        else:
            snr = cfg.uav_power_w * (cfg.beta0 / dz ** 2) / cfg.noise_w
            big_l, b2 = cfg.hop2_subcarriers, cfg.hop2_bandwidth_hz
            # one UAV, no interference: Σ_l B2·log2(1 + p_l·g/σ²) with Σ p_l ≤ P_max is
            # largest for the equal split over all L subcarriers (concavity).
            r2_one = big_l * b2 * math.log2(1.0 + snr / big_l) * slot
            # network: with SIC the sum rate on subcarrier l telescopes to
            # B2·log2(1 + Σ_j p_{j,l}|h_{j,l}|²/σ²) ≤ B2·log2(1 + P_l·g_max/σ²), P_l the
            # total power on l, P_l ≤ noma_users·P_max and Σ_l P_l ≤ M·P_max; by
            # concavity the sum over l is largest at P_l = min(noma_users, M/L)·P_max.
            share = min(float(cfg.noma_users), cfg.num_uavs / big_l)
            cap2 = min(big_l * b2 * math.log2(1.0 + share * snr) * slot, cfg.num_uavs * r2_one)
    w = fwd * d_mean
    stages.append(StageBound("forward", "bit", r2_one, fwd * d_lo, w, fwd * d_hi,
                             stage_slots(fwd * d_lo, r2_one), cap2, _tasks_per_slot(cap2, w)))

    # BS compute: a single task can get at most the whole BS CPU.
    r = cfg.bs_cpu_hz * slot
    w = bs_share * c_mean
    stages.append(StageBound("bs_compute", "cycle", r, bs_share * c_lo, w, bs_share * c_hi,
                             stage_slots(bs_share * c_lo, r), r, _tasks_per_slot(r, w)))
    return stages


def lower_bound(cfg: EnvConfig, *, hop1_slot_packing: bool = False) -> LowerBound:
    """The lower bound of SPEC §11 with its breakdown (see :class:`LowerBound`).

    Args:
        cfg: environment configuration.
        hop1_slot_packing: count hop-1 capacity in subcarrier-slots (F per slot, each
            task needing ≥ ⌈D/R1⌉ of them) instead of bits (F·R1 per slot). Both are
            valid; packing is tighter when tasks do not fill a subcarrier-slot. The
            default follows SPEC §11 (bits).

    Examples:
        >>> lb = lower_bound(EnvConfig())
        >>> lb.S, lb.binding, round(lb.bound, 3)
        (4, 'uav_compute', 6.834)
    """
    stages = tuple(_stages(cfg, hop1_slot_packing=hop1_slot_packing))
    big_s = sum(s.slots for s in stages)
    binding = min(stages, key=lambda s: s.tasks_per_slot)
    lam = binding.tasks_per_slot
    k = cfg.num_devices
    q = max(float(big_s), k / lam)
    regime = "latency" if q <= big_s else "throughput"
    return LowerBound(k, stages, big_s, lam, binding.name, q, regime, sawtooth_bound(q, big_s))


def lower_bound_bs_aoi(cfg: EnvConfig, *, hop1_slot_packing: bool = False) -> float:
    """Long-run mean BS AoI (slots) that no policy goes below: φ(max(S, K/Λ)) (SPEC §11).

    See :func:`lower_bound` for ``hop1_slot_packing`` and the breakdown.
    """
    return lower_bound(cfg, hop1_slot_packing=hop1_slot_packing).bound


# --------------------------------------------------------------------------- finite horizon
def finite_schedule_minimum(episode_slots: int, min_slots: int) -> np.ndarray:
    """Least Σ_{τ=1..T} A(τ) of one device over a T-slot episode, per delivery count.

    Exact dynamic programme over all closed-loop schedules that start at reset
    (age 0, first task generated at 0) and give every task a system time ≥ S:
    entry c is the minimum for exactly c deliveries at instants ≤ T (``inf`` if
    impossible). This is what a finite episode allows, without any steady state.

    Args:
        episode_slots: T, reported values A(1) … A(T).
        min_slots: S ≥ 1.

    Returns:
        float array of length ⌊T/S⌋ + 1.

    Cost grows like T⁴/S (≈ 0.1 s for T = 100, 4 s for T = 400).
    """
    big_t, big_s = int(episode_slots), int(min_slots)
    if big_t < 1 or big_s < 1:
        raise ValueError("need episode_slots ≥ 1 and min_slots ≥ 1")
    cmax = big_t // big_s
    # best[g, y, c]: least area over τ ∈ [1, g−1] with a task generated at instant g,
    # age y at g (the system time of the task just delivered) and c deliveries so far.
    best = np.full((big_t + 1, big_t + 1, cmax + 1), np.inf)
    best[0, 0, 0] = 0.0
    ages = np.arange(big_t + 1, dtype=float)[:, None]
    out = np.full(cmax + 1, np.inf)

    def tri(n: int) -> float:
        return n * (n + 1) / 2.0

    for g in range(big_t + 1):
        row = best[g]
        if not np.isfinite(row).any():
            continue
        lo = max(g, 1)
        # the task generated at g is delivered at instant g + Y ≤ T ...
        for y in range(big_s, big_t - g + 1):
            end = g + y
            n = end - lo
            # Σ over τ ∈ [lo, end−1] of (age + τ − g)
            const = tri(y - 1) - tri(lo - g - 1)
            cand = (row[:, :-1] + n * ages).min(axis=0) + const
            np.minimum(best[end, y, 1:], cand, out=best[end, y, 1:])
        # ... or after T (the episode ends while it is in flight)
        n = big_t - lo + 1
        const = tri(big_t - g) - tri(lo - g - 1)
        np.minimum(out, (row + n * ages).min(axis=0) + const, out=out)
    return out


def _lower_hull_eval(values: np.ndarray, x: float) -> float:
    """Greatest convex minorant of points (c, values[c]) evaluated at real x."""
    pts = [(float(c), float(v)) for c, v in enumerate(values) if np.isfinite(v)]
    hull: list[tuple[float, float]] = []
    for p in pts:
        while len(hull) >= 2:
            (x1, y1), (x2, y2) = hull[-2], hull[-1]
            if (y2 - y1) * (p[0] - x1) >= (p[1] - y1) * (x2 - x1):
                hull.pop()
            else:
                break
        hull.append(p)
    x = min(max(x, hull[0][0]), hull[-1][0])
    for (x1, y1), (x2, y2) in zip(hull, hull[1:]):
        if x <= x2:
            return y1 + (y2 - y1) * (x - x1) / (x2 - x1)
    return hull[-1][1]


def finite_horizon_bound_bs_aoi(cfg: EnvConfig, *, hop1_slot_packing: bool = False) -> float:
    """Lower bound on E[mean BS AoI] over one T-slot episode from reset (slots).

    Weaker than :func:`lower_bound_bs_aoi` but valid for a finite episode:

    * per device, Σ_τ A(τ) ≥ G(n), the exact finite-episode minimum
      (:func:`finite_schedule_minimum`) for n deliveries, made non-increasing and
      replaced by its convex minorant Ǧ so that Jensen applies across devices and
      across the randomness of an episode;
    * the expected total deliveries E[Σ_k n_k] ≤ min over stages of
      (capacity·(T − S + S_s) + K·max_work)/mean_work — a delivered task did its
      stage-s work in the T − S + S_s slots that lie ≥ (slots before s) after reset
      and ≥ (slots after s) before the end, and Wald's identity on the tasks each
      device generated costs at most one largest task per device.

    The bound is E[(1/KT) Σ_k Σ_τ A_k(τ)] ≥ Ǧ(min(n̄, ⌊T/S⌋))/T with n̄ that budget / K.
    """
    lb = lower_bound(cfg, hop1_slot_packing=hop1_slot_packing)
    big_t, k = cfg.episode_slots, cfg.num_devices
    g = finite_schedule_minimum(big_t, lb.S)
    g = np.minimum.accumulate(g)
    budget = INF
    for s in lb.stages:
        if math.isinf(s.capacity) or s.mean_work <= 0.0:
            continue
        slots = max(big_t - lb.S + s.slots, 0)
        budget = min(budget, (s.capacity * slots + k * s.max_work) / s.mean_work)
    per_device = min(budget / k, float(len(g) - 1))
    return _lower_hull_eval(g, per_device) / big_t

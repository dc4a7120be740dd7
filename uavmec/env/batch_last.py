"""The fast mode's slot: SPEC §3–§9 transcribed with the batch as the *last* dimension.

:meth:`TwoHopAoIEnv.simulate_slot` and :meth:`~TwoHopAoIEnv.observe_tensors` keep the
batch first (``[*B, M, K]``), which is what a reader checks against SPEC and what the
eager mode runs. Compiled, that layout makes the C++ loops the compiler emits
vectorise over K = 15, M = 5, L = 3 or the 2 of a position (16-wide vectors, mostly
masked) with scalar code between them: the step was compute-bound at 5 % of the
machine's memory bandwidth (docs/performance.md). Here every per-environment quantity
is ``[M, K, N]``, ``[K, N]``, ``[M, L, N]`` … with the N flattened environments the
contiguous, vectorised dimension; positions are split into their x and y components.
The env lays the state, actions and slot randomness out batch-last (same shapes,
other strides) before the compiled call, and the graph writes every output back in
the batch-first layout, so users see the tensors and values of the eager env. Masks
are float 0/1 tensors, not bool: the compiler's CPU code stores a bool tensor ≈ 80×
slower than a float one. Measured: the compiled slot 35.8 vs 64.1 ms per B = 4096
step, the fast mode 1.35–1.47× the batch-first compiled slot (docs/performance.md).

This is a second implementation of the slot: ``tests/test_env_batch_last.py`` holds it
equal to the batch-first one (eager, every scenario family of the sweeps: K, F, L,
NOMA/OFDMA, relay-only, fading off, rewards, shaping, low-precision observations),
and ``tests/test_env_fast.py`` the compiled mode to the eager env. A change to the
model is made in both. Same argument names as the batch-first functions, same
operation order where the rounding of a float could differ.
"""

from __future__ import annotations

import torch
from torch import Tensor

from uavmec.env.config import FINISH_TOL, KB_BITS, EnvConfig
from uavmec.env.observations import hop1_rate_ref, hop2_log_ref
from uavmec.env.state import (STAGE_BS_COMPUTE, STAGE_FORWARD, STAGE_UAV_COMPUTE, STAGE_UPLOAD,
                              EnvState)

STATE_FEATURE_DIMS: dict[str, int] = {
    "t": 0, "uav_xy": 2, "uav_vel": 2, "dev_xy": 2, "stage": 1, "remaining": 1,
    "entry_work": 1, "entry_slot": 1, "owner": 1, "data_bits": 1, "cycles": 1, "gen_slot": 1,
    "upload_gen": 1, "deliver_gen": 1, "hop2_gain": 2, "hop2_interference": 2}
"""Trailing (per-environment) dims of each :class:`EnvState` field."""


# ------------------------------------------------------------------ layout
def to_batch_last(x: Tensor, feature_dims: int) -> Tensor:
    """``[*B, *F] -> [*F, N]``, N = prod(B): a transposed view (a copy only if the batch
    dims of ``x`` cannot be merged without one)."""
    flat = x.reshape(-1, *x.shape[x.dim() - feature_dims:])
    return flat.permute(*range(1, feature_dims + 1), 0)


def to_batch_first(x: Tensor, batch: tuple[int, ...], *, contiguous: bool = True) -> Tensor:
    """``[*F, N] -> [*B, *F]``: contiguous (the env's layout), or a view of ``x``."""
    f = x.dim() - 1
    out = x.permute(f, *range(f)).reshape((*batch, *x.shape[:f]))
    return out.contiguous() if contiguous else out


def batch_last_layout(x: Tensor, feature_dims: int) -> Tensor:
    """``x`` stored batch-last (same shape and values): itself if already so, else a copy."""
    bl = to_batch_last(x, feature_dims)
    if bl.is_contiguous():
        return x
    return to_batch_first(bl.contiguous(), tuple(x.shape[:x.dim() - feature_dims]),
                          contiguous=False)


def batch_last_memory(s: EnvState) -> EnvState:
    """``s`` with every field stored batch-last (same shapes and values; strides differ).

    The fast mode keeps its state so: the compiled slot then reads contiguous
    batch-last tensors and returns its new state as views of them, without a copy.
    Fields already so stored are returned as they are.
    """
    return EnvState(**{name: batch_last_layout(getattr(s, name), dims)
                       for name, dims in STATE_FEATURE_DIMS.items()})


def _ids(n: int, like: Tensor, dims: int) -> Tensor:
    """``arange(n)`` shaped ``[n, 1, …]`` with ``dims`` trailing singleton dims."""
    return torch.arange(n, device=like.device).reshape(n, *([1] * dims))


def one_hot(index: Tensor, n: int, dtype: torch.dtype) -> Tensor:
    """``[n, *index.shape]`` float mask, 1 where ``index`` equals the leading position."""
    return (index.unsqueeze(0) == _ids(n, index, index.dim())).to(dtype)


# ------------------------------------------------------------------ masks
# Masks are float 0/1 tensors, combined by * (and), maximum (or), 1 − x (not), amax
# (any): a bool tensor that the compiler stores to memory costs ≈ 25 ns per element on
# this project's CPU (torch 2.13 inductor; a float store ≈ 0.3 ns), see
# docs/performance.md. A comparison is turned into a float mask where it is made;
# comparisons that feed one expression only stay bool (they are never stored).
def mask(condition: Tensor, dtype: torch.dtype) -> Tensor:
    """A comparison as a float 0/1 mask."""
    return condition.to(dtype)


def pick(cond: Tensor, a: Tensor | float, b: Tensor | float) -> Tensor:
    """``where(cond, a, b)`` for a float mask ``cond``."""
    return torch.where(cond > 0, a, b)


# ------------------------------------------------------------------ §1, §9 geometry
def horizontal_distance(ax: Tensor, ay: Tensor, bx: Tensor, by: Tensor) -> Tensor:
    """‖a_i − b_j‖ (m): ``[I, N] × [J, N] → [I, J, N]``."""
    dx, dy = ax.unsqueeze(1) - bx.unsqueeze(0), ay.unsqueeze(1) - by.unsqueeze(0)
    return torch.sqrt(dx * dx + dy * dy)


def move_uavs(ux: Tensor, uy: Tensor, mx: Tensor, my: Tensor, *, max_step: float, area: float,
              min_separation: float) -> tuple[Tensor, Tensor, Tensor]:
    """SPEC §9 step 1 (:func:`uavmec.physics.move_uavs`, M rounds): ``(x, y, blocked)``, ``[M, N]``."""
    dx, dy = mx * max_step, my * max_step
    length = torch.sqrt(dx * dx + dy * dy)
    scale = torch.where(length > max_step, max_step / length.clamp_min(1e-12),
                        torch.ones_like(length))
    px, py = (ux + dx * scale).clamp(0.0, area), (uy + dy * scale).clamp(0.0, area)
    num_uavs = ux.shape[0]
    other = 1.0 - torch.eye(num_uavs, dtype=ux.dtype, device=ux.device).unsqueeze(-1)
    blocked = torch.zeros_like(ux)
    x, y = px, py
    for _ in range(num_uavs):
        close = mask(horizontal_distance(x, y, x, y) < min_separation, ux.dtype)
        blocked = torch.maximum(blocked, (close * other).amax(1))
        x, y = pick(blocked, ux, px), pick(blocked, uy, py)
    return x, y, blocked


# ------------------------------------------------------------------ §4 hop 1
def hop1_rates(ux: Tensor, uy: Tensor, dx: Tensor, dy: Tensor, *, altitude: float,
               beta0: float, power: float, noise: float, bandwidth: float,
               slot: float) -> Tensor:
    """R_{m,k} = B₁ log₂(1 + ρ g_{m,k}/σ²) · slot, g = β₀/(h² + Δx² + Δy²): ``[M, K, N]`` bits."""
    ex, ey = ux.unsqueeze(1) - dx.unsqueeze(0), uy.unsqueeze(1) - dy.unsqueeze(0)
    gain = beta0 / (altitude**2 + (ex * ex + ey * ey))
    return bandwidth * torch.log2(1.0 + power * gain / noise) * slot


def hop1_match(score: Tensor, eligible: Tensor, *, num_subcarriers: int) -> Tensor:
    """Greedy matching (:func:`uavmec.physics.hop1_match`, pairwise): ``[M, K, N] → [K, N]`` long."""
    masked = pick(eligible, score, torch.finfo(score.dtype).min)
    best_score, best_uav = masked.max(dim=0)  # first maximum → lowest UAV index
    has_pair = eligible.amax(dim=0)
    s_j, s_k = best_score.unsqueeze(1), best_score.unsqueeze(0)  # [j, k, N]
    m_j, m_k = best_uav.unsqueeze(1), best_uav.unsqueeze(0)
    k_ids = torch.arange(score.shape[1], device=score.device)
    j_first = (k_ids.reshape(-1, 1) < k_ids.reshape(1, -1)).unsqueeze(-1)  # [j, k, 1]: j < k
    before = (s_j > s_k) | ((s_j == s_k) & ((m_j < m_k) | ((m_j == m_k) & j_first)))
    rank = mask(before, score.dtype).sum(dim=0)
    return torch.where((has_pair > 0) & (rank < num_subcarriers), best_uav,
                       torch.full_like(best_uav, -1))


# ------------------------------------------------------------------ §6 hop 2
def allocate_subcarriers(score: Tensor, holders: Tensor, *, noma_users: int) -> Tensor:
    """ζ_{m,l} (:func:`uavmec.physics.allocate_subcarriers`, pairwise): ``[M, L, N]`` mask."""
    held = holders.unsqueeze(1)
    masked = pick(held, score, torch.finfo(score.dtype).min)
    s_j, s_m = masked.unsqueeze(1), masked.unsqueeze(0)  # [j, m, L, N]
    m_ids = torch.arange(score.shape[0], device=score.device)
    lower = (m_ids.reshape(-1, 1) < m_ids.reshape(1, -1))[..., None, None]  # [j, m]: j < m
    rank = mask((s_j > s_m) | ((s_j == s_m) & lower), score.dtype).sum(dim=0)
    return held * mask(rank < noma_users, score.dtype)


def split_power(total: Tensor, weights: Tensor, alloc: Tensor) -> Tensor:
    """p_{m,l} = P_m w_{m,l} / Σ_allocated w (equal split if all 0), W: ``[M, L, N]``."""
    w = pick(alloc, weights, 0.0)
    w_sum = w.sum(dim=1, keepdim=True)
    n_alloc = alloc.sum(dim=1, keepdim=True)
    equal = alloc / n_alloc.clamp_min(1.0)
    share = torch.where(w_sum > 0, w / w_sum.clamp_min(1e-30), equal)
    return total.unsqueeze(1) * share


def sic_interference(gain: Tensor, power: Tensor, alloc: Tensor) -> Tensor:
    """Σ over allocated weaker j of |h_j|² p_j (W), equal gains: higher index weaker: ``[M, L, N]``."""
    m_ids = torch.arange(gain.shape[0], device=gain.device)
    g_i, g_j = gain.unsqueeze(1), gain.unsqueeze(0)  # [m, j, L, N]
    higher = (m_ids.reshape(1, -1) > m_ids.reshape(-1, 1))[..., None, None]  # [m, j]: j > m
    weaker = mask((g_j < g_i) | ((g_j == g_i) & higher), gain.dtype)
    received = pick(alloc, gain * power, 0.0).unsqueeze(0)
    return (weaker * received).sum(dim=1)


def hop2_rates(gain: Tensor, power: Tensor, alloc: Tensor, interference: Tensor, *,
               noise: float, bandwidth: float, slot: float) -> Tensor:
    """R̃_m = Σ_l B₂ log₂(1 + γ_{m,l}) · slot with the SIC SINR γ: ``[M, N]`` bits."""
    signal = pick(alloc, gain * power, 0.0)
    sinr = signal / (interference + noise)
    return (bandwidth * torch.log2(1.0 + sinr) * slot).sum(dim=1)


# ------------------------------------------------------------------ §3, §5, §7 service
def fifo_service(remaining: Tensor, server: Tensor, order_key: Tensor, capacity: Tensor) -> Tensor:
    """FIFO with carry-over (:func:`uavmec.physics.fifo_service`): ``[K, N]`` work served."""
    queued = server >= 0
    same = ((server.unsqueeze(1) == server.unsqueeze(0)) & queued.unsqueeze(1)
            & queued.unsqueeze(0))
    ahead = same & (order_key.unsqueeze(1) < order_key.unsqueeze(0))  # [j, k, N]: j before k
    work_ahead = (mask(ahead, remaining.dtype) * remaining.unsqueeze(1)).sum(dim=0)
    served = torch.minimum((capacity - work_ahead).clamp_min(0.0), remaining)
    return torch.where(queued, served, torch.zeros_like(served))


def bs_cpu_shares(weights: Tensor, busy: Tensor) -> Tensor:
    """BS CPU fractions (SPEC §7), ∝ u_m among busy UAVs (mask), equal if all 0: ``[M, N]``."""
    w = pick(busy, weights, 0.0)
    total = w.sum(dim=0, keepdim=True)
    n_busy = busy.sum(dim=0, keepdim=True)
    equal = busy / n_busy.clamp_min(1.0)
    return torch.where(total > 0, w / total.clamp_min(1e-30), equal)


def per_uav_sum(values: Tensor, owner: Tensor, stage_mask: Tensor, num_uavs: int) -> Tensor:
    """Σ_k values where ``stage_mask``, grouped by owner UAV: ``[K, N] → [M, N]``."""
    owned = one_hot(owner, num_uavs, values.dtype) * stage_mask.unsqueeze(0)
    return owned.mul(values.unsqueeze(0)).sum(1)


# ------------------------------------------------------------------ the slot
FLAG_KEYS = ("delivered", "collisions", "hop2_alloc")
"""Info entries that are bool in the env's output (float 0/1 masks inside the slot)."""


class BatchLastSlot:
    """One slot and its observation (:meth:`TwoHopAoIEnv._transition`), batch last inside.

    Call with the batch-first state, actions and slot randomness (any strides); returns
    the batch-first ``(state, info, flat)`` of ``_transition``. The inputs are first
    stored batch-last (:func:`batch_last_memory`, :func:`batch_last_layout`: a no-op
    for a field already so stored, as the state this call returns is but for
    ``uav_vel``, which the compiled graph returns inside a larger buffer: one
    ``[*B, M, 2]`` copy per step), so that the pure
    part reads contiguous rows of environments and, compiled, always sees the same
    strides (no recompilation). ``compile=True`` ``torch.compile``s the pure part,
    :meth:`transition`; its flags come out as float masks and are made bool outside the
    compiled graph (bool stores are slow inside it, see the masks section above).
    """

    def __init__(self, cfg: EnvConfig, *, bs_xy: tuple[float, float],
                 obs_dtype: torch.dtype, compile: bool = False) -> None:
        self.cfg = cfg
        self.bs_xy = bs_xy
        self.obs_dtype = obs_dtype
        self._transition = (torch.compile(self.transition, dynamic=False, fullgraph=True)
                            if compile else self.transition)

    def __call__(self, s: EnvState, uav_a: Tensor, bs_a: Tensor,
                 randomness: tuple[Tensor, Tensor]
                 ) -> tuple[EnvState, dict[str, Tensor], dict[str, Tensor]]:
        state, info, flat = self._transition(
            batch_last_memory(s), batch_last_layout(uav_a, 2), batch_last_layout(bs_a, 2),
            tuple(batch_last_layout(x, 2) for x in randomness))
        for key in FLAG_KEYS:
            info[key] = flat[f"info.{key}"] = info[key] > 0
        flat["truncated"] = flat["truncated"] > 0
        return state, info, flat

    def transition(self, s: EnvState, uav_a: Tensor, bs_a: Tensor,
                   randomness: tuple[Tensor, Tensor]
                   ) -> tuple[EnvState, dict[str, Tensor], dict[str, Tensor]]:
        """The pure part: layout in, :meth:`slot`, layout out (flags as float masks)."""
        batch = tuple(s.t.shape)
        sl = {name: to_batch_last(getattr(s, name), dims)
              for name, dims in STATE_FEATURE_DIMS.items()}
        fade_u, task_u = (to_batch_last(x, 2) for x in randomness)
        new, info, flat = self.slot(sl, to_batch_last(uav_a, 2), to_batch_last(bs_a, 2),
                                    fade_u, task_u)
        state = EnvState(**{name: to_batch_first(v, batch, contiguous=False)
                            for name, v in new.items()})
        info = {key: to_batch_first(v, batch) for key, v in info.items()}
        out = {f"info.{key}": v for key, v in info.items()}  # the order of observe_tensors
        out.update({"info.aoi_uav": to_batch_first(flat.pop("info.aoi_uav"), batch),
                    "info.aoi_bs": to_batch_first(flat.pop("info.aoi_bs"), batch),
                    **{f"info.{key}": to_batch_first(new[name], batch)
                       for key, name in (("uav_pos", "uav_xy"), ("dev_pos", "dev_xy"),
                                         ("stage", "stage"), ("owner", "owner"))}})
        out.update({key: to_batch_first(v, batch) for key, v in flat.items()
                    if not key.startswith("info.")})
        return state, info, out

    def slot(self, s: dict[str, Tensor], uav_a: Tensor, bs_a: Tensor, fade_u: Tensor,
             task_u: Tensor) -> tuple[dict[str, Tensor], dict[str, Tensor], dict[str, Tensor]]:
        """SPEC §9 "Order of one step" on batch-last tensors (``simulate_slot`` step by step)."""
        c = self.cfg
        m, k, l_ = c.num_uavs, c.num_devices, c.hop2_subcarriers
        uav_a = uav_a.clamp(-1.0, 1.0)  # [M, A, N]
        bs_a = bs_a.clamp(-1.0, 1.0)  # [1, A_BS, N]
        f32 = uav_a.dtype
        uav_score = uav_a[:, 2:2 + k]
        power_frac = (uav_a[:, 2 + k] + 1.0) / 2.0
        weights = (uav_a[:, 3 + k:3 + k + l_] + 1.0) / 2.0
        cpu_frac = (uav_a[:, 3 + k + l_] + 1.0) / 2.0
        bs_score = bs_a[0, :m * l_].reshape(m, l_, -1)
        bs_weight = (bs_a[0, m * l_:] + 1.0) / 2.0
        old_x, old_y = s["uav_xy"][:, 0], s["uav_xy"][:, 1]
        dev_x, dev_y = s["dev_xy"][:, 0], s["dev_xy"][:, 1]
        stage, owner = s["stage"], s["owner"]  # [K, N] long
        owner_hot = one_hot(owner, m, f32)  # [M, K, N]
        in_stage = [mask(stage == i, f32) for i in range(4)]  # [K, N] each

        # 1. move the UAVs
        ux, uy, blocked = move_uavs(old_x, old_y, uav_a[:, 0], uav_a[:, 1],
                                    max_step=c.max_step_m, area=c.area_m,
                                    min_separation=c.min_separation_m)
        uav_xy = torch.stack([ux, uy], dim=1)
        uav_vel = (uav_xy - s["uav_xy"]) / c.max_step_m

        # 2. hop-1 eligibility and matching with the new positions
        rate1 = hop1_rates(ux, uy, dev_x, dev_y, altitude=c.uav_altitude_m, beta0=c.beta0,
                           power=c.device_power_w, noise=c.noise_w,
                           bandwidth=c.hop1_bandwidth_hz, slot=c.slot_s)
        dist1 = horizontal_distance(ux, uy, dev_x, dev_y)  # [M, K, N]
        covered = mask(dist1 <= c.coverage_radius_m, f32)
        lock_ok = torch.maximum(mask(owner < 0, f32).unsqueeze(0), owner_hot)
        eligible = in_stage[STAGE_UPLOAD].unsqueeze(0) * covered * lock_ok
        hop1_uav = hop1_match(uav_score, eligible, num_subcarriers=c.hop1_subcarriers)
        served1 = hop1_uav >= 0
        rate_dev = torch.gather(rate1, 0, hop1_uav.clamp_min(0).unsqueeze(0)).squeeze(0)
        new_owner = torch.where(served1, hop1_uav, owner)

        # 3. hop-2 allocation, fading, power split, SINR and rates
        holders = (owner_hot * in_stage[STAGE_FORWARD].unsqueeze(0)).amax(1)
        alloc = allocate_subcarriers(bs_score, holders, noma_users=c.noma_users)
        fade = -torch.log1p(-fade_u) if c.fading else torch.ones_like(fade_u)
        bx = torch.tensor(self.bs_xy[0], dtype=ux.dtype, device=ux.device)
        by = torch.tensor(self.bs_xy[1], dtype=ux.dtype, device=ux.device)
        ex, ey = ux - bx, uy - by
        dist2 = torch.sqrt((ex**2 + ey**2) + (c.uav_altitude_m - c.bs_height_m) ** 2)
        gain2 = c.beta0 / dist2.pow(2).unsqueeze(1) * fade  # [M, L, N]
        power2 = split_power(power_frac * c.uav_power_w, weights, alloc)
        interference = sic_interference(gain2, power2, alloc)
        bits2 = hop2_rates(gain2, power2, alloc, interference, noise=c.noise_w,
                           bandwidth=c.hop2_bandwidth_hz, slot=c.slot_s)

        # 4. every stage serves its queue as it stood at the start of the slot
        busy3 = (owner_hot * in_stage[STAGE_BS_COMPUTE].unsqueeze(0)).amax(1)
        bs_share = bs_cpu_shares(bs_weight, busy3)
        cap_uav = (cpu_frac * c.uav_cpu_hz * c.slot_s if c.uav_compute
                   else torch.zeros_like(cpu_frac))
        cap = torch.stack([torch.zeros_like(bits2), cap_uav, bits2,
                           bs_share * c.bs_cpu_hz * c.slot_s], dim=1)  # [M, stage, N]
        queued = (stage != STAGE_UPLOAD) & (owner >= 0)
        server = torch.where(queued, owner * 4 + stage, torch.full_like(owner, -1))
        cap_task = torch.gather(cap.flatten(0, 1), 0, server.clamp_min(0))
        order_key = s["entry_slot"] * k + _ids(k, owner, 1)
        served = fifo_service(s["remaining"], server, order_key, cap_task)
        served = torch.where(served1, torch.minimum(rate_dev, s["remaining"]), served)
        remaining = s["remaining"] - served

        # 5. transitions at the slot boundary
        finished = mask(remaining <= FINISH_TOL * s["entry_work"], f32)
        next_slot = s["t"] + 1  # [N]
        uploaded = finished * in_stage[STAGE_UPLOAD]
        delivered = finished * in_stage[STAGE_BS_COMPUTE]
        lam, mu = c.offload_ratio, c.output_ratio
        data_bits, cycles = s["data_bits"], s["cycles"]
        if c.uav_compute:
            after_upload = STAGE_UAV_COMPUTE
            fwd_bits = (1.0 - lam) * data_bits + mu * lam * data_bits
            bs_cycles = (1.0 - lam) * cycles
        else:
            after_upload = STAGE_FORWARD
            fwd_bits, bs_cycles = data_bits, cycles
        new_stage = torch.where(stage == STAGE_UPLOAD, torch.full_like(stage, after_upload),
                                stage + 1)
        work_of_next = torch.stack([data_bits, lam * cycles, fwd_bits, bs_cycles], dim=0)
        next_work = torch.gather(work_of_next, 0, new_stage.clamp_max(3).unsqueeze(0)).squeeze(0)
        stage_n = pick(finished, new_stage, stage)
        entry_work = pick(finished, next_work, s["entry_work"])
        remaining = pick(finished, next_work, remaining)
        entry_slot = pick(finished, next_slot.unsqueeze(0), s["entry_slot"])
        upload_gen = pick(uploaded, s["gen_slot"], s["upload_gen"])
        deliver_gen = pick(delivered, s["gen_slot"], s["deliver_gen"])
        (d_lo, d_hi), (c_lo, c_hi) = c.task_data_kb, c.task_cycles
        new_data = d_lo * KB_BITS + (d_hi - d_lo) * KB_BITS * task_u[:, 0]
        new_cycles = c_lo + (c_hi - c_lo) * task_u[:, 1]
        new_state = {
            "t": next_slot, "uav_xy": uav_xy, "uav_vel": uav_vel, "dev_xy": s["dev_xy"],
            "stage": pick(delivered, torch.zeros_like(stage_n), stage_n),
            "remaining": pick(delivered, new_data, remaining),
            "entry_work": pick(delivered, new_data, entry_work),
            "entry_slot": entry_slot,
            "owner": pick(delivered, torch.full_like(new_owner, -1), new_owner),
            "data_bits": pick(delivered, new_data, data_bits),
            "cycles": pick(delivered, new_cycles, cycles),
            "gen_slot": pick(delivered, next_slot.unsqueeze(0), s["gen_slot"]),
            "upload_gen": upload_gen, "deliver_gen": deliver_gen,
            "hop2_gain": gain2, "hop2_interference": interference}
        n = new_state
        b1, b2, b3 = (per_uav_sum(n["remaining"], n["owner"], mask(n["stage"] == i, f32), m)
                      for i in (STAGE_UAV_COMPUTE, STAGE_FORWARD, STAGE_BS_COMPUTE))
        info = {"delivered": delivered, "collisions": blocked, "hop1_uav": hop1_uav,
                "hop2_alloc": alloc, "hop2_power_w": power2, "hop2_bits": bits2,
                "uav_backlog_cycles": b1, "hop2_backlog_bits": b2, "bs_backlog_cycles": b3}
        flat = self.observe(n, info, rate1=rate1, dist1=dist1, blocked=blocked)
        if c.shaping != "none":
            f = (c.shaping_gamma * self._potential(dist1)
                 - self._potential(horizontal_distance(old_x, old_y, dev_x, dev_y)))
            flat["uav.reward"] = flat["uav.reward"] + f
            flat["bs.reward"] = flat["bs.reward"] + f
        flat["truncated"] = mask(next_slot >= c.episode_slots, f32).unsqueeze(0)
        return new_state, info, flat

    def _potential(self, dist: Tensor) -> Tensor:
        """Φ(s) of :func:`uavmec.env.shaping.coverage_potential` from ``[M, K, N]`` distances: ``[N]``."""
        c = self.cfg
        return -c.shaping_scale * dist.amin(0).mean(0) / c.coverage_radius_m

    # ------------------------------------------------------------------ §9 observations
    def observe(self, s: dict[str, Tensor], info: dict[str, Tensor], *, rate1: Tensor,
                dist1: Tensor, blocked: Tensor) -> dict[str, Tensor]:
        """Observations, state and rewards of the new state (``observe_tensors``), batch last.

        ``rate1`` and ``dist1``: hop-1 rates and UAV–device distances at the new positions.
        """
        c = self.cfg
        m, k = c.num_uavs, c.num_devices
        dtype = s["uav_xy"].dtype
        f32 = s["uav_xy"].dtype
        n_env = s["t"].shape[0]
        t = s["t"].to(dtype).unsqueeze(0)
        aoi_uav = t - s["upload_gen"].to(dtype)  # [K, N]
        aoi_bs = t - s["deliver_gen"].to(dtype)
        stage, owner = s["stage"], s["owner"]
        uav_xy, dev_xy = s["uav_xy"], s["dev_xy"]  # [M, 2, N], [K, 2, N]
        t_frac = (s["t"].to(dtype) / c.episode_slots).unsqueeze(0)  # [1, N]
        owner_hot = one_hot(owner, m, f32)
        stage0 = mask(stage == 0, f32)

        def per_uav(x: Tensor) -> Tensor:  # [F, N] shared → [M, F, N]
            return x.unsqueeze(0).expand(m, *x.shape)

        rel = (dev_xy.unsqueeze(0) - uav_xy.unsqueeze(1)) / c.area_m  # [M, K, 2, N]
        uav_obs = torch.cat([
            per_uav(aoi_uav / c.obs_aoi_scale_slots),
            rate1 / hop1_rate_ref(c),
            rel.reshape(m, 2 * k, n_env),
            per_uav(stage0),
            owner_hot * stage0.unsqueeze(0),
            per_uav(pick(stage0, s["remaining"] / s["data_bits"], 0.0)),
            mask(dist1 <= c.coverage_radius_m, f32),
            uav_xy / c.area_m,
            s["uav_vel"],
            per_uav(uav_xy.reshape(2 * m, n_env) / c.area_m),
            per_uav(t_frac),
        ], dim=1)  # [M, O_U, N]
        ref = hop2_log_ref(c)
        gain = torch.log2(1.0 + c.uav_power_w * s["hop2_gain"] / c.noise_w) / ref
        interf = torch.log2(1.0 + s["hop2_interference"] / c.noise_w) / ref
        mean_c = 0.5 * (c.task_cycles[0] + c.task_cycles[1])
        mean_d = 0.5 * (c.task_data_kb[0] + c.task_data_kb[1]) * KB_BITS
        bs_tail = torch.cat([
            gain.reshape(-1, n_env), interf.reshape(-1, n_env),
            info["uav_backlog_cycles"] / mean_c, info["hop2_backlog_bits"] / mean_d,
            info["bs_backlog_cycles"] / mean_c, t_frac], dim=0)
        bs_obs = torch.cat([aoi_bs / c.obs_aoi_scale_slots, bs_tail], dim=0)  # [O_B, N]
        stage_hot = one_hot(stage, 4, f32)
        state = torch.cat([
            aoi_uav / c.obs_aoi_scale_slots,
            aoi_bs / c.obs_aoi_scale_slots,
            dev_xy.reshape(2 * k, n_env) / c.area_m,
            stage_hot.reshape(4 * k, n_env),
            s["remaining"] / s["entry_work"].clamp_min(1e-30),
            owner_hot.reshape(m * k, n_env),
            uav_xy.reshape(2 * m, n_env) / c.area_m,
            s["uav_vel"].reshape(2 * m, n_env),
            bs_tail,
        ], dim=0)  # [S, N]
        out = {f"info.{key}": v for key, v in info.items()}
        out.update({"info.aoi_uav": aoi_uav, "info.aoi_bs": aoi_bs,
                    "uav.observation": uav_obs.to(self.obs_dtype),
                    "bs.observation": bs_obs.unsqueeze(0).to(self.obs_dtype),
                    "state": state.to(self.obs_dtype)})
        out["uav.reward"], out["bs.reward"] = self.rewards(aoi_uav, aoi_bs, dist1, blocked)
        return out

    def rewards(self, aoi_uav: Tensor, aoi_bs: Tensor, dist1: Tensor, blocked: Tensor
                ) -> tuple[Tensor, Tensor]:
        """UAV ``[M, 1, N]`` and BS ``[1, 1, N]`` rewards (:meth:`TwoHopAoIEnv.rewards`)."""
        c = self.cfg
        scale = 1.0 / c.reward_scale_slots
        all_mean = aoi_uav.mean(0, keepdim=True).expand(c.num_uavs, aoi_uav.shape[-1])
        if c.uav_reward == "team":
            mean = all_mean
        else:
            near = dist1.argmin(dim=0)  # [K, N], ties to the lowest UAV index
            member = one_hot(near, c.num_uavs, aoi_uav.dtype)
            count = member.sum(1)
            own_mean = (member * aoi_uav.unsqueeze(0)).sum(1) / count.clamp_min(1.0)
            mean = torch.where(count > 0, own_mean, all_mean)
        r_uav = -scale * mean - c.collision_penalty * blocked
        r_bs = -scale * aoi_bs.mean(0, keepdim=True)
        return r_uav.unsqueeze(1), r_bs.unsqueeze(0)


__all__ = ["BatchLastSlot", "FLAG_KEYS", "STATE_FEATURE_DIMS", "batch_last_layout",
           "batch_last_memory", "to_batch_first", "to_batch_last"]

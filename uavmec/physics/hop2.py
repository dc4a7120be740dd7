"""Hop 2, UAVs → BS over PD-NOMA with SIC, or OFDMA (SPEC §6).

Shapes: ``[*B, M, L]`` for per-(UAV, subcarrier) quantities.
"""

from __future__ import annotations

import torch
from torch import Tensor


def uav_bs_distance(uav_xy: Tensor, *, altitude: float, bs_xy: tuple[float, float],
                    bs_height: float) -> Tensor:
    """3-D UAV–BS distance d_m (m): ``[*B, M]``."""
    bs = torch.tensor(bs_xy, dtype=uav_xy.dtype, device=uav_xy.device)
    horiz2 = ((uav_xy - bs) ** 2).sum(dim=-1)
    return torch.sqrt(horiz2 + (altitude - bs_height) ** 2)


def channel_gain(distance: Tensor, fading: Tensor, *, beta0: float) -> Tensor:
    """|h_{m,l}|² = β₀ / d_m² · X_{m,l}: ``[*B, M] × [*B, M, L] → [*B, M, L]``."""
    return beta0 / distance.pow(2).unsqueeze(-1) * fading


def allocate_subcarriers(score: Tensor, holders: Tensor, *, noma_users: int) -> Tensor:
    """ζ_{m,l}: on each subcarrier the ``noma_users`` best-scored holders (SPEC §6).

    Only UAVs holding a stage-2 task (``holders [*B, M]``) compete; ranking is by
    the BS score descending, ties to the lower UAV index (stable sort). Power
    weights play no part.

    Args:
        score: ``[*B, M, L]`` BS scores.
        holders: ``[*B, M]`` bool.

    Returns:
        ``[*B, M, L]`` bool allocation.
    """
    neg_inf = torch.finfo(score.dtype).min
    masked = torch.where(holders.unsqueeze(-1), score, torch.full_like(score, neg_inf))
    order = torch.sort(masked, dim=-2, descending=True, stable=True).indices
    rank = torch.empty_like(order)
    ar = torch.arange(order.shape[-2], device=order.device).unsqueeze(-1).expand_as(order)
    rank.scatter_(-2, order, ar.contiguous())
    return holders.unsqueeze(-1) & (rank < noma_users)


def split_power(total: Tensor, weights: Tensor, alloc: Tensor) -> Tensor:
    """p_{m,l} = P_m · w_{m,l} / Σ_{allocated l'} w_{m,l'}; equal split if all are 0 (W).

    Args:
        total: ``[*B, M]`` P_m = e_m · P_max (W).
        weights: ``[*B, M, L]`` in [0, 1].
        alloc: ``[*B, M, L]`` bool.
    """
    w = torch.where(alloc, weights, torch.zeros_like(weights))
    w_sum = w.sum(dim=-1, keepdim=True)
    n_alloc = alloc.sum(dim=-1, keepdim=True).to(weights.dtype)
    equal = alloc.to(weights.dtype) / n_alloc.clamp_min(1.0)
    share = torch.where(w_sum > 0, w / w_sum.clamp_min(1e-30), equal)
    return total.unsqueeze(-1) * share


def sic_interference(gain: Tensor, power: Tensor, alloc: Tensor) -> Tensor:
    """Interference Σ_{weaker j} |h_j|² p_j seen by each UAV after SIC (W): ``[*B, M, L]``.

    The BS decodes each subcarrier in descending order of |h|², so UAV m is
    interfered by the allocated UAVs with a weaker channel; equal gains: the
    higher index counts as weaker. Each interferer uses its own power (SPEC §6,
    resolving the paper's typo).
    """
    num_uavs = gain.shape[-2]
    idx = torch.arange(num_uavs, device=gain.device)
    # weaker[..., m, j, l]: UAV j is weaker than UAV m on subcarrier l
    g_i = gain.unsqueeze(-2)  # [*B, M, 1, L] -> index m
    g_j = gain.unsqueeze(-3)  # [*B, 1, M, L] -> index j
    higher = (idx.view(1, -1) > idx.view(-1, 1)).unsqueeze(-1)  # [M(m), M(j), 1]: j > m
    weaker = (g_j < g_i) | ((g_j == g_i) & higher)
    received = torch.where(alloc, gain * power, torch.zeros_like(gain)).unsqueeze(-3)
    return (weaker.to(gain.dtype) * received).sum(dim=-2)


def hop2_rates(gain: Tensor, power: Tensor, alloc: Tensor, *, noise: float, bandwidth: float,
               slot: float) -> tuple[Tensor, Tensor]:
    """Uplink SIC SINR and rate of every UAV (SPEC §6).

    γ_{m,l} = |h_{m,l}|² p_{m,l} / (Σ_{weaker allocated j} |h_{j,l}|² p_{j,l} + σ²),
    R̃_m = Σ_l B₂ · log₂(1 + γ_{m,l}) · slot.

    Args:
        gain: ``[*B, M, L]`` |h|² (linear).
        power: ``[*B, M, L]`` transmit power (W).
        alloc: ``[*B, M, L]`` bool ζ.
        noise: σ² (W); bandwidth: B₂ (Hz); slot: s.

    Returns:
        ``(sinr [*B, M, L], bits_per_slot [*B, M])``; unallocated pairs have SINR 0.
    """
    alloc = alloc.to(torch.bool)
    interference = sic_interference(gain, power, alloc)
    signal = torch.where(alloc, gain * power, torch.zeros_like(gain))
    sinr = signal / (interference + noise)
    bits = (bandwidth * torch.log2(1.0 + sinr) * slot).sum(dim=-1)
    return sinr, bits

"""Hop 1, devices → UAVs over OFDMA (SPEC §4): LoS gain, rate, greedy matching."""

from __future__ import annotations

import torch
from torch import Tensor


def los_gain(uav_xy: Tensor, dev_xy: Tensor, *, altitude: float, beta0: float) -> Tensor:
    """Line-of-sight power gain g_{m,k} = β₀ / (h² + Δx² + Δy²): ``[*B, M, K]`` (linear)."""
    diff = uav_xy.unsqueeze(-2) - dev_xy.unsqueeze(-3)
    return beta0 / (altitude**2 + (diff**2).sum(dim=-1))


def hop1_rates(uav_xy: Tensor, dev_xy: Tensor, *, altitude: float, beta0: float, power: float,
               noise: float, bandwidth: float, slot: float) -> tuple[Tensor, Tensor]:
    """Gain and rate of every (UAV, device) pair on one hop-1 subcarrier (SPEC §4).

    Args:
        uav_xy: ``[*B, M, 2]`` UAV horizontal positions (m).
        dev_xy: ``[*B, K, 2]`` device positions (m).
        altitude: UAV altitude h (m); beta0: gain at 1 m; power: device power ρ (W);
        noise: σ² (W); bandwidth: B₁ (Hz); slot: slot length (s).

    Returns:
        ``(gain [*B, M, K], bits_per_slot [*B, M, K])`` with
        R_{m,k} = B₁ · log₂(1 + ρ g_{m,k} / σ²) · slot.
    """
    gain = los_gain(uav_xy, dev_xy, altitude=altitude, beta0=beta0)
    bits = bandwidth * torch.log2(1.0 + power * gain / noise) * slot
    return gain, bits


def hop1_match(score: Tensor, eligible: Tensor, *, num_subcarriers: int) -> Tensor:
    """Greedy matching of devices to UAVs on F shared subcarriers (SPEC §4).

    Eligible pairs are ranked by UAV m's score for device k, descending, ties by
    lower UAV then lower device index; walking that list, a pair is taken while
    its device is unassigned and fewer than F pairs are taken. Equivalently: each
    device's best eligible UAV by ``(−score, m)``, then the F best devices by
    ``(−score, m, k)`` — implemented with stable sorts so the tie rules hold.

    Args:
        score: ``[*B, M, K]`` priorities (any real).
        eligible: ``[*B, M, K]`` bool.
        num_subcarriers: F.

    Returns:
        ``[*B, K]`` long: the UAV serving each device this slot, −1 if none.
    """
    neg_inf = torch.finfo(score.dtype).min
    masked = torch.where(eligible, score, torch.full_like(score, neg_inf))
    best_score, best_uav = masked.max(dim=-2)  # first maximum → lowest UAV index
    has_pair = eligible.any(dim=-2)
    # Lexicographic order (−score, m, k): stable sort by m, then stable sort by −score;
    # the initial order is by k.
    order = torch.sort(best_uav, dim=-1, stable=True).indices
    s_sorted = torch.gather(best_score, -1, order)
    order = torch.gather(order, -1, torch.sort(s_sorted, dim=-1, descending=True,
                                               stable=True).indices)
    rank = torch.empty_like(order)
    rank.scatter_(-1, order, torch.arange(order.shape[-1], device=order.device)
                  .expand_as(order).contiguous())
    # Devices without an eligible pair carry −inf and sort last, so rank < F is
    # only reachable by devices with a pair unless fewer than F have one.
    chosen = has_pair & (rank < num_subcarriers)
    return torch.where(chosen, best_uav, torch.full_like(best_uav, -1))

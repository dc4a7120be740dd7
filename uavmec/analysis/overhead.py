"""Communication overhead of MADDPG and FRL, the paper's table (SPEC §12).

With 16-bit floats:

* MADDPG exchanges observations so that every centralised critic sees the joint
  state: 16·(M−1)·s_U + 16·M·S bits per environment step (s_U the UAV
  observation size, S the global state size);
* FRL exchanges actor parameters with the aggregator: 16·P_π + 16·M·P_π bits per
  aggregation round, P_π the parameter count of one UAV actor **(resolved: the
  paper writes L_π, the number of layers, which cannot be an overhead)**.
"""

from __future__ import annotations

from typing import Mapping, Sequence

from uavmec.env.config import EnvConfig

__all__ = ["BITS_PER_FLOAT", "mlp_param_count", "overhead_bits", "overhead_markdown"]

BITS_PER_FLOAT = 16
"""Bits per exchanged number (half precision), as in the paper's table."""


def mlp_param_count(sizes: Sequence[int]) -> int:
    """Weights + biases of a fully connected net with layer widths ``sizes`` (in → … → out)."""
    sizes = [int(s) for s in sizes]
    if len(sizes) < 2 or any(s < 1 for s in sizes):
        raise ValueError(f"need ≥ 2 positive layer sizes, got {sizes}")
    return sum(a * b + b for a, b in zip(sizes[:-1], sizes[1:]))


def overhead_bits(cfg: EnvConfig, *, actor_hidden: Sequence[int]) -> dict[str, int]:
    """Overhead of both algorithms for the configured sizes (SPEC §12).

    Args:
        cfg: environment configuration (gives M, s_U = ``cfg.uav_obs_dim``,
            S = ``cfg.state_dim`` and the UAV action size).
        actor_hidden: hidden widths of one UAV actor MLP (e.g. ``(2048, 1024, 512)``).

    Returns:
        ``num_uavs``, ``uav_obs_dim``, ``state_dim``, ``uav_action_dim``,
        ``actor_params`` (P_π), ``maddpg_bits_per_step`` and ``frl_bits_per_round``.

    Examples:
        >>> overhead_bits(EnvConfig(), actor_hidden=(64,))["maddpg_bits_per_step"]
        30720
    """
    m, s_u, s = cfg.num_uavs, cfg.uav_obs_dim, cfg.state_dim
    p = mlp_param_count([s_u, *actor_hidden, cfg.uav_action_dim])
    return {
        "num_uavs": m,
        "uav_obs_dim": s_u,
        "state_dim": s,
        "uav_action_dim": cfg.uav_action_dim,
        "actor_params": p,
        "maddpg_bits_per_step": BITS_PER_FLOAT * (m - 1) * s_u + BITS_PER_FLOAT * m * s,
        "frl_bits_per_round": BITS_PER_FLOAT * p + BITS_PER_FLOAT * m * p,
    }


def overhead_markdown(cfg: EnvConfig, *, actor_presets: Mapping[str, Sequence[int]]) -> str:
    """The overhead table as markdown, one row per actor preset (name → hidden widths)."""
    lines = [
        "| actor preset | hidden | P_π | MADDPG bits / step | FRL bits / round | "
        "FRL round / MADDPG step |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for name, hidden in actor_presets.items():
        o = overhead_bits(cfg, actor_hidden=hidden)
        ratio = o["frl_bits_per_round"] / o["maddpg_bits_per_step"]
        lines.append(
            f"| {name} | {'/'.join(str(h) for h in hidden)} | {o['actor_params']:,} | "
            f"{o['maddpg_bits_per_step']:,} | {o['frl_bits_per_round']:,} | {ratio:,.1f} |"
        )
    o = overhead_bits(cfg, actor_hidden=next(iter(actor_presets.values()), ()))
    lines.append("")
    lines.append(
        f"M = {o['num_uavs']}, s_U = {o['uav_obs_dim']}, S = {o['state_dim']}, UAV action size "
        f"{o['uav_action_dim']}; 16-bit floats. MADDPG: 16·(M−1)·s_U + 16·M·S per step; "
        f"FRL: 16·P_π + 16·M·P_π per aggregation round."
    )
    return "\n".join(lines)

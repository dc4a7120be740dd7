"""Run keys that survive adding an option: what is hashed, and the table that keeps it stable.

A run record is found by its key (:mod:`uavmec.experiments.runs`): the first hex digits of
the SHA-256 of the canonical JSON of what determines the run's result. A key must change
when the result would change, and only then. Two tables keep it so:

* :data:`ADDED_OPTIONS` — every option added after the key scheme was fixed (key version 1),
  with its **neutral value**: the value that reproduces the code from before the option
  existed. An option at its neutral value is left out of the hashed payload, so a run at the
  old behaviour hashes as it did before the option existed and its committed record is
  still found. At any other value it is hashed like every other option.
* :data:`REMOVED_OPTIONS` — every option removed since, with the value the code now always
  behaves as; it is put back into the payload, so removing an option orphans nothing either.

:data:`KEY_SCHEMA` names the options of version 1. ``tests/test_experiments.py`` checks that
every option a composed config has is in the schema or in :data:`ADDED_OPTIONS`, so a new
option without a neutral value fails a test instead of orphaning every record silently.

A change that **should** orphan the records (the code now gives other numbers for the same
config) bumps :data:`KEY_VERSION` in :mod:`uavmec.experiments.runs` on purpose, says so in
its commit, and regenerates the records (``make check-records`` shows which moved).
"""

from __future__ import annotations

import copy
from typing import Any, Mapping

__all__ = ["ADDED_OPTIONS", "REMOVED_OPTIONS", "KEY_SCHEMA", "stable_section", "unknown_options"]

ADDED_OPTIONS: dict[str, Any] = {
    # dotted path: neutral value (the behaviour before the option existed) — added in
    "algo.compile_update": False,  # 76bd65f, 2026-12-18: torch.compile of both losses
}
"""Options added after key version 1, each with the value that reproduces the code before it."""

REMOVED_OPTIONS: dict[str, Any] = {}
"""Options removed since key version 1, each with the value the code now always behaves as."""

KEY_SCHEMA: dict[str, frozenset[str]] = {
    "algo": frozenset({
        "name", "action_reg", "actor_lr", "critic_afterstate", "critic_arch",
        "critic_layernorm", "critic_lr", "critic_move_features", "critic_warmup",
        "federation_every", "federation_init", "federation_weight", "gamma", "learn",
        "max_grad_norm", "move_head", "n_step", "noise_clip", "policy_delay", "policy_noise",
        "prefill_greedy", "prefill_random", "prior", "prior_scale", "reward_centering",
        "score_centring", "score_head", "shaping", "shaping_scale", "target_update",
        "twin_global", "uav_reward", "use_local_critics"}),
    "profile": frozenset({
        "name", "batch_size", "buffer_size", "checkpoint_every", "eval_episodes", "eval_every",
        "iterations", "learning", "net", "noise", "num_envs", "prior_learning",
        "steps_per_iter", "tau", "updates_per_iter", "warmup_iters"}),
    "env": frozenset({
        "area_m", "beta0", "bs_cpu_hz", "bs_height_m", "collision_penalty",
        "coverage_radius_m", "device_power_w", "episode_slots", "fading", "hop1_bandwidth_hz",
        "hop1_subcarriers", "hop2_bandwidth_hz", "hop2_subcarriers", "layout", "max_step_m",
        "min_separation_m", "noise_w", "noma_users", "num_devices", "num_uavs",
        "obs_aoi_scale_slots", "offload_ratio", "output_ratio", "reward_scale_slots",
        "shaping", "shaping_gamma", "shaping_scale", "slot_s", "task_cycles", "task_data_kb",
        "uav_altitude_m", "uav_compute", "uav_cpu_hz", "uav_power_w", "uav_reward"}),
}
"""Top-level options of each hashed section at key version 1 (``algo`` also holds the
heuristics' bare ``{"name": ...}``; ``env`` is :meth:`EnvConfig.to_dict`)."""


def _split(path: str) -> tuple[str, list[str]]:
    section, _, rest = path.partition(".")
    return section, rest.split(".")


def stable_section(section: str, node: Mapping[str, Any]) -> dict[str, Any]:
    """``node`` (the ``algo``, ``profile`` or ``env`` part of a run config) as hashed: every
    added option at its neutral value left out, every removed option put back."""
    out = copy.deepcopy(dict(node))
    for path, neutral in ADDED_OPTIONS.items():
        sec, parts = _split(path)
        if sec != section:
            continue
        parent = out
        for p in parts[:-1]:
            parent = parent.get(p) if isinstance(parent, dict) else None
            if parent is None:
                break
        if isinstance(parent, dict) and parts[-1] in parent and parent[parts[-1]] == neutral \
                and type(parent[parts[-1]]) is type(neutral):
            del parent[parts[-1]]
    for path, value in REMOVED_OPTIONS.items():
        sec, parts = _split(path)
        if sec != section:
            continue
        parent = out
        for p in parts[:-1]:
            parent = parent.setdefault(p, {})
        parent.setdefault(parts[-1], value)
    return out


def unknown_options(section: str, node: Mapping[str, Any]) -> list[str]:
    """Top-level options of ``node`` neither in the version-1 :data:`KEY_SCHEMA` nor in
    :data:`ADDED_OPTIONS` (each needs a neutral value before it may be hashed)."""
    added = {p.split(".", 2)[1] for p in ADDED_OPTIONS if p.startswith(f"{section}.")}
    return sorted(k for k in node if k not in KEY_SCHEMA[section] and k not in added)

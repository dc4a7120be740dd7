"""Run keys that survive adding an option: what is hashed, and the table that keeps it stable.

A run record is found by its key (:mod:`uavmec.sweeps.runs`): the first hex digits of
the SHA-256 of the canonical JSON of what determines the run's result. A key must change
when the result would change, and only then:

* a **learned** run hashes (version 2, :func:`learned_payload`) its *resolved* options — the
  algorithm's and the learning options over the learner's defaults, as its record states
  them in ``extra.options`` — with the env, the profile's budget and sizes, the seed and the
  evaluation seed offset; where a default is written, or which group sets an option, does
  not change the key, only the values that ran do;
* a **heuristic** run hashes (version 1, :func:`heuristic_payload`) its name, the env, the
  number of evaluation episodes, the seed and the offset.

Two tables keep keys stable when options come and go:

* :data:`ADDED_OPTIONS` — every option added after its section's key version was fixed,
  with its **neutral value**: the value that reproduces the code from before the option
  existed. An option at its neutral value is left out of the hashed payload, so a run at the
  old behaviour hashes as it did before the option existed and its committed record is
  still found. At any other value it is hashed like every other option.
* :data:`REMOVED_OPTIONS` — every option removed since, with the value the code now always
  behaves as; it is put back into the payload, so removing an option orphans nothing either.

:data:`KEY_SCHEMA` names each section's options at its key version;
``tests/test_run_keys.py`` checks that every option a composed config has is in the schema
or in :data:`ADDED_OPTIONS`, so a new option without a neutral value fails a test instead of
orphaning every record silently.

A change that **should** orphan the records (the code now gives other numbers for the same
config) bumps the key version on purpose, says so in its commit, migrates or regenerates the
records (``make check-records`` shows which moved). Version 1 → 2 of learned keys is
:func:`migrate_v1_record` (the options are the same; only what is hashed changed).
"""

from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path
from typing import Any, Mapping

from uavmec.io import canonical

__all__ = ["ADDED_OPTIONS", "REMOVED_OPTIONS", "KEY_SCHEMA", "stable_section", "unknown_options",
           "learned_payload", "heuristic_payload", "baseline_payload", "digest", "migrate_v1_record", "migrate_store"]

ADDED_OPTIONS: dict[str, Any] = {
    # dotted path: neutral value (the behaviour before the option existed) — added in
    "algo.compile_update": False,  # 76bd65f, 2026-12-18: torch.compile of both losses
    "options.bs_head": "mlp",            # issue 26: the BS actor's per-UAV head
    "options.validation_every": 0,       # issue 26: model selection by validation episodes (off)
    "options.validation_episodes": 8,    # issue 26: its episodes
}
"""Options added after key version 1, each with the value that reproduces the code before it."""

REMOVED_OPTIONS: dict[str, Any] = {
    # dotted path: the value the code now always behaves as — removed in
    # issue 24: the reward shaping left the env for a transform of the training env
    # (learning.shaping, uavmec/env/shaping.py); the env itself never shapes
    "env.shaping": "none",
    "env.shaping_scale": 1.0,
    "env.shaping_gamma": 0.99,
}
"""Options removed since key version 1, each with the value the code now always behaves as
(:data:`KEY_SCHEMA` still names them: they were options at the key version)."""

KEY_SCHEMA: dict[str, frozenset[str]] = {
    # version 1 (heuristic runs): their bare {"name": ...}
    "algo": frozenset({"name"}),
    # version 2 (learned runs): the resolved options
    "options": frozenset({
        "name", "tau", "uav_reward", "shaping", "shaping_scale", "action_reg", "actor_lr",
        "compile_update", "critic_afterstate", "critic_arch", "critic_layernorm", "critic_lr",
        "critic_move_features", "critic_warmup", "gamma", "learn", "max_grad_norm",
        "move_head", "n_step", "policy_delay", "prefill_greedy", "prefill_random", "prior",
        "prior_scale", "reward_centering", "score_centring", "score_head", "target_update",
        # FRL's own
        "federation_every", "federation_init", "federation_weight", "noise_clip",
        "policy_noise", "twin_global", "use_local_critics"}),
    "profile": frozenset({
        "name", "batch_size", "buffer_size", "checkpoint_every", "eval_episodes", "eval_every",
        "iterations", "net", "noise", "num_envs", "steps_per_iter", "tau", "updates_per_iter",
        "warmup_iters"}),
    "env": frozenset({
        "area_m", "beta0", "bs_cpu_hz", "bs_height_m", "collision_penalty",
        "coverage_radius_m", "device_power_w", "episode_slots", "fading", "hop1_bandwidth_hz",
        "hop1_subcarriers", "hop2_bandwidth_hz", "hop2_subcarriers", "layout", "max_step_m",
        "min_separation_m", "noise_w", "noma_users", "num_devices", "num_uavs",
        "obs_aoi_scale_slots", "offload_ratio", "output_ratio", "reward_scale_slots",
        "shaping", "shaping_gamma", "shaping_scale", "slot_s", "task_cycles", "task_data_kb",
        "uav_altitude_m", "uav_compute", "uav_cpu_hz", "uav_power_w", "uav_reward"}),
}
"""Top-level options of each hashed section at its key version (``env`` is
:meth:`EnvConfig.to_dict`)."""


def _entries(table: Mapping[str, Any], section: str) -> list[tuple[list[str], Any]]:
    """``(path inside the section, value)`` of the ``table`` entries of ``section``."""
    out = []
    for path, value in table.items():
        sec, _, rest = path.partition(".")
        if sec == section:
            out.append((rest.split("."), value))
    return out


def _parent(node: dict, parts: list[str], *, create: bool) -> dict | None:
    """The mapping that holds ``parts[-1]`` (made where ``create``), or None."""
    for p in parts[:-1]:
        nxt = node.setdefault(p, {}) if create else node.get(p)
        if not isinstance(nxt, dict):
            return None
        node = nxt
    return node


def stable_section(section: str, node: Mapping[str, Any]) -> dict[str, Any]:
    """``node`` (the ``options``, ``algo``, ``profile`` or ``env`` part of a run config) as
    hashed: every added option at its neutral value left out, every removed option put back."""
    out = copy.deepcopy(dict(node))
    for parts, neutral in _entries(ADDED_OPTIONS, section):
        parent = _parent(out, parts, create=False)
        value = parent.get(parts[-1], _ABSENT) if parent is not None else _ABSENT
        if value == neutral and type(value) is type(neutral):
            del parent[parts[-1]]
    for parts, value in _entries(REMOVED_OPTIONS, section):
        _parent(out, parts, create=True).setdefault(parts[-1], value)
    return out


_ABSENT = object()


def unknown_options(section: str, node: Mapping[str, Any]) -> list[str]:
    """Top-level options of ``node`` neither in :data:`KEY_SCHEMA` nor in
    :data:`ADDED_OPTIONS` (each needs a neutral value before it may be hashed)."""
    added = {p.split(".", 2)[1] for p in ADDED_OPTIONS if p.startswith(f"{section}.")}
    return sorted(k for k in node if k not in KEY_SCHEMA[section] and k not in added)


def digest(payload: Any, n: int = 16) -> str:
    """The first ``n`` hex digits of the SHA-256 of the canonical JSON of ``payload``."""
    text = json.dumps(canonical(payload), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:n]


def learned_payload(options: Mapping[str, Any], env: Mapping[str, Any],
                    profile: Mapping[str, Any], *, seed: int,
                    eval_seed_offset: int) -> dict[str, Any]:
    """What a learned run's key hashes (version 2): its resolved options, the full env, the
    profile's budget and sizes, the seed and the evaluation seed offset."""
    return canonical({"v": 2, "options": stable_section("options", options),
                      "env": stable_section("env", env),
                      "profile": stable_section("profile", profile),
                      "seed": int(seed), "eval_seed_offset": int(eval_seed_offset)})


def heuristic_payload(algo: Mapping[str, Any], env: Mapping[str, Any], eval_episodes: int, *,
                      seed: int, eval_seed_offset: int) -> dict[str, Any]:
    """What a heuristic run's key hashes (version 1): its name, the full env, the number of
    evaluation episodes, the seed and the offset (no training setting can change it)."""
    return canonical({"v": 1, "algo": stable_section("algo", algo),
                      "env": stable_section("env", env), "seed": int(seed),
                      "eval_seed_offset": int(eval_seed_offset),
                      "eval_episodes": int(eval_episodes)})


def baseline_payload(options: Mapping[str, Any], env: Mapping[str, Any], eval_episodes: int, *,
                     seed: int, eval_seed_offset: int) -> dict[str, Any]:
    """What another framework's run hashes (:func:`uavmec.sweeps.runs.baseline_options`: the
    framework, its version, the algorithm, the frames, the MLP widths), the full env, the
    evaluation episodes, the seed and the offset."""
    return canonical({"v": 1, "baseline": dict(options), "env": stable_section("env", env),
                      "seed": int(seed), "eval_seed_offset": int(eval_seed_offset),
                      "eval_episodes": int(eval_episodes)})


_V1_PROFILE_ONLY = ("learning", "prior_learning")
"""Profile keys of version 1 that version 2 hashes as options instead."""


def migrate_v1_record(record: Mapping[str, Any]) -> str | None:
    """The version-2 key of a learned run record written under version 1, from what the
    record itself states (``extra.options``, ``env``, ``extra.profile_config``, the seeds);
    None for a heuristic record (its key is unchanged)."""
    from uavmec.env.config import EnvConfig

    extra = record.get("extra") or {}
    if record.get("algo") not in ("frl", "maddpg"):
        return None
    options = extra.get("options")
    if not options:
        raise ValueError(f"record {extra.get('key')}: no extra.options to migrate from")
    profile = {k: v for k, v in extra["profile_config"].items() if k not in _V1_PROFILE_ONLY}
    env = EnvConfig.from_dict(record.get("env") or {}).to_dict()
    seed = int(record["seed"])
    return digest(learned_payload(options, env, profile, seed=seed,
                                  eval_seed_offset=int(extra["eval_seed"]) - seed))


def migrate_store(records_dir: Path) -> dict[str, str]:
    """Rename every version-1 learned record under ``records_dir`` to its version-2 key
    (``extra.key`` and ``extra.profile_config`` updated; written atomically, the old file
    removed after). Returns ``{old key: new key}``."""
    from uavmec.io import atomic_write_text

    moved = {}
    for path in sorted(Path(records_dir).glob("*.json")):
        rec = json.loads(path.read_text())
        new = migrate_v1_record(rec)
        if new is None or new == path.stem:
            continue
        rec["extra"]["key"] = new
        prior = rec["extra"]["options"].get("prior") not in (None, "none")
        track = "cpu" if rec["extra"]["profile_config"].get("learning") else "paper"
        rec["extra"].setdefault("learning", f"{track}_prior" if prior else track)
        rec["extra"]["profile_config"] = {k: v for k, v in rec["extra"]["profile_config"].items()
                                          if k not in _V1_PROFILE_ONLY}
        text = json.dumps(rec, sort_keys=True, separators=(",", ":")) + "\n"
        atomic_write_text(path.with_name(f"{new}.json"), text)
        path.unlink()
        moved[path.stem] = new
    return moved

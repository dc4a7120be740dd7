"""Run expansion, the result cache keyed by resolved config, and running one job.

A *job* is one composed ``conf/sweep.yaml`` config: an algorithm (learned —
``frl``, ``maddpg`` — or a heuristic — ``random``, ``greedy``, ``static``, which
are evaluated only), an environment, a profile and a seed. Its result is one
run record (:mod:`uavmec.analysis.results`) stored under a **key**: the first 16
hex digits of the SHA-256 of the canonical JSON of what determines the result
(:mod:`uavmec.sweeps.keys`):

* learned: every resolved option (the ``algo`` and ``learning`` nodes over the learner's
  defaults, as the record's ``extra.options`` states them), the full validated env
  config, the ``profile`` node (budget and sizes), ``seed`` and ``eval_seed_offset``;
* heuristic: the ``algo`` node, the env config, ``profile.eval_episodes``, ``seed``
  and ``eval_seed_offset`` (training settings cannot change its result, so heuristic
  records are shared by every profile and learning track).

The experiment name, output folders, ``device``, ``threads`` and the logger are
not part of the key, so identical runs requested by several figures run once.
Numbers are canonicalised (``200`` and ``200.0`` hash alike) and ``env=ofdma``
hashes like ``env.noma_users=1``. An option added later hashes, at its neutral value, as if
it did not exist (:mod:`uavmec.sweeps.keys`), so adding one orphans no record.

Layout under ``results_dir`` (default ``results/`` at the repository root)::

    records/<key>.json                         finished run record (atomic write)
    runs/<key>/                                training run dir (checkpoint while unfinished)
    index/<name>-<hash>/<experiment>/<key>.json   which runs an experiment asked for at
                                                  that profile (see profile_label)
    sweeps/<experiment>/<time>/                Hydra multirun folders (logs, configs)

A job whose record exists (and parses as a valid record) is skipped; an
unfinished training run resumes from ``runs/<key>/checkpoints/last.pt``.
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import json
import os
import platform
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf

from uavmec.analysis.results import RunRecord, make_record, policy_label
from uavmec.errors import UsageError
from uavmec.env.config import ConfigError, EnvConfig
from uavmec.sweeps.keys import (baseline_payload, heuristic_payload, learned_payload,
                                stable_section)
from uavmec.training import config as _schemas  # noqa: F401 (registers the config schemas)
from uavmec.io import atomic_write_json, atomic_write_text, canonical
from uavmec import registry
from uavmec.policies import heuristics as _heuristics  # noqa: F401 (registers the built-in heuristics)
from uavmec.provenance import code_version, provenance

__all__ = [
    "ROOT", "CONF_DIR", "LEARNED_ALGOS", "HEURISTIC_ALGOS", "KEY_VERSION",
    "RunSpec", "Job", "ResultStore", "spec_from_cfg", "canonical", "resolve_path", "profile_label",
    "expand", "expand_experiment", "list_experiments", "run_job", "cached_job", "compose_context",
    "code_version",
]

ROOT = Path(__file__).resolve().parents[2]
"""The repository root (the folder that holds ``conf/``)."""
CONF_DIR = ROOT / "conf"
LEARNED_ALGOS = ("frl", "maddpg")
HEURISTIC_ALGOS = registry.heuristic_names()
"""The built-in heuristics (random, greedy, static, greedy_obs); one a user registers is a
sweep ``algo`` too (:func:`uavmec.registry.kind_of`)."""
KEY_VERSION = 2
"""Of learned runs' keys: 2 hashes the resolved options (:mod:`uavmec.sweeps.keys`, where
version 1's records are migrated); heuristic runs keep version 1's payload. Bumped when a
change of the code makes old records incomparable."""

# Heuristics are `algo` options of the sweep app only (the training CLI refuses them):
# registered here rather than as conf/algo/*.yaml files.
_cs = ConfigStore.instance()
for _name in HEURISTIC_ALGOS:
    _cs.store(group="algo", name=_name, node={"name": _name})
BASELINE_HIDDEN = [128, 128]
"""Hidden widths of a baseline's actor and critic MLPs: the quick profile's (``net``)."""
for _name in registry.baseline_names():
    # another framework's algorithm at the profile's frame budget (`algo=bm_mappo`) and at 5×
    # it (`algo=bm_mappo_5x`, the same as `algo=bm_mappo algo.budget=5`)
    for _suffix, _budget in (("", 1), ("_5x", 5)):
        _cs.store(group="algo", name=f"{_name}{_suffix}",
                  node={"name": _name, "budget": _budget, "hidden": list(BASELINE_HIDDEN)})


def resolve_path(path: str | os.PathLike) -> Path:
    """``path`` as given if absolute, else relative to the repository root."""
    p = Path(path)
    return p if p.is_absolute() else ROOT / p


if not OmegaConf.has_resolver("uavmec.path"):
    OmegaConf.register_new_resolver("uavmec.path", lambda p: str(resolve_path(str(p))))


# ----------------------------------------------------------------------------- keys
@dataclass(frozen=True)
class RunSpec:
    """What determines one run's result (see the module docstring)."""

    algo: str
    algo_config: dict[str, Any]
    """The algorithm's and the learning options, merged (:func:`~uavmec.training.config.options_of`);
    ``{"name": ...}`` for a heuristic."""
    env: EnvConfig
    profile: dict[str, Any]
    seed: int
    eval_seed_offset: int = 1_000_003
    learning: str | None = None
    """The learning track's name (``conf/learning/<name>.yaml``); not hashed: its values are."""

    @property
    def learned(self) -> bool:
        from uavmec.training.config import is_learned

        return is_learned(self.algo)

    @property
    def kind(self) -> str:
        """``"learned"``, ``"heuristic"`` or ``"baseline"`` (:func:`uavmec.registry.kind_of`)."""
        return str(registry.kind_of(self.algo))

    @property
    def policy(self) -> str:
        """``algo``, ``<algo>+prior`` for a residual on the greedy prior, ``[track]`` on
        another learning track than the profile's (as
        :func:`~uavmec.analysis.results.policy_of` names its record)."""
        return policy_label(self.algo, prior=self.algo_config.get("prior"),
                            learning=self.learning, profile=self.profile.get("name"),
                            options=self.algo_config)

    @property
    def eval_episodes(self) -> int:
        return int(self.profile["eval_episodes"])

    @property
    def profile_name(self) -> str:
        """The profile's index label, :func:`profile_label`."""
        return profile_label(self.profile)

    def options(self) -> dict[str, Any]:
        """Every option a learned run runs with, resolved (what its record states as
        ``extra.options``: :func:`~uavmec.training.loop.effective_options`)."""
        from uavmec.training.loop import Profile, effective_options

        return effective_options(self.algo_config, self.env, Profile.from_dict(self.profile))

    def payload(self) -> dict[str, Any]:
        """The hashed content: :func:`uavmec.sweeps.keys.learned_payload` or
        :func:`~uavmec.sweeps.keys.heuristic_payload`."""
        if self.learned:
            return learned_payload(self.options(), self.env.to_dict(), self.profile,
                                   seed=self.seed, eval_seed_offset=self.eval_seed_offset)
        if self.kind == "baseline":
            return baseline_payload(self.algo_config, self.env.to_dict(), self.eval_episodes,
                                    seed=self.seed, eval_seed_offset=self.eval_seed_offset)
        return heuristic_payload(self.algo_config, self.env.to_dict(), self.eval_episodes,
                                 seed=self.seed, eval_seed_offset=self.eval_seed_offset)

    @property
    def key(self) -> str:
        return _digest(self.payload())

    def label(self) -> str:
        """Short human description, e.g. ``frl K=15 F=4 L=3 noma=2 seed=0``."""
        e = self.env
        mode = "" if e.uav_compute else " relay-only"
        return (f"{self.policy} K={e.num_devices} F={e.hop1_subcarriers} L={e.hop2_subcarriers} "
                f"noma={e.noma_users}{mode} seed={self.seed}")


def _digest(obj: Any, n: int = 16) -> str:
    text = json.dumps(canonical(obj), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:n]


def profile_label(profile: Mapping[str, Any]) -> str:
    """``<name>-<8 hex of the resolved profile node>``, e.g. ``quick-3f09a1c2``: the index
    label, so that a figure never mixes runs of different training budgets (an edited
    ``conf/profile/quick.yaml`` or a ``profile.*`` override gives a new label)."""
    return f"{profile.get('name', 'custom')}-{_digest(stable_section('profile', profile), 8)}"


def spec_from_cfg(cfg: DictConfig | Mapping[str, Any]) -> RunSpec:
    """The :class:`RunSpec` of a composed sweep config; refuses bad values naming the key."""
    node = cfg if isinstance(cfg, DictConfig) else OmegaConf.create(dict(cfg))
    from uavmec.training.config import import_user_modules, is_learned

    try:
        import_user_modules(node.get("imports"))  # an algorithm of the user's registers itself
    except (ImportError, OSError, ValueError) as err:
        raise UsageError(f"`imports`: {err}") from None
    algo = OmegaConf.to_container(node.algo, resolve=True)
    if not isinstance(algo, dict) or "name" not in algo:
        raise UsageError("`algo` must be a config node with a `name`")
    name = algo["name"]
    if registry.kind_of(name) is None:
        raise UsageError(f"`algo` must be a registered policy, one of "
                         f"{', '.join(registry.policy_names())}; got `{name}`")
    track = None
    if is_learned(name):
        from uavmec.training.config import options_of

        learning = OmegaConf.to_container(node.learning, resolve=True) if "learning" in node \
            else {}
        track = learning.get("name")
        try:
            algo = options_of(algo, learning)
        except ValueError as err:
            raise UsageError(str(err)) from None
    try:
        env = EnvConfig.from_dict(OmegaConf.to_container(node.env, resolve=True))
    except ConfigError as err:
        raise ConfigError(f"env.{err.key}", str(err).split(": ", 1)[1]) from None
    profile = OmegaConf.to_container(node.profile, resolve=True)
    from uavmec.training.loop import Profile

    Profile.from_dict(profile)  # validates every key
    seed = node.seed
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise UsageError(f"`seed` must be an integer, got {seed!r}")
    offset = node.get("eval_seed_offset", 1_000_003)
    if registry.kind_of(name) == "baseline":
        algo = baseline_options(algo, profile)
    elif not is_learned(name):  # a heuristic has no options: algo.* an ablation sets is not its
        algo = {"name": name}
    return RunSpec(str(name), algo, env, profile, int(seed), int(offset),
                   None if track is None else str(track))


def baseline_options(algo: Mapping[str, Any], profile: Mapping[str, Any]) -> dict[str, Any]:
    """A baseline's resolved options (what its key hashes and its record states): its name,
    the framework's algorithm and version, ``budget`` (a multiple of the profile's training
    frames, ``iterations × num_envs × steps_per_iter``), those ``frames`` and the MLPs'
    ``hidden`` widths. Refuses a bad value, naming ``algo.<key>``."""
    entry = registry.BASELINES[algo["name"]]
    unknown = sorted(set(algo) - {"name", "budget", "hidden"})
    if unknown:
        raise UsageError(f"`algo.{unknown[0]}`: not an option of baseline `{algo['name']}` "
                         "(its options: budget, hidden)")
    budget = algo.get("budget", 1)
    if isinstance(budget, bool) or not isinstance(budget, (int, float)) or not budget > 0:
        raise UsageError(f"`algo.budget` must be a positive number (a multiple of the "
                         f"profile's training frames), got {budget!r}")
    hidden = algo.get("hidden", BASELINE_HIDDEN)
    if (not isinstance(hidden, (list, tuple)) or not hidden
            or any(isinstance(h, bool) or not isinstance(h, int) or h < 1 for h in hidden)):
        raise UsageError(f"`algo.hidden` must be a list of positive widths, got {hidden!r}")
    frames = int(round(budget * int(profile["iterations"]) * int(profile["num_envs"])
                       * int(profile["steps_per_iter"])))
    return {"name": algo["name"], "framework": entry.extra, "version": entry.version,
            "algorithm": entry.algorithm, "budget": budget, "frames": frames,
            "hidden": [int(h) for h in hidden]}


# ----------------------------------------------------------------------------- store
@dataclass
class ResultStore:
    """The files of the result cache under ``root`` (see the module docstring)."""

    root: Path

    def __post_init__(self) -> None:
        self.root = resolve_path(self.root)

    @property
    def records_dir(self) -> Path:
        return self.root / "records"

    def record_path(self, key: str) -> Path:
        return self.records_dir / f"{key}.json"

    def run_dir(self, key: str) -> Path:
        return self.root / "runs" / key

    def index_dir(self, profile: str, experiment: str) -> Path:
        return self.root / "index" / profile / experiment

    def load(self, key: str) -> RunRecord | None:
        """The finished record of ``key``, or None if absent, truncated or invalid."""
        path = self.record_path(key)
        try:
            return RunRecord.from_dict(json.loads(path.read_text()))
        except (OSError, ValueError, TypeError):
            return None

    def is_done(self, key: str) -> bool:
        return self.load(key) is not None

    def done_keys(self) -> set[str]:
        """Keys with a record file (cheap: names only, for progress counting)."""
        if not self.records_dir.is_dir():
            return set()
        return {p.stem for p in self.records_dir.glob("*.json")}

    def save(self, key: str, record: RunRecord) -> Path:
        """Write the record atomically as one line of JSON (records are committed: small)."""
        text = json.dumps(record.to_dict(), sort_keys=True, separators=(",", ":")) + "\n"
        return atomic_write_text(self.record_path(key), text)

    def add_to_index(self, profile: str, experiment: str, key: str,
                     info: Mapping[str, Any] | None = None) -> Path:
        return atomic_write_json(self.index_dir(profile, experiment) / f"{key}.json",
                                 {"key": key, **dict(info or {})})

    def index_keys(self, profile: str, experiment: str) -> list[str]:
        d = self.index_dir(profile, experiment)
        return sorted(p.stem for p in d.glob("*.json")) if d.is_dir() else []

    def records(self, keys: Sequence[str]) -> tuple[list[RunRecord], list[str]]:
        """The finished records of ``keys`` and the keys that have none."""
        found, missing = [], []
        for k in dict.fromkeys(keys):
            rec = self.load(k)
            (found.append(rec) if rec is not None else missing.append(k))
        return found, missing


# ----------------------------------------------------------------------------- expansion
@dataclass(frozen=True)
class Job:
    """One job of a multirun: its override list, its spec and its key."""

    overrides: tuple[str, ...]
    spec: RunSpec = field(compare=False)

    @property
    def key(self) -> str:
        return self.spec.key


@contextlib.contextmanager
def compose_context(config_dir: str | Path = CONF_DIR) -> Iterator[None]:
    """Initialise Hydra's compose API on ``config_dir`` unless it is already initialised."""
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    if GlobalHydra.instance().is_initialized():
        yield
        return
    with initialize_config_dir(config_dir=str(Path(config_dir).resolve()), version_base="1.3"):
        yield


def list_experiments(config_dir: str | Path = CONF_DIR) -> list[str]:
    """Names of ``conf/experiment/*.yaml``."""
    return sorted(p.stem for p in (Path(config_dir) / "experiment").glob("*.yaml"))


def expand(overrides: Sequence[str] = (), *, config_name: str = "sweep",
           config_dir: str | Path = CONF_DIR, exact: bool = False) -> list[Job]:
    """The jobs ``python -m uavmec.sweep -m <overrides>`` would launch, in launch order.

    Mirrors Hydra's basic sweeper: ``hydra.sweeper.params`` (from the config the
    non-sweep overrides compose) come first, the command-line overrides after and
    replace a param of the same key; the jobs are the cartesian product. Each job's
    config is composed once per distinct set of config-group choices, its value
    overrides then applied the way Hydra applies them (``exact=True`` composes
    every job from scratch instead: same result, slower).
    """
    from hydra import compose
    from hydra._internal.config_loader_impl import ConfigLoaderImpl
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parser = OverridesParser.create()
    parsed = parser.parse_overrides(list(overrides))
    fixed = [o.input_line for o in parsed if not o.is_sweep_override()]
    with compose_context(config_dir):
        base = compose(config_name, overrides=fixed, return_hydra_config=True)
        node = base.hydra.sweeper.get("params")
        params = OmegaConf.to_container(node, resolve=False) if node is not None else {}
        groups = set(base.hydra.runtime.choices.keys())
        lines = [f"{k}={v}" for k, v in params.items()] + list(overrides)
        batches = BasicSweeper.split_arguments(parser.parse_overrides(lines), None)
        cache: dict[tuple[str, ...], DictConfig] = {}
        jobs = []
        for job_overrides in batches[0]:
            if exact:
                cfg = compose(config_name, overrides=list(job_overrides))
            else:
                ovs = parser.parse_overrides(list(job_overrides))
                # what changes the composition itself: group choices and hydra overrides
                # (hydra.searchpath finds configs outside conf/)
                is_group = [o.package is not None or o.key_or_group in groups
                            or o.is_hydra_override() for o in ovs]
                gkey = tuple(o.input_line for o, g in zip(ovs, is_group) if g)
                if gkey not in cache:
                    cache[gkey] = compose(config_name, overrides=list(gkey))
                cfg = copy.deepcopy(cache[gkey])
                ConfigLoaderImpl._apply_overrides_to_config(
                    [o for o, g in zip(ovs, is_group) if not g], cfg)
            jobs.append(Job(tuple(job_overrides), spec_from_cfg(cfg)))
    return jobs


def expand_experiment(name: str, overrides: Sequence[str] = (), *,
                      config_dir: str | Path = CONF_DIR) -> list[Job]:
    """The jobs of ``python -m uavmec.sweep -m +experiment=<name> <overrides>``."""
    return expand([f"+experiment={name}", *overrides], config_dir=config_dir)


# ----------------------------------------------------------------------------- one job
def _compact_trajectory(tr: Mapping[str, Any] | None, digits: int = 3) -> dict[str, Any] | None:
    """The trajectory with positions rounded to ``digits`` decimals (mm): committed records
    stay small, and nothing drawn or computed from them changes."""
    if tr is None:
        return None

    def rnd(v: Any) -> Any:
        if isinstance(v, (list, tuple)):
            return [rnd(x) for x in v]
        return round(float(v), digits) if isinstance(v, (int, float)) else v

    return {k: rnd(v) if k in ("uav_xy", "devices", "bs") else v for k, v in tr.items()}


def _machine() -> str:
    return f"{platform.machine()} {platform.processor() or platform.system()}, {os.cpu_count()} CPUs"


def _train_record(spec: RunSpec, cfg: DictConfig, run_dir: Path, experiment: str) -> RunRecord:
    from uavmec.analysis.overhead import overhead_bits
    from uavmec.training.loop import Profile, train

    profile = Profile.from_dict(spec.profile)
    logger_cfg = OmegaConf.to_container(cfg.logger, resolve=True) if "logger" in cfg else None
    out = train(spec.env, algo=spec.algo_config, profile=profile, seed=spec.seed,
                run_dir=run_dir, device=str(cfg.get("device", "cpu")), resume=True,
                logger_cfg=logger_cfg, eval_seed_offset=spec.eval_seed_offset, progress=False)
    final, hist = out["final"], out["history"]
    rewards = hist["train_rewards"]
    return make_record(
        algo=spec.algo, seed=spec.seed, cfg=spec.env, aoi_uav=final["aoi_uav"],
        aoi_bs=final["aoi_bs"], per_device_aoi_bs=final["per_device_aoi_bs"],
        per_device_aoi_uav=final["per_device_aoi_uav"],
        train_rewards={"uav": [r["uav"] for r in rewards], "bs": [r["bs"] for r in rewards]},
        eval_rewards={"uav": final["reward_uav"], "bs": final["reward_bs"]},
        trajectory=_compact_trajectory(final.get("trajectory")), eval_episodes=profile.eval_episodes,
        wall_s=float(out["wall_s"]), tag=experiment,
        extra={"key": spec.key, "profile": profile.name, "profile_config": spec.profile,
               "algo_config": spec.algo_config, "learning": spec.learning,
               "options": out["options"],
               "eval_seed": out["eval_seed"],
               "frames": out["frames"], "train_episodes_per_point": profile.num_envs,
               "train_reward_episodes": [r["episodes"] for r in rewards],
               "eval_history": hist["eval"],
               "delivered_per_episode": final["delivered_per_episode"],
               "collisions_per_episode": final.get("collisions_per_episode"),
               "overhead": overhead_bits(spec.env, actor_hidden=tuple(profile.net["actor_hidden"])),
               **out["learner"].counters(), "machine": _machine()})


def _evaluated_record(spec: RunSpec, res: Mapping[str, Any], *, wall_s: float, experiment: str,
                      extra: dict[str, Any]) -> RunRecord:
    """The record of a policy evaluated without a training history here (a heuristic, another
    framework's baseline): :func:`~uavmec.training.evaluation.evaluate_policy`'s ``res``."""
    return make_record(
        algo=spec.algo, seed=spec.seed, cfg=spec.env, aoi_uav=res["aoi_uav"],
        aoi_bs=res["aoi_bs"], per_device_aoi_bs=res["per_device_aoi_bs"],
        per_device_aoi_uav=res["per_device_aoi_uav"],
        eval_rewards={"uav": res["reward_uav"], "bs": res["reward_bs"]},
        trajectory=_compact_trajectory(res.get("trajectory")), eval_episodes=spec.eval_episodes,
        wall_s=wall_s, tag=experiment, extra=extra)


def _heuristic_record(spec: RunSpec, cfg: DictConfig, experiment: str) -> RunRecord:
    from uavmec.training.evaluation import evaluate_policy
    from uavmec.policies import make_heuristic

    t0 = time.perf_counter()
    eval_seed = spec.seed + spec.eval_seed_offset
    policy = make_heuristic(spec.algo, spec.env, seed=eval_seed)
    res = evaluate_policy(policy, spec.env, episodes=spec.eval_episodes, seed=eval_seed,
                          device=str(cfg.get("device", "cpu")), keep_trajectory=True)
    return _evaluated_record(
        spec, res, wall_s=time.perf_counter() - t0, experiment=experiment,
        extra={"key": spec.key, "eval_seed": eval_seed,
               "delivered_per_episode": res["delivered_per_episode"],
               "collisions_per_episode": res.get("collisions_per_episode"),
               "machine": _machine()})


def _baseline_runner(name: str) -> Any:
    """The runner of baseline ``name``; a missing extra is refused naming how to install it."""
    import importlib

    entry = registry.BASELINES[name]
    module, _, func = entry.runner.partition(":")
    try:
        return getattr(importlib.import_module(module), func)
    except ImportError as err:
        raise UsageError(
            f"`algo={name}` is trained by {entry.extra} {entry.version}, which this Python "
            f"lacks ({err}): install the extra (`pip install -e \".[{entry.extra}]\"`, or "
            f"`make setup-{entry.extra}` and run with .venv-{entry.extra}/bin/python)") from None


def _baseline_record(spec: RunSpec, cfg: DictConfig, run_dir: Path, experiment: str
                     ) -> RunRecord:
    """Train and evaluate a baseline with its runner (a fresh start in ``runs/<key>/``: a
    killed baseline job starts again)."""
    runner = _baseline_runner(spec.algo)
    shutil.rmtree(run_dir, ignore_errors=True)
    run_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_json(run_dir / "spec.json", {"key": spec.key, **spec.payload()})
    out = runner(spec.env, algorithm=spec.algo_config["algorithm"],
                 frames=spec.algo_config["frames"], hidden=tuple(spec.algo_config["hidden"]),
                 seed=spec.seed, eval_episodes=spec.eval_episodes,
                 eval_seed_offset=spec.eval_seed_offset, run_dir=run_dir,
                 device=str(cfg.get("device", "cpu")))
    final = out["final"]
    return _evaluated_record(
        spec, final, wall_s=float(out["wall_s"]), experiment=experiment,
        extra={"key": spec.key, "options": spec.algo_config, "profile": spec.profile.get("name"),
               "eval_seed": spec.seed + spec.eval_seed_offset, "frames": out["frames"],
               "iterations": out["iterations"], "framework_config": out["config"],
               "eval_history": out["history"],
               "delivered_per_episode": final["delivered_per_episode"],
               "collisions_per_episode": final.get("collisions_per_episode"),
               "machine": _machine()})


def _job_context(cfg: DictConfig, overrides: Sequence[str] | None
                 ) -> tuple[RunSpec, ResultStore, str, dict[str, Any], dict[str, Any]]:
    spec = spec_from_cfg(cfg)
    store = ResultStore(Path(str(cfg.get("results_dir", "results"))))
    experiment = str(cfg.get("experiment_name", "adhoc"))
    info = {"label": spec.label(), "overrides": list(overrides or ())}
    summary = {"key": spec.key, "algo": spec.algo, "seed": spec.seed, "label": spec.label(),
               "experiment": experiment}
    return spec, store, experiment, info, summary


def cached_job(cfg: DictConfig, *, overrides: Sequence[str] | None = None
               ) -> dict[str, Any] | None:
    """The summary of the job of ``cfg`` if its record exists (adding it to the asking
    experiment's index, as :func:`run_job` does for a cached job), else None."""
    return _cached(*_job_context(cfg, overrides))


def _cached(spec: RunSpec, store: ResultStore, experiment: str, info: dict[str, Any],
            summary: dict[str, Any]) -> dict[str, Any] | None:
    rec = store.load(spec.key)
    if rec is None:
        return None
    store.add_to_index(spec.profile_name, experiment, spec.key, info)
    return {**summary, "status": "cached", "aoi_bs": rec.aoi_bs, "aoi_uav": rec.aoi_uav}


def run_job(cfg: DictConfig, *, overrides: Sequence[str] | None = None) -> dict[str, Any]:
    """Run (or skip, if cached) the job of a composed sweep config; returns a summary.

    The record is written atomically to ``records/<key>.json`` and the key is added
    to the index of ``(profile.name, experiment_name)``. A learned run trains in
    ``runs/<key>/`` with ``resume=True``, so a killed job continues from its last
    checkpoint; the checkpoint is deleted once the record exists unless
    ``keep_checkpoints`` is true.
    """
    context = _job_context(cfg, overrides)
    done = _cached(*context)
    if done is not None:
        return done
    spec, store, experiment, info, summary = context
    key = spec.key

    import torch

    threads = int(cfg.get("threads", 0) or 0)
    if threads > 0:
        torch.set_num_threads(threads)
    t0 = time.perf_counter()
    run_dir = store.run_dir(key)
    if spec.learned:
        run_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_json(run_dir / "spec.json", {"key": key, **spec.payload()})
        rec = _train_record(spec, cfg, run_dir, experiment)
    elif spec.kind == "baseline":
        rec = _baseline_record(spec, cfg, run_dir, experiment)
    else:
        rec = _heuristic_record(spec, cfg, experiment)
    rec.extra["job_wall_s"] = time.perf_counter() - t0
    rec.extra["commit"] = code_version()
    rec.extra["provenance"] = provenance(str(cfg.get("device", "cpu")),
                                         commit=rec.extra["commit"])
    store.save(key, rec)
    store.add_to_index(spec.profile_name, experiment, key, info)
    if spec.learned and not bool(cfg.get("keep_checkpoints", False)):
        shutil.rmtree(run_dir / "checkpoints", ignore_errors=True)
    return {**summary, "status": "ran", "aoi_bs": rec.aoi_bs, "aoi_uav": rec.aoi_uav,
            "wall_s": rec.extra["job_wall_s"]}

"""Result records of single runs, stored as JSON, and their aggregation into curves.

One run (one algorithm, one seed, one environment configuration) writes one
JSON object. Schema (version 1; times in slots unless named):

.. code-block:: text

    {
      "schema_version": 1,
      "algo":  "frl" | "maddpg" | "random" | "greedy" | "static",
      "seed":  int,
      "env":   {EnvConfig keys: those that differ from the defaults, or all of them},
      "tag":   str,                       # optional: sweep / figure name, e.g. "fig3"
      "aoi_uav": float,                   # mean AoI at the UAVs, over eval episodes, slots and devices
      "aoi_bs":  float,                   # mean AoI at the BS, likewise
      "lower_bound_bs": float | null,     # lower_bound_bs_aoi(env) (filled in by make_record)
      "per_device_aoi_bs":  [float] * K | null,
      "per_device_aoi_uav": [float] * K | null,
      "train_rewards": {"uav": [float], "bs": [float]} | null,
                                          # return per training episode; "uav" = mean over UAVs
      "eval_rewards":  {"uav": float, "bs": float} | null,
                                          # mean return per evaluation episode (heuristics too)
      "trajectory": {
          "uav_xy": [[[x, y] * M] * T],   # positions after each step, metres
          "devices": [[x, y] * K], "bs": [x, y], "coverage_radius_m": r
      } | null,
      "eval_episodes": int | null,
      "wall_s": float,                    # wall-clock seconds of the run
      "extra": {...}                      # free-form: hyper-parameters, git hash, ...
    }

Unknown top-level keys are refused (a typo would otherwise silently vanish from
every aggregation). Keys of ``env`` are validated by :class:`EnvConfig`; missing
ones take their defaults, so ``record.get("env.num_devices")`` always answers.

A directory of such files (each file one record or a list of records) is read by
:func:`load_records`; :func:`filter_records`, :func:`aggregate_curves`,
:func:`reward_curves` and :func:`paired_improvement` turn them into what the
figures and the results table need.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from uavmec import registry
from uavmec.analysis.lower_bound import lower_bound_bs_aoi
from uavmec.analysis.stats import MeanCI, get_path, group_by, mean_ci, sort_key
from uavmec.env.config import EnvConfig
from uavmec.training.config import is_learned

__all__ = [
    "SCHEMA_VERSION",
    "ALGOS",
    "POLICIES",
    "policy_of",
    "RunRecord",
    "Curve",
    "Paired",
    "env_diff",
    "make_record",
    "save_record",
    "load_records",
    "filter_records",
    "aggregate_curves",
    "reward_curves",
    "paired_improvement",
    "Trend",
    "trend",
    "Claim",
    "headline_claims",
]

SCHEMA_VERSION = 1
ALGOS = ("frl", "maddpg", "random", "greedy", "static", "greedy_obs")
"""The built-in policies; a record may also name any policy of :mod:`uavmec.registry`."""
POLICIES = ("frl", "frl+prior", "maddpg", "maddpg+prior", "greedy", "static", "random",
            "bm_mappo", "bm_mappo[5x]", "bm_ippo", "bm_ippo[5x]", "bm_maddpg", "bm_maddpg[5x]",
            "bm_masac", "bm_masac[5x]")
"""Policy names of :func:`policy_of`, in table order (a prior other than greedy reads
``<algo>+<prior>-prior``; BenchMARL's baselines last, each beside its 5× budget)."""
_DEFAULT_ENV = EnvConfig().to_dict()


def env_diff(cfg: EnvConfig) -> dict[str, Any]:
    """The keys of ``cfg`` that differ from the defaults (JSON-ready)."""
    return {k: v for k, v in cfg.to_dict().items() if _DEFAULT_ENV.get(k) != v}


@dataclass
class RunRecord:
    """One run's result (see the module docstring for the JSON schema)."""

    algo: str
    seed: int
    env: dict[str, Any]
    aoi_uav: float
    aoi_bs: float
    lower_bound_bs: float | None = None
    per_device_aoi_bs: list[float] | None = None
    per_device_aoi_uav: list[float] | None = None
    train_rewards: dict[str, list[float]] | None = None
    eval_rewards: dict[str, float] | None = None
    trajectory: dict[str, Any] | None = None
    eval_episodes: int | None = None
    wall_s: float = 0.0
    tag: str = ""
    extra: dict[str, Any] = field(default_factory=dict)
    schema_version: int = SCHEMA_VERSION

    def __post_init__(self) -> None:
        self._cfg: EnvConfig | None = None
        self.validate()

    # ----------------------------------------------------------------- access
    @property
    def config(self) -> EnvConfig:
        """The full, validated environment configuration of this run."""
        if self._cfg is None:
            self._cfg = EnvConfig.from_dict(self.env)
        return self._cfg

    @property
    def policy(self) -> str:
        """The policy that produced the record, :func:`policy_of` (``frl+prior``, …)."""
        return policy_of(self)

    def get(self, key: str, default: Any = None) -> Any:
        """Dotted lookup: ``"algo"``, ``"policy"`` (:func:`policy_of`), ``"aoi_bs"``,
        ``"env.num_devices"`` (defaults filled), ``"extra.lr"``, ``"eval_rewards.bs"``;
        ``default`` if absent."""
        if key == "policy":
            return policy_of(self)
        head, _, rest = key.partition(".")
        if head == "env":
            full = self.config.to_dict()
            return get_path(full, rest, default) if rest else full
        if head not in {f.name for f in dataclasses.fields(self)}:
            return default
        value = getattr(self, head)
        if not rest:
            return value
        if value is None:
            return default
        return get_path(value, rest, default)

    def __getitem__(self, key: str) -> Any:
        missing = object()
        value = self.get(key, missing)
        if value is missing:
            raise KeyError(key)
        return value

    # ------------------------------------------------------------ validation
    def validate(self) -> None:
        """Raise ValueError naming the first malformed field."""
        if self.schema_version != SCHEMA_VERSION:
            raise ValueError(f"schema_version: expected {SCHEMA_VERSION}, got {self.schema_version}")
        if self.algo not in ALGOS and registry.kind_of(self.algo) is None:
            raise ValueError(f"algo: expected one of {ALGOS} or a registered policy, got "
                             f"{self.algo!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise ValueError(f"seed: expected an int, got {self.seed!r}")
        if not isinstance(self.env, Mapping):
            raise ValueError(f"env: expected a mapping of EnvConfig keys, got {self.env!r}")
        try:
            self._cfg = EnvConfig.from_dict(self.env)
        except ValueError as err:
            raise ValueError(f"env: {err}") from None
        for name in ("aoi_uav", "aoi_bs", "wall_s"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v):
                raise ValueError(f"{name}: expected a number, got {v!r}")
        k = self._cfg.num_devices
        for name in ("per_device_aoi_bs", "per_device_aoi_uav"):
            v = getattr(self, name)
            if v is not None and len(v) != k:
                raise ValueError(f"{name}: expected num_devices = {k} values, got {len(v)}")
        for name, shape in (("train_rewards", "[...]"), ("eval_rewards", "float")):
            v = getattr(self, name)
            if v is not None and (not isinstance(v, Mapping) or not set(v) <= {"uav", "bs"}):
                raise ValueError(f"{name}: expected {{'uav': {shape}, 'bs': {shape}}}, got {v!r}")
        if self.trajectory is not None:
            missing = {"uav_xy", "devices", "bs", "coverage_radius_m"} - set(self.trajectory)
            if missing:
                raise ValueError(f"trajectory: missing {sorted(missing)}")

    # ---------------------------------------------------------------- (de)serialise
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (the schema of the module docstring)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "RunRecord":
        """Build and validate; unknown keys are refused, naming them."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"{unknown[0]}: unknown record key; valid keys are {sorted(names)}")
        return cls(**dict(d))


PROFILE_TRACK = {"smoke": "paper", "quick": "cpu", "paper": "paper"}
"""The learning track each profile runs by default (``conf/profile/*.yaml``'s defaults)."""


def policy_label(algo: str, *, prior: Any = None, learning: Any = None,
                 profile: Any = None, options: Mapping[str, Any] | None = None) -> str:
    """The policy name of a run: ``algo``, ``+prior`` for a residual on the greedy prior,
    ``/<ablation>`` where its ``options`` are a named ablation's
    (:func:`~uavmec.analysis.ablation.ablation_of`, e.g. ``frl/no_local_critics``),
    ``[track]`` where a learned run's learning track (``learning`` without ``_prior``)
    is not its ``profile``'s default (:data:`PROFILE_TRACK`). Heuristics: ``algo``; another
    framework's baseline: ``algo``, ``[<budget>x]`` at a budget other than the profile's frames
    (``bm_mappo[5x]``)."""
    if registry.kind_of(algo) == "baseline":
        budget = (options or {}).get("budget", 1)
        return algo if budget == 1 else f"{algo}[{budget:g}x]"
    if not is_learned(algo):
        return algo
    from uavmec.analysis.ablation import ablation_of

    name = algo
    if prior not in (None, "none"):
        name = f"{algo}+prior" if prior == "greedy" else f"{algo}+{prior}-prior"
    ablated = ablation_of(options)
    if ablated:
        name = f"{name}/{ablated}"
    if isinstance(learning, str):
        track = learning[:-len("_prior")] if learning.endswith("_prior") else learning
        default = PROFILE_TRACK.get(profile)
        if default is not None and track != default:
            name = f"{name}[{track}]"
    return name


def policy_of(record: RunRecord) -> str:
    """``algo``, with ``+prior`` for a learner trained as a residual on the greedy prior
    (the ``prior`` its record states: ``extra.options``, else ``extra.algo_config``; SPEC
    §10b), e.g. ``frl+prior``, ``/<ablation>`` for a named ablation of its options
    (``frl/no_local_critics``), and ``[track]`` where it ran another learning track
    than its profile's default (:data:`PROFILE_TRACK`), e.g. ``frl[paper]`` for
    ``learning=paper`` at ``profile=quick``. Heuristics are their own name."""
    options = record.extra.get("options") or record.extra.get("algo_config") or {}
    return policy_label(record.algo, prior=options.get("prior"),
                        learning=record.extra.get("learning"),
                        profile=record.extra.get("profile"), options=options)


def make_record(*, algo: str, seed: int, cfg: EnvConfig, aoi_uav: float, aoi_bs: float,
                **fields: Any) -> RunRecord:
    """A record for a run on ``cfg``: stores only the non-default env keys and fills
    ``lower_bound_bs`` from :func:`~uavmec.analysis.lower_bound.lower_bound_bs_aoi`."""
    fields.setdefault("lower_bound_bs", lower_bound_bs_aoi(cfg))
    return RunRecord(algo=algo, seed=int(seed), env=env_diff(cfg), aoi_uav=float(aoi_uav),
                     aoi_bs=float(aoi_bs), **fields)


def save_record(record: RunRecord, path: str | Path) -> Path:
    """Write one record as JSON (parent folders created); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record.to_dict(), indent=1, allow_nan=True))
    return path


def load_records(path: str | Path, *, pattern: str = "*.json",
                 recursive: bool = True) -> list[RunRecord]:
    """All records under a directory (or in one file); a file holds one record or a list.

    Files are read in sorted path order, so the result is deterministic.
    """
    path = Path(path)
    files = [path] if path.is_file() else sorted(
        path.rglob(pattern) if recursive else path.glob(pattern))
    out: list[RunRecord] = []
    for f in files:
        data = json.loads(f.read_text())
        items = data if isinstance(data, list) else [data]
        for item in items:
            try:
                out.append(RunRecord.from_dict(item))
            except (TypeError, ValueError) as err:
                raise ValueError(f"{f}: {err}") from None
    return out


def _matches(rec: RunRecord, key: str, want: Any) -> bool:
    have = rec.get(key)
    if callable(want):
        return bool(want(have))
    if isinstance(want, (set, frozenset, list, tuple)) and not isinstance(have, (list, tuple)):
        return have in want
    return have == want


def filter_records(records: Iterable[RunRecord], where: Mapping[str, Any] | None = None,
                   **equals: Any) -> list[RunRecord]:
    """Records whose dotted keys match: a value (equality), a set/list/tuple (membership)
    or a predicate. ``equals`` adds top-level keys, e.g. ``filter_records(r, algo="frl")``.

    Examples:
        >>> # filter_records(recs, {"env.num_devices": 9, "env.noma_users": {1, 2}}, algo="frl")
    """
    conds = dict(where or {})
    conds.update(equals)
    return [r for r in records if all(_matches(r, k, v) for k, v in conds.items())]


@dataclass(frozen=True)
class Curve:
    """One curve: x values with the mean, the CI half-width and the count per x."""

    x: tuple[float, ...]
    mean: tuple[float, ...]
    half_width: tuple[float, ...]
    n: tuple[int, ...]

    def at(self, x: float) -> MeanCI:
        """The summary at ``x`` (KeyError if absent)."""
        i = self.x.index(x)
        return MeanCI(self.mean[i], self.half_width[i], math.nan, self.n[i])


def _curve_key(by: Sequence[str] | str) -> tuple[str, ...]:
    return (by,) if isinstance(by, str) else tuple(by)


def aggregate_curves(records: Iterable[RunRecord], *, x: str, y: str,
                     curve: Sequence[str] | str = ("algo",),
                     where: Mapping[str, Any] | None = None,
                     confidence: float = 0.95) -> dict[tuple, Curve]:
    """Mean and CI of ``y`` over seeds at each ``x``, one curve per value of ``curve``.

    Args:
        records: run records.
        x: the x-axis key, e.g. ``"env.num_devices"``.
        y: the summarised key, e.g. ``"aoi_bs"``.
        curve: keys whose values name a curve, e.g. ``("algo", "env.hop1_subcarriers")``.
        where: filter applied first (see :func:`filter_records`).
        confidence: of the half-width.

    Returns:
        ``{curve key tuple: Curve}`` sorted by curve key, x ascending.
    """
    recs = filter_records(records, where) if where else list(records)
    ck = _curve_key(curve)
    groups = group_by(recs, by=(*ck, x), value=y, confidence=confidence)
    out: dict[tuple, list] = {}
    for g in groups:
        out.setdefault(g.key[:-1], []).append((g.key[-1], g.ci))
    return {k: Curve(tuple(float(p[0]) for p in pts), tuple(p[1].mean for p in pts),
                     tuple(p[1].half_width for p in pts), tuple(p[1].n for p in pts))
            for k, pts in sorted(out.items(), key=lambda kv: sort_key(kv[0]))}


def reward_curves(records: Iterable[RunRecord], *, group: str = "bs",
                  curve: Sequence[str] | str = ("algo",),
                  where: Mapping[str, Any] | None = None,
                  confidence: float = 0.95) -> dict[tuple, Curve]:
    """Training return per episode (``train_rewards[group]``), mean and CI over seeds.

    Runs of different length contribute to the episodes they have; x is the
    episode index starting at 0.
    """
    recs = filter_records(records, where) if where else list(records)
    ck = _curve_key(curve)
    per: dict[tuple, list[list[float]]] = {}
    for r in recs:
        series = (r.train_rewards or {}).get(group)
        if series:
            per.setdefault(tuple(r.get(k) for k in ck), []).append([float(v) for v in series])
    out: dict[tuple, Curve] = {}
    for key, runs in sorted(per.items(), key=lambda kv: sort_key(kv[0])):
        length = max(len(s) for s in runs)
        xs, ms, hs, ns = [], [], [], []
        for i in range(length):
            vals = [s[i] for s in runs if i < len(s)]
            ci = mean_ci(vals, confidence=confidence)
            xs.append(float(i))
            ms.append(ci.mean)
            hs.append(ci.half_width)
            ns.append(ci.n)
        out[key] = Curve(tuple(xs), tuple(ms), tuple(hs), tuple(ns))
    return out


@dataclass(frozen=True)
class Paired:
    """A matched comparison of ``a`` against ``b`` (lower is better).

    ``mean_a``/``mean_b``: averages over the matched groups of the per-group seed
    means; ``improvement = 1 − mean_a/mean_b`` (0.38 = "a is 38 % better");
    ``groups``: per matched group, (label, mean a, mean b), the label being the
    algorithm (unless ``key`` is ``"algo"``) and the ``at_max`` value or an ordinal.
    """

    key: str
    a: Any
    b: Any
    metric: str
    mean_a: float
    mean_b: float
    improvement: float
    groups: tuple[tuple[tuple, float, float], ...]

    @property
    def n_groups(self) -> int:
        return len(self.groups)


def _signature(rec: RunRecord, *, exclude: str) -> tuple:
    """Everything that identifies a setting except ``exclude``: algo and all env keys."""
    env = rec.config.to_dict()
    if exclude.startswith("env."):
        env.pop(exclude.split(".", 1)[1], None)
    items = tuple(sorted((k, json.dumps(v, sort_keys=True)) for k, v in env.items()))
    return (() if exclude == "algo" else (rec.algo,)) + items


def paired_improvement(records: Iterable[RunRecord], *, key: str, a: Any, b: Any,
                       metric: str = "aoi_bs", where: Mapping[str, Any] | None = None,
                       at_max: str | None = None) -> Paired | None:
    """Compare records with ``key == a`` against ``key == b`` on matched settings.

    Records are matched on the whole environment configuration except ``key``
    (and on the algorithm, unless ``key`` is ``"algo"``). For every group that has
    both sides the seed means are taken; the group means are averaged.

    Args:
        records: run records.
        key: contrasted key, e.g. ``"algo"``, ``"env.uav_compute"``, ``"env.noma_users"``.
        a, b: its two values; ``improvement`` > 0 means a has the lower metric.
        metric: ``"aoi_bs"`` or ``"aoi_uav"``.
        where: filter applied first.
        at_max: keep only the matched groups where this key (e.g. ``"env.num_devices"``)
            takes its largest value among the matched groups ("at the highest load").

    Returns:
        :class:`Paired` (``groups`` keyed by the ``at_max`` value when given, else by
        the group's ordinal), or None when no group has both sides.
    """
    recs = filter_records(records, where) if where else list(records)
    sides: dict[tuple, dict[str, list[float]]] = {}
    rep: dict[tuple, RunRecord] = {}
    for r in recs:
        v = r.get(key)
        side = "a" if v == a else "b" if v == b else None
        if side is None:
            continue
        sig = _signature(r, exclude=key)
        sides.setdefault(sig, {"a": [], "b": []})[side].append(float(r.get(metric)))
        rep.setdefault(sig, r)
    matched = sorted((s for s, d in sides.items() if d["a"] and d["b"]), key=sort_key)
    if at_max is not None and matched:
        top = max((rep[s].get(at_max) for s in matched), key=sort_key)
        matched = [s for s in matched if rep[s].get(at_max) == top]
    if not matched:
        return None
    def label(i: int, sig: tuple) -> tuple:
        head = () if key == "algo" else (rep[sig].algo,)
        return head + ((rep[sig].get(at_max),) if at_max else (i,))

    groups = tuple(
        (label(i, s),
         math.fsum(sides[s]["a"]) / len(sides[s]["a"]),
         math.fsum(sides[s]["b"]) / len(sides[s]["b"]))
        for i, s in enumerate(matched))
    ma = math.fsum(g[1] for g in groups) / len(groups)
    mb = math.fsum(g[2] for g in groups) / len(groups)
    return Paired(key, a, b, metric, ma, mb, 1.0 - ma / mb, groups)


@dataclass(frozen=True)
class Trend:
    """How ``metric`` moves with ``x`` across matched series (all other settings fixed).

    ``up``/``down``: series whose mean at the largest x is above/below the mean at
    the smallest x; ``n``: series with at least two x values.
    """

    x: str
    metric: str
    up: int
    down: int
    n: int


def trend(records: Iterable[RunRecord], *, x: str, metric: str = "aoi_bs",
          where: Mapping[str, Any] | None = None) -> Trend:
    """Count the matched series in which ``metric`` rises or falls from min x to max x."""
    recs = filter_records(records, where) if where else list(records)
    series: dict[tuple, dict[Any, list[float]]] = {}
    for r in recs:
        series.setdefault(_signature(r, exclude=x), {}).setdefault(r.get(x), []).append(
            float(r.get(metric)))
    up = down = n = 0
    for pts in series.values():
        if len(pts) < 2:
            continue
        xs = sorted(pts, key=sort_key)
        lo, hi = pts[xs[0]], pts[xs[-1]]
        d = math.fsum(hi) / len(hi) - math.fsum(lo) / len(lo)
        n += 1
        up += d > 0
        down += d < 0
    return Trend(x, metric, up, down, n)


@dataclass(frozen=True)
class Claim:
    """One headline claim of the paper (SPEC §13) next to what the records show."""

    name: str
    paper: str
    measured: str
    value: float | None = None


def _pct(v: float) -> str:
    return f"{100.0 * v:.1f} %"


def _describe(p: Paired | None, *, better: str, worse: str) -> tuple[str, float | None]:
    if p is None:
        return "not measured (no matched records)", None
    word = "lower" if p.improvement >= 0 else "higher"
    return (f"{better} {_pct(abs(p.improvement))} {word} than {worse} "
            f"({p.mean_a:.2f} vs {p.mean_b:.2f} slots, {p.n_groups} matched setting"
            f"{'s' if p.n_groups != 1 else ''})"), p.improvement


def headline_claims(records: Sequence[RunRecord], *,
                    algos: Sequence[str] = ("frl", "maddpg")) -> list[Claim]:
    """The paper's headline claims (SPEC §13) measured on ``records``.

    Ratios are ``1 − AoI_a/AoI_b`` of the mean BS AoI (UAV AoI where named) over
    matched settings (:func:`paired_improvement`); "at the highest K" keeps only
    the largest number of devices that has both sides. ``algos`` are the learned
    algorithms over which the environment comparisons are pooled.
    """
    learned = {"algo": set(algos)}
    out: list[Claim] = []
    for metric, tier in (("aoi_bs", "BS"), ("aoi_uav", "UAVs")):
        text, v = _describe(paired_improvement(records, key="algo", a="frl", b="maddpg",
                                               metric=metric), better="FRL", worse="MADDPG")
        out.append(Claim(f"FRL vs MADDPG, mean AoI at the {tier}",
                         "FRL ≈ 38 % better" if tier == "BS" else "FRL better", text, v))
    for algo in (*algos, None):
        where = {"algo": algo} if algo else learned
        p = paired_improvement(records, key="env.uav_compute", a=True, b=False,
                               where=where, at_max="env.num_devices")
        text, v = _describe(p, better="UAV compute", worse="relay-only")
        if p is not None:
            text += f" at K = {p.groups[0][0][-1]}"
        out.append(Claim(f"UAV compute vs relay-only at the highest K ({algo or '+'.join(algos)})",
                         "UAV compute ≈ 28 % better at high load", text, v))
    ks = sorted({r.get("env.num_devices") for r in filter_records(records, learned)})
    relay_better, compute_better = [], []
    for k in ks:
        p = paired_improvement(records, key="env.uav_compute", a=True, b=False,
                               where={**learned, "env.num_devices": k})
        if p is not None:
            (relay_better if p.improvement < 0 else compute_better).append(k)
    if relay_better or compute_better:
        text = (f"relay-only lower BS AoI at K ∈ {relay_better or '∅'}; "
                f"UAV compute lower at K ∈ {compute_better or '∅'}")
    else:
        text = "not measured (no matched records)"
    out.append(Claim("where relay-only wins", "relay-only better below ≈ 16 devices", text))
    text, v = _describe(paired_improvement(records, key="env.noma_users", a=2, b=1,
                                           where=learned), better="PD-NOMA", worse="OFDMA")
    out.append(Claim("PD-NOMA (noma_users = 2) vs OFDMA (noma_users = 1)", "NOMA better", text, v))
    for x, name, paper in (("env.num_devices", "AoI vs number of devices K", "rises with K"),
                           ("env.hop1_subcarriers", "AoI vs hop-1 subcarriers F", "falls with F"),
                           ("env.hop2_subcarriers", "AoI vs hop-2 subcarriers L", "falls with L")):
        t = trend(records, x=x, where=learned)
        text = (f"rises in {t.up}, falls in {t.down} of {t.n} matched series (BS AoI)"
                if t.n else "not measured (no series with ≥ 2 values)")
        out.append(Claim(name, paper, text))
    return out

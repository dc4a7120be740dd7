"""The paper's claims (SPEC §13) as rows with a measured effect, a 95 % CI and a verdict.

Two kinds of claim:

* **model claims** — what the *system model* says, measured with each policy on the
  same seeds and episodes: first the fixed policies ``greedy`` and ``static`` (no
  learning noise), then the learned ones where their records exist. PD-NOMA vs
  OFDMA per L; UAV compute vs relay-only per K and where the two cross; AoI vs F,
  L and K (the largest against the smallest value of the axis);
* **learner claims** — FRL vs MADDPG, from scratch and both as residuals on the
  greedy prior (``frl+prior`` vs ``maddpg+prior``), with the same options.

Every row compares a side ``a`` against a side ``b`` on BS AoI: the effect is the
relative improvement 1 − AoI_a/AoI_b (+10 % = a is 10 % lower), from
:func:`uavmec.analysis.stats.compare` — paired by seed (mean of the per-seed
ratios, Student-t interval, ``ttest_rel``) where both sides ran on the same
episodes (same seed, and the compared key does not change the drawn scenario:
not the number of devices), unpaired (Welch) otherwise. A *pooled* row averages
each seed's values over the matched settings first (paired only). The verdict
(:func:`uavmec.analysis.stats.verdict`) is ``agrees`` / ``disagrees`` when the
interval excludes 0, ``inconclusive`` when it straddles 0, and ``needs ≥ 2
seeds`` with one seed.

The crossing row of UAV compute vs relay-only reads the per-K effects as a curve:
the crossing K* is where the mean effect changes sign (linear interpolation), its
interval the K where the pointwise 95 % band contains 0; it agrees when relay-only
is significantly better at the smallest K and UAV compute at the largest, in
line with the paper (relay-only better below ≈ 16 devices).

Where the paper gives a number (FRL ≈ 38 % better than MADDPG; UAV compute ≈ 28 %
better at high load, K ≥ :data:`HIGH_LOAD_K`; the crossing ≈ 16 devices) the row also
gets a **magnitude verdict**: ``magnitude consistent`` when the number lies inside the
95 % interval, ``magnitude refuted`` when outside. A row whose learned policy failed
to learn — mean BS AoI ≥ :data:`FAILED_VS_RANDOM` × ``random``'s on the same settings
and seeds — is flagged, so that a learner's failure is not read as a model effect.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

from uavmec.analysis.results import POLICIES, RunRecord
from uavmec.analysis.stats import (MAGNITUDE_VERDICTS, VERDICTS, Effect, compare,
                                   magnitude_verdict, sort_key, verdict)

__all__ = ["ClaimRow", "model_claims", "learner_claims", "all_claims", "claims_markdown",
           "EPISODE_KEYS", "setting_label", "MODEL_POLICIES"]

EPISODE_KEYS = frozenset({"num_devices", "num_uavs", "area_m", "layout", "episode_slots",
                          "task_data_kb", "task_cycles", "fading"})
"""Env keys whose change changes the episodes drawn for a seed (device and UAV
positions, task sizes, fading): a comparison along one of them is unpaired."""
MODEL_POLICIES = ("greedy", "static", "frl", "maddpg")
"""Policies over which the model claims are measured, fixed policies first. The prior variants
are residuals on greedy's observation-only twin and end within a few per cent of greedy, so
their rows would repeat greedy's; their numbers are in the sweep-point table
(:mod:`uavmec.analysis.scenarios`)."""
SYMBOL = {"num_devices": "K", "hop1_subcarriers": "F", "hop2_subcarriers": "L",
          "num_uavs": "M"}
METRIC = "aoi_bs"
HIGH_LOAD_K = 24
"""Devices from which a setting is "high load" (SPEC §13: fig. 4 reaches K ≥ 24)."""
PAPER_MAGNITUDE = {"FRL vs MADDPG": 0.38,  # every learner row (each track, with the prior)
                   "UAV compute vs relay-only": 0.28,
                   "UAV compute vs relay-only: crossing": 16.0}
"""The paper's numbers: effects 1 − a/b (FRL vs MADDPG, UAV compute at high load) and the
crossing K."""
FRESH_SEEDS_FROM = 100
"""Seeds from this one up were never used to choose an option (the learning options were
tuned on seeds 0–2 and 20–22): learner claims are reported apart on the two groups."""
FAILED_VS_RANDOM = 0.9
"""A learned policy at or above this fraction of random's BS AoI has failed (SPEC §13)."""
HEURISTIC_POLICIES = frozenset({"greedy", "static", "random", "greedy_obs"})
CLAIM_TEXT = {
    "UAV compute vs relay-only": "UAV compute ≈ 28 % better at high load, relay-only better "
                                 "below ≈ 16 devices (a verdict at K < 16 is on \"relay-only "
                                 "better\", at K > 16 on \"UAV compute better\")",
}
"""A claim's full statement where its rows carry parts of it."""


@dataclass(frozen=True)
class ClaimRow:
    """One row: ``a`` against ``b`` for ``policy`` at ``setting`` (see the module docstring)."""

    kind: str                 # "model" | "learner"
    claim: str                # e.g. "PD-NOMA vs OFDMA"
    paper: str                # the paper's statement
    policy: str               # the measured policy, or "a vs b" for learner claims
    setting: str              # e.g. "L = 3", "pooled over L ∈ {1, 2, 3}"
    a: str
    b: str
    expected_sign: int        # +1: the paper says a is better (lower AoI)
    effect: Effect | None
    verdict: str
    effect_text: str = ""     # the crossing row's K*, else empty (the effect is the number)
    ci_text: str = ""         # the crossing row's interval of K*
    magnitude: str = "–"      # the paper's number, e.g. "+38 %", "K ≈ 16"; "–" if none
    magnitude_verdict: str = MAGNITUDE_VERDICTS[2]
    failed: str = ""          # e.g. "FRL 0.95× random": the learner failed on this row

    @property
    def has_verdict(self) -> bool:
        return self.verdict in VERDICTS


# ----------------------------------------------------------------------------- labels
def _value_label(key: str, value: Any) -> str:
    if key == "noma_users":
        return "OFDMA" if value == 1 else "PD-NOMA" if value == 2 else f"NOMA ({value} users)"
    if key == "uav_compute":
        return "UAV compute" if value else "relay-only"
    if key in SYMBOL:
        return f"{SYMBOL[key]} = {value}"
    return f"{key} = {json.dumps(value)}"


def setting_label(env: Mapping[str, Any], *, skip: Iterable[str] = (),
                  always: Iterable[str] = ()) -> str:
    """The non-default env keys of a setting (and those of ``always``), e.g. ``K = 9, OFDMA``;
    ``default scenario`` when there are none."""
    from uavmec.env.config import EnvConfig

    default = EnvConfig().to_dict()
    skip, always = set(skip), set(always)
    order = ["num_devices", "hop1_subcarriers", "hop2_subcarriers", "noma_users", "uav_compute"]
    keys = sorted((k for k in env if k not in skip and (k in always or default.get(k) != env[k])),
                  key=lambda k: (order.index(k) if k in order else 99, k))
    return ", ".join(_value_label(k, env[k]) for k in keys) or "default scenario"


# ----------------------------------------------------------------------------- matching
def _env_of(rec: RunRecord) -> dict[str, Any]:
    return rec.config.to_dict()


def _sig(env: Mapping[str, Any], drop: str | None) -> str:
    return json.dumps({k: v for k, v in env.items() if k != drop}, sort_keys=True)


@dataclass
class _Side:
    values: dict[int, list[float]]
    eval_seeds: dict[int, Any]
    runs: list[tuple[str, str, int, float]]  # (policy, env signature, seed, BS AoI)

    def by_seed(self) -> dict[int, float]:
        return {s: math.fsum(v) / len(v) for s, v in self.values.items()}


def _side() -> _Side:
    return _Side({}, {}, [])


def _add(side: _Side, rec: RunRecord) -> None:
    value = float(rec.get(METRIC))
    side.values.setdefault(rec.seed, []).append(value)
    side.eval_seeds[rec.seed] = rec.extra.get("eval_seed")
    side.runs.append((rec.policy, _sig(_env_of(rec), None), rec.seed, value))


def _random_values(records: Sequence[RunRecord]) -> dict[tuple[str, int], float]:
    """``random``'s BS AoI by (env signature, seed)."""
    return {(_sig(_env_of(r), None), r.seed): float(r.get(METRIC)) for r in records
            if r.policy == "random"}


def _failed(sides: Sequence[_Side], randoms: Mapping[tuple[str, int], float]) -> str:
    """``"FRL 0.95× random"`` for each learned policy of ``sides`` whose mean BS AoI is ≥
    :data:`FAILED_VS_RANDOM` × random's on the same settings and seeds; empty otherwise."""
    per: dict[str, list[tuple[float, float]]] = {}
    for side in sides:
        for policy, sig, seed, value in side.runs:
            if policy in HEURISTIC_POLICIES or (sig, seed) not in randoms:
                continue
            per.setdefault(policy, []).append((value, randoms[sig, seed]))
    out = []
    for policy, pairs in per.items():
        ratio = math.fsum(v for v, _ in pairs) / math.fsum(r for _, r in pairs)
        if ratio >= FAILED_VS_RANDOM:
            out.append(f"{policy} {ratio:.2f}× random")
    return "; ".join(out)


def _effect(sa: _Side, sb: _Side, *, pairable: bool) -> Effect:
    va, vb = sa.by_seed(), sb.by_seed()
    common = sorted(s for s in va if s in vb and sa.eval_seeds.get(s) == sb.eval_seeds.get(s))
    if pairable and common:
        return compare([va[s] for s in common], [vb[s] for s in common], paired=True)
    return compare(list(va.values()), list(vb.values()), paired=False)


def _pooled(pairs: Sequence[tuple[_Side, _Side]]) -> Effect | None:
    """Paired effect of the per-seed means over settings (seeds present in every setting)."""
    seeds = None
    for sa, sb in pairs:
        both = set(sa.by_seed()) & set(sb.by_seed())
        seeds = both if seeds is None else seeds & both
    if not seeds:
        return None
    order = sorted(seeds)
    a = [math.fsum(sa.by_seed()[s] for sa, _ in pairs) / len(pairs) for s in order]
    b = [math.fsum(sb.by_seed()[s] for _, sb in pairs) / len(pairs) for s in order]
    return compare(a, b, paired=True)


def _contrast(records: Sequence[RunRecord], *, key: str, a: Any, b: Any,
              policy: str | None) -> list[tuple[dict[str, Any], _Side, _Side]]:
    """Matched settings of ``key == a`` against ``key == b`` (env key, or ``policy``),
    sorted by setting; each with the env of the setting (``key`` removed for env keys)."""
    name = key.split(".", 1)[1] if key.startswith("env.") else None
    groups: dict[str, tuple[dict[str, Any], _Side, _Side]] = {}
    for r in records:
        if policy is not None and r.policy != policy:
            continue
        v = r.get(key)
        if v != a and v != b:
            continue
        env = _env_of(r)
        sig = _sig(env, name)
        g = groups.setdefault(sig, ({k: x for k, x in env.items() if k != name}, _side(), _side()))
        _add(g[1] if v == a else g[2], r)
    out = [g for g in groups.values() if g[1].values and g[2].values]
    return sorted(out, key=lambda g: sort_key(tuple(json.dumps(g[0][k], sort_keys=True)
                                                    for k in sorted(g[0]))))


# ----------------------------------------------------------------------------- rows
def _row(kind: str, claim: str, paper: str, policy: str, setting: str, a: str, b: str,
         sign: int, eff: Effect | None, *, magnitude: float | None = None,
         failed: str = "") -> ClaimRow:
    """A row; ``magnitude``: the paper's effect 1 − a/b, for the magnitude verdict."""
    word = MAGNITUDE_VERDICTS[2]
    if eff is not None and eff.has_ci:
        word = magnitude_verdict(eff.low, eff.high, magnitude)
    text = _pct(magnitude) if magnitude is not None else "–"
    return ClaimRow(kind, claim, paper, policy, setting, a, b, sign, eff,
                    verdict(eff, expected_sign=sign), magnitude=text, magnitude_verdict=word,
                    failed=failed)


def _varying(envs: Sequence[Mapping[str, Any]]) -> str:
    """``pooled over L ∈ {1, 3}; OFDMA, PD-NOMA`` for the keys that differ among ``envs``."""
    keys = sorted({k for e in envs for k in e if any(e[k] != o.get(k) for o in envs)})
    parts = []
    for k in keys:
        vals = sorted({json.dumps(e[k]) for e in envs}, key=lambda s: sort_key(json.loads(s)))
        if k in SYMBOL:
            parts.append(f"{SYMBOL[k]} ∈ {{{', '.join(vals)}}}")
        else:
            parts.append(", ".join(_value_label(k, json.loads(v)) for v in vals))
    return f"pooled over {len(envs)} settings" + (f" ({'; '.join(parts)})" if parts else "")


def _contrast_rows(records: Sequence[RunRecord], *, kind: str, claim: str, paper: str,
                   key: str, a: Any, b: Any, a_label: str, b_label: str, sign: int,
                   policies: Sequence[str], pooled: bool = True,
                   only_default: bool = False, magnitude: float | None = None,
                   randoms: Mapping[tuple[str, int], float] | None = None) -> list[ClaimRow]:
    """Rows of one contrast ``key`` = ``a`` vs ``b``; ``randoms`` (:func:`_random_values`
    of ``records``, computed here if not given) flags the failed learners."""
    rows: list[ClaimRow] = []
    randoms = _random_values(records) if randoms is None else randoms
    name = key.split(".", 1)[1] if key.startswith("env.") else None
    pairable = name not in EPISODE_KEYS
    for pol in policies:
        matched = _contrast(records, key=key, a=a, b=b, policy=None if key == "policy" else pol)
        if not matched:
            continue
        shown = matched
        if only_default:  # the default scenario where it was run, else every matched setting
            shown = [m for m in matched if setting_label(m[0]) == "default scenario"] or matched
        label = pol if key != "policy" else "learned"
        for env, sa, sb in shown:
            rows.append(_row(kind, claim, paper, label, setting_label(env), a_label, b_label,
                             sign, _effect(sa, sb, pairable=pairable), magnitude=magnitude,
                             failed=_failed((sa, sb), randoms)))
        if pooled and pairable and len(matched) > 1:
            rows.append(_row(kind, claim, paper, label, _varying([m[0] for m in matched]),
                             a_label, b_label, sign, _pooled([(m[1], m[2]) for m in matched]),
                             magnitude=magnitude,
                             failed=_failed([s for m in matched for s in m[1:]], randoms)))
    return rows


def _axis_rows(records: Sequence[RunRecord], *, claim: str, paper: str, x: str, low_first: bool,
               policies: Sequence[str],
               randoms: Mapping[tuple[str, int], float] | None = None) -> list[ClaimRow]:
    """The extreme values of the env axis ``x`` against each other in every matched series:
    the side the paper says is better first (the smallest value if ``low_first``)."""
    name = x.split(".", 1)[1]
    sym = SYMBOL.get(name, name)
    rows: list[ClaimRow] = []
    randoms = _random_values(records) if randoms is None else randoms
    for pol in policies:
        series: dict[str, tuple[dict[str, Any], dict[Any, list[RunRecord]]]] = {}
        for r in records:
            if r.policy != pol:
                continue
            env = _env_of(r)
            g = series.setdefault(_sig(env, name), ({k: v for k, v in env.items() if k != name}, {}))
            g[1].setdefault(env[name], []).append(r)
        for env, pts in sorted(series.values(), key=lambda g: setting_label(g[0])):
            if len(pts) < 2:
                continue
            lo, hi = min(pts, key=sort_key), max(pts, key=sort_key)
            if not low_first:
                lo, hi = hi, lo
            sa, sb = _side(), _side()
            for r in pts[lo]:
                _add(sa, r)
            for r in pts[hi]:
                _add(sb, r)
            rows.append(_row("model", claim, paper, pol, setting_label(env), f"{sym} = {lo}",
                             f"{sym} = {hi}", 1,
                             _effect(sa, sb, pairable=name not in EPISODE_KEYS),
                             failed=_failed((sa, sb), randoms)))
    return rows


def _crossing(rows: Sequence[ClaimRow], ks: Sequence[int], policy: str, setting: str,
              paper: str, failed: str = "") -> ClaimRow:
    """UAV compute vs relay-only along K: where the effect changes sign (module docstring)."""
    m = [r.effect.effect for r in rows]
    lo = [r.effect.low for r in rows]
    hi = [r.effect.high for r in rows]
    span = f"K ∈ [{ks[0]}, {ks[-1]}]"

    def zero(x0, x1, y0, y1):
        return x0 + (x1 - x0) * (0 - y0) / (y1 - y0)

    cross = [zero(ks[i], ks[i + 1], m[i], m[i + 1]) for i in range(len(ks) - 1)
             if (m[i] < 0) != (m[i + 1] < 0) and m[i] != m[i + 1]]
    if cross:
        effect_text = "K* ≈ " + ", ".join(f"{c:.1f}" for c in cross)
    else:
        better = "UAV compute" if m[0] > 0 else "relay-only"
        effect_text = f"no crossing in {span} ({better} lower throughout)"
    finite = all(math.isfinite(v) for v in (*lo, *hi))
    paper_k = PAPER_MAGNITUDE["UAV compute vs relay-only: crossing"]
    if not finite:
        return ClaimRow("model", "UAV compute vs relay-only: crossing", paper, policy, setting,
                        "UAV compute", "relay-only", 1, None, VERDICTS[3], effect_text, "n/a",
                        magnitude=f"K ≈ {paper_k:.0f}", failed=failed)
    # the K where the band contains 0, by linear interpolation between the measured K
    inside = []
    grid = [ks[0] + (ks[-1] - ks[0]) * i / 400 for i in range(401)]
    for k in grid:
        j = max(i for i in range(len(ks)) if ks[i] <= k) if k < ks[-1] else len(ks) - 2
        j = min(j, len(ks) - 2)
        t = (k - ks[j]) / (ks[j + 1] - ks[j])
        low = lo[j] + t * (lo[j + 1] - lo[j])
        high = hi[j] + t * (hi[j + 1] - hi[j])
        if low <= 0 <= high:
            inside.append(k)
    if inside:
        left = f"≤ {ks[0]}" if inside[0] == ks[0] else f"{inside[0]:.1f}"
        right = f"≥ {ks[-1]}" if inside[-1] == ks[-1] else f"{inside[-1]:.1f}"
        ci_text = f"[{left}, {right}]"
    else:
        ci_text = f"none in {span}"
    # the paper's K ≈ 16: inside the interval of K* (open where it reaches the measured ends)
    if inside:
        low_k = -math.inf if inside[0] == ks[0] else inside[0]
        high_k = math.inf if inside[-1] == ks[-1] else inside[-1]
        magnitude_word = (MAGNITUDE_VERDICTS[0] if low_k <= paper_k <= high_k
                          else MAGNITUDE_VERDICTS[1])
    else:  # no K with the effect's band at 0: K* is outside the measured range or absent
        magnitude_word = MAGNITUDE_VERDICTS[1]
    relay_low = hi[0] < 0        # relay-only significantly better at the smallest K
    compute_high = lo[-1] > 0    # UAV compute significantly better at the largest K
    if relay_low and compute_high:
        word = VERDICTS[0]
    elif (lo[0] > 0 and lo[-1] > 0) or (hi[0] < 0 and hi[-1] < 0) or (lo[0] > 0 and hi[-1] < 0):
        word = VERDICTS[1]       # one mode better throughout, or the crossing the other way
    else:
        word = VERDICTS[2]
    return ClaimRow("model", "UAV compute vs relay-only: crossing", paper, policy, setting,
                    "UAV compute", "relay-only", 1, None, word, effect_text, ci_text,
                    magnitude=f"K ≈ {paper_k:.0f}", magnitude_verdict=magnitude_word,
                    failed=failed)


def _present(records: Sequence[RunRecord], candidates: Sequence[str]) -> list[str]:
    have = {r.policy for r in records}
    return [p for p in candidates if p in have]


def model_claims(records: Sequence[RunRecord], *,
                 policies: Sequence[str] = MODEL_POLICIES,
                 randoms: Mapping[tuple[str, int], float] | None = None) -> list[ClaimRow]:
    """The model claims (module docstring) over the policies that have records."""
    pols = _present(records, policies)
    randoms = _random_values(records) if randoms is None else randoms
    rows = _contrast_rows(records, kind="model", claim="PD-NOMA vs OFDMA",
                          paper="NOMA better than OFDMA", key="env.noma_users", a=2, b=1,
                          a_label="PD-NOMA", b_label="OFDMA", sign=1, policies=pols,
                          randoms=randoms)
    paper_lo = "relay-only better below ≈ 16 devices"
    paper_hi = "UAV compute ≈ 28 % better at high load"
    for pol in pols:
        matched = _contrast(records, key="env.uav_compute", a=True, b=False, policy=pol)
        per_series: dict[str, list[tuple[int, ClaimRow, _Side, _Side]]] = {}
        for env, sa, sb in matched:
            k = int(env["num_devices"])
            sign = -1 if k < 16 else 1
            row = _row("model", "UAV compute vs relay-only", paper_lo if k < 16 else paper_hi,
                       pol, setting_label(env, always=("num_devices",)), "UAV compute",
                       "relay-only", sign,
                       _effect(sa, sb, pairable=True),
                       magnitude=(PAPER_MAGNITUDE["UAV compute vs relay-only"]
                                  if k >= HIGH_LOAD_K else None),
                       failed=_failed((sa, sb), randoms))
            rows.append(row)
            rest = setting_label(env, skip=("num_devices",))
            per_series.setdefault(rest, []).append((k, row, sa, sb))
        for rest, pts in per_series.items():
            pts.sort(key=lambda p: p[0])
            if len(pts) >= 2:
                rows.append(_crossing([p[1] for p in pts], [p[0] for p in pts], pol,
                                      f"{rest}, K ∈ {{{', '.join(str(p[0]) for p in pts)}}}"
                                      if rest != "default scenario" else
                                      f"K ∈ {{{', '.join(str(p[0]) for p in pts)}}}",
                                      "relay-only better at low K, UAV compute at high K; "
                                      "crossing ≈ 16 devices",
                                      failed=_failed([s for p in pts for s in p[2:]], randoms)))
    rows += _axis_rows(records, claim="AoI vs hop-1 subcarriers F", paper="AoI falls with F",
                       x="env.hop1_subcarriers", low_first=False, policies=pols, randoms=randoms)
    rows += _axis_rows(records, claim="AoI vs hop-2 subcarriers L", paper="AoI falls with L",
                       x="env.hop2_subcarriers", low_first=False, policies=pols, randoms=randoms)
    rows += _axis_rows(records, claim="AoI vs number of devices K", paper="AoI rises with K",
                       x="env.num_devices", low_first=True, policies=pols, randoms=randoms)
    return rows


def learner_claims(records: Sequence[RunRecord], *,
                   randoms: Mapping[tuple[str, int], float] | None = None) -> list[ClaimRow]:
    """FRL vs MADDPG from scratch and on the greedy prior: the default scenario (every
    matched setting where the default was not run) and the pool of every matched setting."""
    randoms = _random_values(records) if randoms is None else randoms
    rows = []
    pairs = [("frl", "maddpg", "FRL ≈ 38 % better than MADDPG"),
             ("frl+prior", "maddpg+prior",
              "FRL ≈ 38 % better than MADDPG (both on the greedy prior)")]
    tracks = sorted({p.split("[", 1)[1].rstrip("]") for p in {r.policy for r in records}
                     if "[" in p})
    for t in tracks:  # another learning track than the profile's (policy labels ``frl[paper]``)
        pairs += [(f"{a}[{t}]", f"{b}[{t}]", f"{paper} (learning={t})") for a, b, paper in pairs[:2]]
    label = {"frl": "FRL", "maddpg": "MADDPG", "frl+prior": "FRL+prior",
             "maddpg+prior": "MADDPG+prior"}
    def name(p: str) -> str:
        base, _, track = p.partition("[")
        return label[base] + (f" [{track}" if track else "")

    groups = (("tuning", [r for r in records if r.seed < FRESH_SEEDS_FROM]),
              ("fresh", [r for r in records if r.seed >= FRESH_SEEDS_FROM]))
    for a, b, paper in pairs:
        for which, recs in groups:
            seeds = sorted({r.seed for r in recs if r.policy in (a, b)})
            if not seeds:
                continue
            span = (f"{seeds[0]}–{seeds[-1]}" if seeds == list(range(seeds[0], seeds[-1] + 1))
                    else ", ".join(map(str, seeds)))
            got = _contrast_rows(recs, kind="learner", claim=f"{name(a)} vs {name(b)}",
                                 paper=paper, key="policy", a=a, b=b, a_label=name(a),
                                 b_label=name(b), sign=1, policies=[a], only_default=True,
                                 magnitude=PAPER_MAGNITUDE["FRL vs MADDPG"], randoms=randoms)
            rows += [dataclasses.replace(r, setting=f"{r.setting}, {which} seeds {span}")
                     for r in got]
    return rows


def all_claims(records: Sequence[RunRecord]) -> list[ClaimRow]:
    """The model claims, then the learner claims (``random``'s values computed once)."""
    randoms = _random_values(records)
    return model_claims(records, randoms=randoms) + learner_claims(records, randoms=randoms)


# ----------------------------------------------------------------------------- markdown
def _pct(v: float) -> str:
    return f"{100.0 * v:+.1f} %"


def _cells(row: ClaimRow) -> list[str]:
    e = row.effect
    flag = f" ⚠ learner failed: {row.failed}" if row.failed else ""
    if row.effect_text:  # the crossing row
        return [row.policy, row.setting, f"{row.a} vs {row.b}", "–", "–", "–", row.effect_text,
                row.ci_text, "–", f"**{row.verdict}**{flag}", row.magnitude,
                row.magnitude_verdict]
    seeds = (f"{e.n} paired" if e.paired else f"{e.n}+ unpaired") if e else "0"
    ci = f"[{100 * e.low:+.1f}, {100 * e.high:+.1f}] %" if e and e.has_ci else "n/a"
    p = (f"{e.p:.3f}" if e.p >= 0.001 else f"{e.p:.1e}") if e and math.isfinite(e.p) else "n/a"
    return [row.policy, row.setting, f"{row.a} vs {row.b}", seeds,
            f"{e.mean_a:.2f}" if e else "–", f"{e.mean_b:.2f}" if e else "–",
            _pct(e.effect) if e else "–", ci, p, f"**{row.verdict}**{flag}", row.magnitude,
            row.magnitude_verdict]


HEADER = ["policy", "setting", "a vs b", "seeds", "BS AoI a", "BS AoI b", "effect 1 − a/b",
          "95 % CI", "p", "verdict", "paper", "magnitude"]


def claims_markdown(rows: Sequence[ClaimRow]) -> str:
    """One table per claim, under "Model claims" and "Learner claims" headings."""
    lines: list[str] = []
    for kind, title, intro in (
            ("model", "### Model claims",
             "Each policy on the same seeds and episodes; `greedy` and `static` are fixed "
             "policies (the effect of the model without learning noise), then the learned ones."),
            ("learner", "### Learner claims",
             "FRL and MADDPG of a row ran the same learning track (`learning=…`, named as "
             "`[track]` where it is not the profile's); what each algorithm is in each track, "
             "with its update counts: docs/algorithms.md §8. Rows on the tuning seeds (below "
             f"{FRESH_SEEDS_FROM}, where the options were chosen) and on fresh seeds are apart. "
             "The `+prior` variants learn as a "
             "residual on greedy's observation-only twin (`algo.prior=greedy`).")):
        mine = [r for r in rows if r.kind == kind]
        lines += [title, "", intro, ""]
        if not mine:
            lines += ["_no matched records_", ""]
            continue
        claims = list(dict.fromkeys(r.claim for r in mine))
        for c in claims:
            sub = [r for r in mine if r.claim == c]
            paper = CLAIM_TEXT.get(c) or "; ".join(dict.fromkeys(r.paper for r in sub))
            # the paper / magnitude columns only where the paper gives a number
            width = len(HEADER) if any(r.magnitude != "–" for r in sub) else len(HEADER) - 2
            cells = [_cells(r) for r in sub]
            # a comparison or a seed count the whole table shares: named once, above it
            pair, seeds = ({row[i] for row in cells} for i in (2, 3))
            hoist = {i for i, v in ((2, pair), (3, seeds)) if len(v) == 1 and "–" not in v}
            named = [v for i, v in ((2, pair), (3, seeds)) if i in hoist
                     and not (i == 2 and next(iter(v)) in c)]
            named = [next(iter(v)) + (" seeds" if v is seeds else "") for v in named]
            lines += [f"**{c}**" + (f" ({'; '.join(named)})" if named else "")
                      + f" — paper: {paper}.", ""]
            keep = [i for i in range(width) if i not in hoist]
            align = "|---|---|---|---:|---:|---:|---:|---|---:|---|---:|---|".strip("|").split("|")
            lines += ["| " + " | ".join(HEADER[i] for i in keep) + " |",
                      "|" + "|".join(align[i] for i in keep) + "|"]
            lines += ["| " + " | ".join(row[i] for i in keep) + " |" for row in cells]
            lines.append("")
    return "\n".join(lines).rstrip() + "\n"

"""Means and 95 % confidence intervals over seeds, paired comparisons, group-by aggregation.

The confidence half-width of n values is t_{(1+c)/2, n−1} · s/√n with s the
sample standard deviation (n − 1 in the denominator) and t the Student-t
quantile (``scipy.stats.t``). With n = 1 there is no spread to estimate, so the
half-width (and the standard deviation) are NaN — plots draw no band and tables
print "n/a".

A comparison of two policies or settings (:func:`compare`) is *paired by seed*
when both sides were evaluated on the same episodes (same seed, same scenario
draws): the effect is the mean over seeds of the per-seed relative difference
1 − a_s/b_s with its Student-t interval, and the p-value is the paired t-test on
those per-seed differences (``scipy.stats.ttest_1samp`` against 0), so that
p < 0.05 exactly when the 95 % interval excludes 0. Otherwise (e.g. different numbers of devices,
whose episodes differ) it is unpaired: the effect is 1 − mean(a)/mean(b) with a
Welch interval on the difference of the means, scaled by mean(b), and Welch's
t-test (``ttest_ind(equal_var=False)``). :func:`verdict` reads the interval:
it agrees or disagrees with a claimed sign when it excludes 0, and is
inconclusive when it straddles 0; with fewer than 2 seeds per side there is no
verdict.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping, Sequence

from scipy import stats as _st

__all__ = [
    "MeanCI",
    "Group",
    "Effect",
    "mean_ci",
    "compare",
    "verdict",
    "VERDICTS",
    "MAGNITUDE_VERDICTS",
    "magnitude_verdict",
    "group_by",
    "get_path",
    "student_t_cdf",
    "student_t_ppf",
    "normal_ppf",
    "sort_key",
]


# ----------------------------------------------------------------------------- quantiles
def student_t_cdf(t: float, df: float) -> float:
    """P(T ≤ t) for Student's t with ``df`` > 0 degrees of freedom (``inf``: normal)."""
    if df <= 0:
        raise ValueError(f"df must be > 0, got {df}")
    if math.isinf(df):
        return float(_st.norm.cdf(t))
    return float(_st.t.cdf(t, df))


def student_t_ppf(p: float, df: float) -> float:
    """Quantile of Student's t: the t with P(T ≤ t) = p (e.g. 0.975, df 2 → 4.3027)."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"p must be in (0, 1), got {p}")
    if df <= 0:
        raise ValueError(f"df must be > 0, got {df}")
    if math.isinf(df):
        return normal_ppf(p)
    return float(_st.t.ppf(p, df))


def normal_ppf(p: float) -> float:
    """Quantile of the standard normal (e.g. 0.975 → 1.95996)."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"p must be in (0, 1), got {p}")
    return float(_st.norm.ppf(p))


# ------------------------------------------------------------------------- mean and CI
@dataclass(frozen=True)
class MeanCI:
    """Sample mean with its confidence half-width (NaN for n = 1) and sample std."""

    mean: float
    half_width: float
    std: float
    n: int
    confidence: float = 0.95

    @property
    def low(self) -> float:
        return self.mean - self.half_width

    @property
    def high(self) -> float:
        return self.mean + self.half_width


def mean_ci(values: Iterable[float], *, confidence: float = 0.95) -> MeanCI:
    """Mean and Student-t confidence half-width of ``values`` (e.g. one per seed).

    Examples:
        >>> ci = mean_ci([1.0, 2.0, 3.0])
        >>> round(ci.mean, 3), round(ci.half_width, 3)
        (2.0, 2.484)
    """
    xs = [float(v) for v in values]
    n = len(xs)
    if n == 0:
        raise ValueError("mean_ci needs at least one value")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    mean = math.fsum(xs) / n
    if n == 1:
        return MeanCI(mean, math.nan, math.nan, 1, confidence)
    std = math.sqrt(math.fsum((x - mean) ** 2 for x in xs) / (n - 1))
    t = student_t_ppf(0.5 * (1.0 + confidence), n - 1)
    return MeanCI(mean, t * std / math.sqrt(n), std, n, confidence)


# ------------------------------------------------------------------------- comparisons
VERDICTS = ("agrees", "disagrees", "inconclusive", "needs ≥ 2 seeds")
"""The verdicts of :func:`verdict`, in the words the results page prints."""
MAGNITUDE_VERDICTS = ("magnitude consistent", "magnitude refuted", "–")
"""The verdicts of :func:`magnitude_verdict`: the paper's number inside the interval, outside
it, or no verdict (no number in the paper, or no interval)."""


@dataclass(frozen=True)
class Effect:
    """A comparison of ``a`` against ``b`` (lower is better, e.g. AoI): see :func:`compare`.

    ``effect`` is the relative improvement of a over b (0.38: a is 38 % lower),
    ``low``/``high`` its confidence interval (NaN without one), ``p`` the two-sided
    p-value of the t-test (NaN without one), ``n`` the number of pairs (paired) or
    the smaller side (unpaired), ``mean_a``/``mean_b`` the means of the values.
    """

    effect: float
    low: float
    high: float
    p: float
    n: int
    paired: bool
    mean_a: float
    mean_b: float
    confidence: float = 0.95

    @property
    def has_ci(self) -> bool:
        return math.isfinite(self.low) and math.isfinite(self.high)


def compare(a: Sequence[float], b: Sequence[float], *, paired: bool,
            confidence: float = 0.95) -> Effect:
    """Relative improvement of ``a`` over ``b`` with its confidence interval and p-value.

    Paired (``a[i]`` and ``b[i]`` share the seed and episodes): the effect is the
    mean of ``1 − a[i]/b[i]`` with its Student-t interval (:func:`mean_ci`), the
    p-value the paired t-test of those differences, ``scipy.stats.ttest_1samp(d, 0)``. Unpaired: ``1 − mean(a)/mean(b)``, the
    Welch–Satterthwaite interval of ``mean(b) − mean(a)`` divided by ``mean(b)``,
    and ``scipy.stats.ttest_ind(a, b, equal_var=False)``. With fewer than 2 values
    (per side, or pairs) the interval and p are NaN.

    Examples:
        >>> e = compare([6.0, 8.0, 7.0], [10.0, 10.0, 10.0], paired=True)
        >>> round(e.effect, 3), round(e.low, 3), round(e.high, 3)
        (0.3, 0.052, 0.548)
    """
    xa, xb = [float(v) for v in a], [float(v) for v in b]
    if not xa or not xb:
        raise ValueError("compare needs at least one value per side")
    ma, mb = math.fsum(xa) / len(xa), math.fsum(xb) / len(xb)
    nan = math.nan
    if paired:
        if len(xa) != len(xb):
            raise ValueError(f"paired comparison needs equal lengths, got {len(xa)} and {len(xb)}")
        ratios = [1.0 - x / y for x, y in zip(xa, xb)]
        ci = mean_ci(ratios, confidence=confidence)
        p = nan
        if len(ratios) >= 2:
            if all(r == ratios[0] for r in ratios):  # no spread: scipy would return NaN
                p = 1.0 if ratios[0] == 0 else 0.0
            else:
                with warnings.catch_warnings():  # scipy warns on nearly identical data
                    warnings.simplefilter("ignore", RuntimeWarning)
                    p = float(_st.ttest_1samp(ratios, 0.0).pvalue)
        return Effect(ci.mean, ci.low, ci.high, p, len(xa), True, ma, mb, confidence)
    effect = 1.0 - ma / mb
    n = min(len(xa), len(xb))
    if n < 2:
        return Effect(effect, nan, nan, nan, n, False, ma, mb, confidence)
    va = math.fsum((x - ma) ** 2 for x in xa) / (len(xa) - 1) / len(xa)
    vb = math.fsum((x - mb) ** 2 for x in xb) / (len(xb) - 1) / len(xb)
    se = math.sqrt(va + vb)
    if se == 0.0:
        return Effect(effect, effect, effect, 1.0 if ma == mb else 0.0, n, False, ma, mb,
                      confidence)
    df = (va + vb) ** 2 / (va ** 2 / (len(xa) - 1) + vb ** 2 / (len(xb) - 1))
    half = student_t_ppf(0.5 * (1.0 + confidence), df) * se / abs(mb)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        p = float(_st.ttest_ind(xa, xb, equal_var=False).pvalue)
    return Effect(effect, effect - half, effect + half, p, n, False, ma, mb, confidence)


def verdict(effect: Effect | None, *, expected_sign: int) -> str:
    """``agrees`` / ``disagrees`` when the interval excludes 0 on the claimed side
    (``expected_sign`` +1: a better than b) / the other; ``inconclusive`` when it
    straddles 0; ``needs ≥ 2 seeds`` without an interval (one seed, or None)."""
    if expected_sign not in (1, -1):
        raise ValueError(f"expected_sign must be +1 or -1, got {expected_sign}")
    if effect is None or not effect.has_ci:
        return VERDICTS[3]
    if effect.low > 0 or effect.high < 0:
        return VERDICTS[0] if (effect.low > 0) == (expected_sign > 0) else VERDICTS[1]
    return VERDICTS[2]


def magnitude_verdict(low: float, high: float, magnitude: float | None) -> str:
    """``magnitude consistent`` when the paper's ``magnitude`` lies in ``[low, high]``,
    ``magnitude refuted`` when outside; ``–`` without a magnitude or a finite interval (SPEC §13:
    a claim with a magnitude gets a verdict on it, not only on its direction)."""
    if magnitude is None or not (math.isfinite(low) and math.isfinite(high)):
        return MAGNITUDE_VERDICTS[2]
    return MAGNITUDE_VERDICTS[0] if low <= magnitude <= high else MAGNITUDE_VERDICTS[1]


# ---------------------------------------------------------------------------- group by
_MISSING = object()


def get_path(obj: Any, key: str, default: Any = _MISSING) -> Any:
    """``obj["a"]["b"]`` (or attributes, or ``obj.get(key)`` for objects that define it) for ``"a.b"``.

    Objects with their own ``get(key)`` (e.g. :class:`uavmec.analysis.results.RunRecord`,
    which fills environment defaults) are asked with the whole dotted key first.
    """
    getter = getattr(obj, "get", None)
    if callable(getter) and not isinstance(obj, Mapping):
        return getter(key) if default is _MISSING else getter(key, default)
    cur = obj
    for part in key.split("."):
        if isinstance(cur, Mapping) and part in cur:
            cur = cur[part]
        elif not isinstance(cur, Mapping) and hasattr(cur, part):
            cur = getattr(cur, part)
        else:
            if default is _MISSING:
                raise KeyError(key)
            return default
    return cur


def sort_key(value: Any) -> tuple:
    """Total order over mixed group keys: numbers (and bools), then strings, then the rest."""
    if isinstance(value, tuple):
        return tuple(sort_key(v) for v in value)
    if isinstance(value, (bool, int, float)):
        return (0, float(value), "")
    if isinstance(value, str):
        return (1, 0.0, value)
    return (2, 0.0, repr(value))


@dataclass(frozen=True)
class Group:
    """One group of :func:`group_by`: its key values (in ``by`` order), values and CI."""

    key: tuple
    values: tuple[float, ...]
    ci: MeanCI


def group_by(records: Iterable[Any], *, by: Sequence[str], value: str,
             confidence: float = 0.95,
             get: Callable[[Any, str], Any] | None = None) -> list[Group]:
    """Group ``records`` by the dotted keys ``by`` and summarise ``value`` per group.

    Records whose ``value`` is missing or None are skipped. Groups come sorted by key.

    Args:
        records: mappings or objects (see :func:`get_path`).
        by: grouping keys, e.g. ``("algo", "env.num_devices")``.
        value: the summarised key, e.g. ``"aoi_bs"``.
        confidence: confidence level of the half-width.
        get: key lookup, default :func:`get_path`.
    """
    get = get or get_path
    buckets: dict[tuple, list[float]] = {}
    for rec in records:
        v = get(rec, value, None) if get is get_path else get(rec, value)
        if v is None:
            continue
        key = tuple(get(rec, k) for k in by)
        buckets.setdefault(key, []).append(float(v))
    return [Group(k, tuple(vs), mean_ci(vs, confidence=confidence))
            for k, vs in sorted(buckets.items(), key=lambda kv: sort_key(kv[0]))]

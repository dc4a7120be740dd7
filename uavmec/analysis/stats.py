"""Means and 95 % confidence intervals over seeds, and group-by aggregation.

The confidence half-width of n values is t_{(1+c)/2, n−1} · s/√n with s the
sample standard deviation (n − 1 in the denominator) and t the Student-t
quantile, computed here without scipy: the t CDF from the regularised
incomplete beta function (continued fraction, Lentz's method) and the quantile
by bisection, accurate to ~1e-10. With n = 1 there is no spread to estimate, so
the half-width (and the standard deviation) are NaN — plots draw no band and
tables print "n/a".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping, Sequence

__all__ = [
    "MeanCI",
    "Group",
    "mean_ci",
    "group_by",
    "get_path",
    "student_t_cdf",
    "student_t_ppf",
    "normal_ppf",
    "sort_key",
]


# ----------------------------------------------------------------------------- quantiles
def _betacf(a: float, b: float, x: float) -> float:
    """Continued fraction of the incomplete beta function (modified Lentz)."""
    tiny, eps = 1e-300, 1e-15
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 10_000):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < eps:
            break
    return h


def _betainc(a: float, b: float, x: float) -> float:
    """Regularised incomplete beta I_x(a, b)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    log_front = (math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b)
                 + a * math.log(x) + b * math.log1p(-x))
    front = math.exp(log_front)
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _betacf(a, b, x) / a
    return 1.0 - front * _betacf(b, a, 1.0 - x) / b


def student_t_cdf(t: float, df: float) -> float:
    """P(T ≤ t) for Student's t with ``df`` > 0 degrees of freedom (``inf``: normal)."""
    if df <= 0:
        raise ValueError(f"df must be > 0, got {df}")
    if math.isinf(df):
        return 0.5 * math.erfc(-t / math.sqrt(2.0))
    tail = 0.5 * _betainc(0.5 * df, 0.5, df / (df + t * t))
    return 1.0 - tail if t > 0 else tail


def _bisect(cdf: Callable[[float], float], p: float) -> float:
    """Smallest x ≥ 0 with cdf(x) ≥ p, for p ∈ (0.5, 1), by bracketing then bisection."""
    lo, hi = 0.0, 1.0
    while cdf(hi) < p:
        lo, hi = hi, 2.0 * hi
        if hi > 1e12:
            return math.inf
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if cdf(mid) < p:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-12 * max(1.0, hi):
            break
    return 0.5 * (lo + hi)


def student_t_ppf(p: float, df: float) -> float:
    """Quantile of Student's t: the t with P(T ≤ t) = p (e.g. 0.975, df 2 → 4.3027)."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"p must be in (0, 1), got {p}")
    if p == 0.5:
        return 0.0
    if p < 0.5:
        return -student_t_ppf(1.0 - p, df)
    return _bisect(lambda x: student_t_cdf(x, df), p)


def normal_ppf(p: float) -> float:
    """Quantile of the standard normal (e.g. 0.975 → 1.95996)."""
    return student_t_ppf(p, math.inf)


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

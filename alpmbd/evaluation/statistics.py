"""Summary statistics of episodes and seeds: means, Student-t intervals, correlations, JSON-safe floats.

Pure NumPy and the standard library (no JAX): every evaluation, sweep and table reports through these.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from alpmbd import validation


def mean_std(values: Iterable[Any]) -> dict:
    """``{"mean", "std", "n"}`` of the values that are not None (population std); None fields when empty."""
    vals = [float(v) for v in values if v is not None]
    if not vals:
        return {"mean": None, "std": None, "n": 0}
    return {"mean": float(np.mean(vals)), "std": float(np.std(vals)), "n": len(vals)}


def student_t_coverage(t: float, df: int) -> float:
    """``P(|X| <= t)`` for ``X`` Student-t distributed with ``df >= 1`` (integer) degrees of freedom.

    The exact finite sums for integer ``df`` (Abramowitz and Stegun 26.7.3 and 26.7.4), with
    ``theta = atan(t / sqrt(df))``.
    """
    validation.check_int_at_least("df", df, 1)
    df = int(df)
    theta = math.atan(abs(float(t)) / math.sqrt(df))
    c2 = math.cos(theta) ** 2
    if df % 2:  # odd: (2 / pi) (theta + sin cos (1 + 2/3 cos^2 + 2*4/(3*5) cos^4 + ...)), no sum for df = 1
        term, total = 1.0, 0.0
        for k in range(1, (df - 1) // 2 + 1):
            total += term
            term *= c2 * (2 * k) / (2 * k + 1)
        return 2.0 / math.pi * (theta + math.sin(theta) * math.cos(theta) * total)
    term, total = 1.0, 0.0  # even: sin (1 + 1/2 cos^2 + 1*3/(2*4) cos^4 + ...)
    for k in range(1, df // 2 + 1):
        total += term
        term *= c2 * (2 * k - 1) / (2 * k)
    return math.sin(theta) * total


def student_t_quantile(level: float, df: int) -> float:
    """The half-width ``t`` of the two-sided ``level`` interval of Student's t: ``P(|X| <= t) = level``.

    E.g. 12.71 for ``df = 1``, 4.30 for ``df = 2`` at ``level = 0.95``; found by bisection to
    ``1e-12`` relative.

    Raises:
      InputError: for ``level`` outside ``(0, 1)`` or ``df < 1``.
    """
    level = float(level)
    if not 0.0 < level < 1.0:
        raise validation.InputError(f"level must be in (0, 1), got {level}.")
    validation.check_int_at_least("df", df, 1)
    lo, hi = 0.0, 1.0
    while student_t_coverage(hi, df) < level:
        hi *= 2.0
    while hi - lo > 1e-12 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if student_t_coverage(mid, df) < level else (lo, mid)
    return 0.5 * (lo + hi)


def t_interval(values: Iterable[Any], level: float = 0.95) -> dict:
    """``{"mean", "low", "high", "n"}``: the mean of the values that are not None and its Student-t interval.

    The ``level`` interval ``mean +- t sd / sqrt(n)`` with ``n - 1`` degrees of freedom and the
    sample std (``ddof = 1``): exact for normal values, and the right width for few of them
    (e.g. paired differences over 3 to 5 seeds, where the normal ``1.96`` is too narrow).
    With fewer than two values ``low`` and ``high`` are None.
    """
    vals = np.asarray([float(v) for v in values if v is not None], np.float64)
    if vals.size == 0:
        return {"mean": None, "low": None, "high": None, "n": 0}
    mean = float(vals.mean())
    if vals.size < 2:
        return {"mean": mean, "low": None, "high": None, "n": 1}
    half = student_t_quantile(level, vals.size - 1) * float(vals.std(ddof=1)) / math.sqrt(vals.size)
    return {"mean": mean, "low": mean - half, "high": mean + half, "n": int(vals.size)}


def format_interval(d: dict, fmt: str = ".2f", prefix: str = "") -> str:
    """``mean [low, high]`` of a :func:`t_interval` result (``prefix`` before the bounds, e.g. ``"95% CI "``);
    ``mean`` alone below two values, ``n/a`` without any."""
    if d["mean"] is None:
        return "n/a"
    if d["low"] is None:
        return format(d["mean"], fmt)
    return f"{d['mean']:{fmt}} [{prefix}{d['low']:{fmt}}, {d['high']:{fmt}}]"


def json_float(x: Any) -> float | None:
    """``float(x)``, or None when it is not finite (JSON has no NaN)."""
    x = float(x)
    return x if math.isfinite(x) else None


def correlation(a: np.ndarray, b: np.ndarray) -> float | None:
    """Pearson correlation, ``None`` when either side is constant."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    ok = np.isfinite(a) & np.isfinite(b)
    a, b = a[ok], b[ok]
    if len(a) < 3 or a.std() == 0 or b.std() == 0:
        return None
    return float(np.corrcoef(a, b)[0, 1])

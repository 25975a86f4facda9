"""Timing helpers shared by the benchmark scripts (medians after warm-up)."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def median_ms(fn: Callable[[], object], repeats: int, warmup: int = 2) -> dict:
    """Run ``fn`` ``warmup`` times, then time ``repeats`` calls; returns median/p95/min in ms."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append((time.perf_counter() - start) * 1e3)
    times.sort()
    return {
        "median_ms": statistics.median(times),
        "p95_ms": times[min(len(times) - 1, int(0.95 * len(times)))],
        "min_ms": times[0],
        "repeats": repeats,
    }


def linear_fit(xs: list[float], ys: list[float]) -> dict:
    """Least-squares line ``y = a + b x`` and its R^2 (to show linear growth in T)."""
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    sxy = sum((x - mx) * (y - my) for x, y in zip(xs, ys, strict=True))
    slope = sxy / sxx
    intercept = my - slope * mx
    ss_res = sum((y - intercept - slope * x) ** 2 for x, y in zip(xs, ys, strict=True))
    ss_tot = sum((y - my) ** 2 for y in ys)
    return {"intercept_ms": intercept, "slope_ms_per_T": slope, "r2": 1 - ss_res / ss_tot if ss_tot else 1.0}

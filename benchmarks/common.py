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


def time_iterations(runs: dict, iterations: int) -> tuple[dict[str, float], dict]:
    """Median seconds per call of each ``name: (step, state)`` in ``runs``, alternating between them,
    and each name's last state.

    Each ``step(state) -> (state, metrics)`` is called once untimed (the compile), then
    ``iterations`` times per name, in turn, so drift hits every name alike.
    """
    import jax
    import numpy as np

    states, times = {}, {name: [] for name in runs}
    for name, (step, state) in runs.items():
        state, metrics = step(state)
        jax.block_until_ready(metrics)
        states[name] = state
    for _ in range(iterations):
        for name, (step, _) in runs.items():
            start = time.perf_counter()
            states[name], metrics = step(states[name])
            jax.block_until_ready(metrics)
            times[name].append(time.perf_counter() - start)
    return {name: float(np.median(t)) for name, t in times.items()}, states

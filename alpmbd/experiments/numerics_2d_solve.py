"""The 2-D study's solves: the REINFORCE quality function and the evaluation of a fixed ``(T, schedule)``.

The problem is :mod:`alpmbd.tasks.numeric2d`; the settings are a
:class:`~alpmbd.experiments.numerics_2d_config.Numerics2DConfig`.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import sampler, schedules, validation
from alpmbd.adaptive import reinforce
from alpmbd.experiments.numerics_2d_config import NEAR_RADIUS, SUCCESS_RADIUS, Numerics2DConfig
from alpmbd.tasks import numeric2d


def quality_fn(config: Numerics2DConfig) -> reinforce.QualityFn:
    """One solve of the 2-D problem from the start, scored by :func:`numeric2d.quality`.

    The same function object for equal sampler settings (so compiled updates are reused).
    """
    return _quality_fn(config.num_samples, config.temperature)


@functools.lru_cache(maxsize=8)
def _quality_fn(num_samples: int, temperature: float) -> reinforce.QualityFn:
    cfg = sampler.SamplerConfig(num_samples=num_samples, temperature=temperature, weighting="raw")
    return reinforce.sampler_quality(
        numeric2d.reward,
        jnp.asarray([numeric2d.START], jnp.float32),
        cfg,
        lambda mean: numeric2d.quality(mean[0]),
        numeric2d.constraint,
        lambda mean: numeric2d.feasible(mean[0]),
    )


@functools.lru_cache(maxsize=8)
def _solver(config: Numerics2DConfig, kind: str):
    cfg = config.sampler_config(history=config.history_rows)
    init = jnp.asarray([numeric2d.START], jnp.float32)

    def one(key, T, schedule):
        return sampler.sample(numeric2d.reward, key, init, T, schedule, cfg, numeric2d.constraint)

    return jax.jit(jax.vmap(one, in_axes=(0, None, None)))


def solve_seeds(config: Numerics2DConfig, T: int, schedule: schedules.Schedule, keys: jax.Array):
    """Solve from the start once per key with per-level history; leading axis = seeds.

    ``T`` (at most ``config.history_rows + 1``) and the schedule parameters are traced, so
    every policy of one schedule kind shares one compiled solve.
    """
    if not 2 <= T <= config.history_rows + 1:
        raise validation.InputError(f"T must lie in 2 .. {config.history_rows + 1} here, got {T}.")
    schedule = jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float32), schedule)
    return _solver(config, schedule.name)(keys, jnp.int32(T), schedule)


@jax.jit
def _scores(final: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """``(J, feasible, quality)`` of final solutions ``(S, 2)``, each ``(S,)``."""
    return numeric2d.objective(final), numeric2d.feasible(final), numeric2d.quality(final)


def evaluate(config: Numerics2DConfig, T: int, schedule: schedules.Schedule, key: jax.Array) -> tuple[dict, dict]:
    """Evaluate a fixed ``(T, schedule)`` on ``eval_seeds`` solves; returns (metrics, plot data)."""
    sampler.check_inputs(np.zeros((1, 2)), T, schedule)
    result = solve_seeds(config, T, schedule, jax.random.split(key, config.eval_seeds))
    final = np.asarray(result.mean[:, 0, :], dtype=float)
    opt = np.asarray(numeric2d.optimum())
    J, ok, q = (np.asarray(a) for a in _scores(result.mean[:, 0, :]))
    dist = np.linalg.norm(final - opt, axis=1)
    hist = result.info.history
    last = np.asarray(hist.samples[:, T - 2, :, 0, :], dtype=float)  # (seeds, N, 2): level 1
    last_dist = np.linalg.norm(last - opt, axis=-1)
    last_spread = np.sqrt(np.mean(np.sum((last - last.mean(axis=1, keepdims=True)) ** 2, axis=-1), axis=1))
    J_star = float(_scores(jnp.asarray([opt], jnp.float32))[0][0])
    metrics = {
        "T": int(T),
        "stds": [float(s) for s in schedule.stds(T)],
        "objective_mean": float(J.mean()),
        "objective_std": float(J.std()),
        "regret_mean": float(J.mean() - J_star),
        "quality_mean": float(q.mean()),
        "augmented_reward": float(q.mean() - config.reinforce.w_T * T / config.T_max),
        "feasible_rate": float(ok.mean()),
        "distance_mean": float(dist.mean()),
        "distance_median": float(np.median(dist)),
        "success_rate": float(np.mean(dist < SUCCESS_RADIUS)),
        "last_level_near_optimum": float(np.mean(last_dist < NEAR_RADIUS)),
        "last_level_spread": float(last_spread.mean()),
        "fallback_levels_mean": float(np.asarray(result.info.num_fallback).mean()),
        "eval_seeds": config.eval_seeds,
    }
    shown = int(np.argmin(np.abs(dist - np.median(dist))))  # a representative seed
    plot_data = {
        "samples": np.asarray(hist.samples[shown, :, :, 0, :]),
        "weights": np.asarray(hist.weights[shown]),
        "mean": np.asarray(hist.mean[shown, :, 0, :]),
        "level": np.asarray(hist.level[shown]),
        "std": np.asarray(hist.std[shown]),
        "final": final,
    }
    return metrics, plot_data


def problem_summary() -> dict:
    """The problem's parameters and reference points (for the JSON)."""
    opt = numeric2d.optimum()
    loc = numeric2d.local_optimum()
    return {
        "objective": "J(x) = -sum_m depth_m exp(-|x - c_m|^2 / (2 width_m^2))",
        "modes": [{"depth": d, "centre": [c0, c1], "width": w} for d, c0, c1, w in numeric2d.MODES],
        "constraint": "3 x0 - x1 >= 2",
        "box": list(numeric2d.DOMAIN),
        "start": list(numeric2d.START),
        "optimum": list(opt),
        "J_optimum": float(numeric2d.objective(jnp.asarray(opt, jnp.float32))),
        "local_optimum": list(loc),
        "J_local_optimum": float(numeric2d.objective(jnp.asarray(loc, jnp.float32))),
        "quality": "-J if feasible else -1 - max(0, 2 - (3 x0 - x1))",
        "success_radius": SUCCESS_RADIUS,
        "near_radius": NEAR_RADIUS,
    }

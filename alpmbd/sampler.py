"""The one sampler loop of VP-MBD, LP-MBD, MPPI and CEM.

::

    Ybar <- init
    for level i = T-1, ..., 1:                 # T - 1 iterations
        Y0_k = clip(Ybar + sigma_i * eps_k)     # k = 1..N
        R_k  = reward(Y0_k)
        w    = weights(R)
        Ybar = sum_k w_k Y0_k
    return Ybar

A *method* is a schedule (:mod:`alpmbd.schedules`) plus a :class:`SamplerConfig`
(weighting, temperature, sample count, bounds). ``T`` and the schedule parameters are
traced: changing them between calls never recompiles, and the loop runs exactly
``T - 1`` iterations (a ``while`` loop), so a solve's cost is linear in ``T``.

Two entry points:

* :func:`sample` -- the pure function, to call inside your own ``jit``/``vmap``/``scan``;
* :class:`Solver` -- a compiled, input-checked wrapper for one reward function.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import noise, validation, weighting
from alpmbd import schedules as schedules_lib

Array = jax.Array
RewardFn = Callable[[Array], Array]
"""Batched reward: control sequences ``(N, H, nu)`` in normalized units -> rewards ``(N,)``."""
ConstraintFn = Callable[[Array], Array]
"""Batched constraint violation: ``(N, H, nu)`` -> ``(N,)``, 0 where feasible, > 0 otherwise."""


@dataclasses.dataclass(frozen=True)
class SamplerConfig:
    """Static settings of the sampler loop (hashable; changing them recompiles).

    Attributes:
      num_samples: ``N``, samples per level, >= 1.
      temperature: ``lambda`` of the weighting, > 0.
      weighting: ``"normalized"`` (MBD reference: softmax of standardized rewards),
        ``"raw"`` (``exp(R / lambda)``) or ``"elite"`` (CEM: mean of the top-k).
      elite_fraction: fraction of samples kept as elites by ``"elite"``, in (0, 1].
      elite_count: a fixed number of elites instead (``1 .. num_samples``; 0: by ``elite_fraction``), as the
        MBD reference's CEM keeps its top 10 whatever ``N``.
      adapt_std: CEM's std update: the next level's proposal std is the (per element)
        std of the weighted samples instead of the schedule's.
      min_std: floor of the adapted std (``adapt_std`` only), >= 0.
      low, high: box bounds of the decision variable (normalized units); samples are
        clipped to it.
      history: how many levels of per-level history to record (0 = none); must be at
        least ``T - 1`` to see every level. Costs ``history * N * H * nu`` floats.
      noise: ``"counter"`` (fast keyed-hash normals, :mod:`alpmbd.noise`) or ``"jax"``
        (plain ``jax.random.normal`` from the generator the key carries: threefry2x32,
        philox4x32, rbg or unsafe_rbg). Both are deterministic given the key. The former
        name ``"threefry"`` is accepted and stored as ``"jax"`` (same numbers for a
        threefry key, and the same compiled solve).
    """

    num_samples: int = 100
    temperature: float = 0.1
    weighting: str = "normalized"
    elite_fraction: float = 0.1
    elite_count: int = 0
    adapt_std: bool = False
    min_std: float = 0.01
    low: float = -1.0
    high: float = 1.0
    history: int = 0
    noise: str = "counter"

    def __post_init__(self) -> None:
        validation.check_int_at_least("num_samples", self.num_samples, 1)
        validation.check_positive("temperature", self.temperature)
        validation.check_choice("weighting", self.weighting, tuple(weighting.WEIGHTINGS))
        validation.check_half_open_interval("elite_fraction", self.elite_fraction, 0.0, 1.0)
        validation.check_int_at_least("elite_count", self.elite_count, 0)
        if self.elite_count > self.num_samples:
            raise validation.InputError(
                f"elite_count must be at most num_samples = {self.num_samples}, got {self.elite_count}."
            )
        if not self.min_std >= 0:
            raise validation.InputError(f"min_std must be >= 0, got {self.min_std!r}.")
        validation.check_bounds("bounds", self.low, self.high)
        validation.check_int_at_least("history", self.history, 0)
        object.__setattr__(self, "noise", noise.canonical_source(self.noise))

    @property
    def num_elites(self) -> int:
        """``k`` of the elite weighting: ``elite_count`` if set, else ``max(1, round(elite_fraction * N))``."""
        if self.elite_count:
            return self.elite_count
        return max(1, int(round(self.elite_fraction * self.num_samples)))


class History(NamedTuple):
    """Per-iteration record; row ``j`` is the level ``T-1-j``. Rows past ``T-1`` are NaN.

    Attributes:
      level: ``(C,)`` noise level sampled at each row (-1 where unused).
      std: ``(C,)`` proposal std (mean over elements when the std is adapted).
      samples: ``(C, N, H, nu)`` clipped samples.
      rewards: ``(C, N)`` their rewards.
      weights: ``(C, N)`` their weights.
      mean: ``(C, H, nu)`` the weighted mean after the row's update.
    """

    level: Array
    std: Array
    samples: Array
    rewards: Array
    weights: Array
    mean: Array


class SampleInfo(NamedTuple):
    """Diagnostics of one solve (all scalars unless noted).

    Attributes:
      levels: number of sampling iterations run, ``T - 1``.
      final_reward: reward of the returned mean sequence.
      best_reward: best finite reward among all feasible samples drawn.
      mean_reward: mean finite reward of the samples at the last level (level 1).
      num_fallback: levels at which no sample was feasible, so the least-violating
        samples were weighted instead.
      num_nonfinite: samples whose reward or violation was not finite (zero weight).
      history: a :class:`History`, or ``None`` when ``SamplerConfig.history == 0``.
    """

    levels: Array
    final_reward: Array
    best_reward: Array
    mean_reward: Array
    num_fallback: Array
    num_nonfinite: Array
    history: History | None


class SampleResult(NamedTuple):
    """Output of a solve.

    Attributes:
      mean: ``(H, nu)`` the optimized control sequence (normalized units).
      info: :class:`SampleInfo` diagnostics.
    """

    mean: Array
    info: SampleInfo


def _weights(config: SamplerConfig, scores: Array, valid: Array) -> Array:
    return weighting.WEIGHTINGS[config.weighting](scores, valid, config.temperature, config.num_elites)


def sample(
    reward_fn: RewardFn,
    key: Array,
    init_mean: Array,
    T: Array | int,
    schedule: schedules_lib.Schedule,
    config: SamplerConfig,
    constraint_fn: ConstraintFn | None = None,
) -> SampleResult:
    """Run the sampler loop: ``T - 1`` levels from ``T-1`` down to 1. Pure; jit/vmap-able.

    Args:
      reward_fn: batched reward ``(N, H, nu) -> (N,)``; higher is better.
      key: a JAX PRNG key.
      init_mean: ``(H, nu)`` initial mean (zeros, or a warm start), normalized units.
      T: number of noise levels, clean level included (``T >= 2``); traced.
      schedule: a VP, LP or constant schedule; its parameters are traced.
      config: static sampler settings.
      constraint_fn: optional batched violation ``(N, H, nu) -> (N,)``, 0 = feasible.
        Infeasible samples get zero weight; if none is feasible at a level, the weights
        are computed on ``-violation`` (the least-violating samples win) and the level is
        counted in ``info.num_fallback``.

    Returns:
      A :class:`SampleResult` with the final mean ``(H, nu)`` and diagnostics.
    """
    init_mean = jnp.asarray(init_mean, jnp.float32)
    H, nu = init_mean.shape
    N = config.num_samples
    T = jnp.asarray(T, jnp.int32)
    C = config.history

    def score(Y: Array) -> tuple[Array, Array, Array]:
        rewards = reward_fn(Y)
        if constraint_fn is None:
            violation = jnp.zeros_like(rewards)
        else:
            violation = constraint_fn(Y)
        return rewards, violation, jnp.isfinite(rewards) & jnp.isfinite(violation)

    words = noise.key_words(key) if config.noise == "counter" else None

    def draw(j: Array) -> Array:
        if config.noise == "counter":
            return noise.counter_normal(words, j, (N, H, nu))
        return noise.jax_normal(key, j, (N, H, nu))

    def body(j, carry):
        mean, std_adapted, sched_state, best, mean_r, n_fb, n_nf, hist = carry
        level = T - 1 - j
        sigma, sched_state = schedule.step(sched_state, level, T)
        std = std_adapted if config.adapt_std else sigma
        with jax.named_scope("noise"):  # scopes name the parts in profiles (benchmarks/step_profile.py)
            eps = draw(j)
            Y = jnp.clip(mean + std * eps, config.low, config.high)
        with jax.named_scope("reward"):
            rewards, violation, finite = score(Y)
        with jax.named_scope("weights"):
            feasible = finite & (violation <= 0)
            any_feasible = feasible.any()
            scores = jnp.where(any_feasible, rewards, -violation)
            valid = jnp.where(any_feasible, feasible, finite)
            w = _weights(config, scores, valid)
        with jax.named_scope("update"):
            total = w.sum()
            new_mean = jnp.where(total > 0, jnp.einsum("n,nhu->hu", w, Y), mean)
            if config.adapt_std:
                var = jnp.einsum("n,nhu->hu", w, (Y - new_mean) ** 2)
                std_adapted = jnp.where(total > 0, jnp.maximum(jnp.sqrt(var), config.min_std), std_adapted)
        finite_r = jnp.where(feasible, rewards, -jnp.inf)
        best = jnp.maximum(best, finite_r.max())
        mean_r = jnp.where(finite, rewards, 0.0).sum() / jnp.maximum(finite.sum(), 1)
        n_fb = n_fb + (~any_feasible).astype(jnp.int32)
        n_nf = n_nf + (~finite).sum().astype(jnp.int32)
        if C:
            row = jnp.minimum(j, C - 1)
            write = j < C
            hist = History(
                level=hist.level.at[row].set(jnp.where(write, level, hist.level[row])),
                std=hist.std.at[row].set(jnp.where(write, jnp.mean(std), hist.std[row])),
                samples=hist.samples.at[row].set(jnp.where(write, Y, hist.samples[row])),
                rewards=hist.rewards.at[row].set(jnp.where(write, rewards, hist.rewards[row])),
                weights=hist.weights.at[row].set(jnp.where(write, w, hist.weights[row])),
                mean=hist.mean.at[row].set(jnp.where(write, new_mean, hist.mean[row])),
            )
        return new_mean, std_adapted, sched_state, best, mean_r, n_fb, n_nf, hist

    if C:
        nan = jnp.float32(jnp.nan)
        hist0 = History(
            level=jnp.full((C,), -1, jnp.int32),
            std=jnp.full((C,), nan),
            samples=jnp.full((C, N, H, nu), nan),
            rewards=jnp.full((C, N), nan),
            weights=jnp.full((C, N), nan),
            mean=jnp.full((C, H, nu), nan),
        )
    else:
        hist0 = None
    std0 = jnp.broadcast_to(schedule.step(schedule.start(T), T - 1, T)[0], (H, nu)).astype(jnp.float32)
    carry0 = (
        init_mean,
        std0,
        schedule.start(T),
        jnp.float32(-jnp.inf),
        jnp.float32(jnp.nan),
        jnp.int32(0),
        jnp.int32(0),
        hist0,
    )
    mean, _, _, best, mean_r, n_fb, n_nf, hist = jax.lax.fori_loop(0, T - 1, body, carry0)
    final_reward = reward_fn(mean[None])[0]
    info = SampleInfo(
        levels=T - 1,
        final_reward=final_reward,
        best_reward=best,
        mean_reward=mean_r,
        num_fallback=n_fb,
        num_nonfinite=n_nf,
        history=hist,
    )
    return SampleResult(mean=mean, info=info)


def as_f32(x: Any) -> Any:
    """``x`` as float32 without a device transfer for Python/NumPy values (cheap per call).

    ``jnp.asarray`` on a Python scalar dispatches a device transfer; a NumPy
    array is handed to the compiled function by ``jit``'s fast path. JAX arrays are cast
    with ``astype`` (a no-op when they are float32 already).
    """
    return x.astype(jnp.float32) if isinstance(x, jax.Array) else np.asarray(x, np.float32)


def as_f32_tree(tree: Any) -> Any:
    """:func:`as_f32` on every leaf of ``tree`` (a schedule)."""
    return jax.tree_util.tree_map(as_f32, tree)


def as_i32(x: Any) -> Any:
    """``x`` as int32 (NumPy for Python/NumPy values, see :func:`as_f32`)."""
    return x.astype(jnp.int32) if isinstance(x, jax.Array) else np.asarray(x, np.int32)


def check_inputs(
    init_mean: Array | np.ndarray,
    T: Array | int,
    schedule: schedules_lib.Schedule,
    shape: tuple[int, int] | None = None,
) -> None:
    """Validate concrete inputs of a solve; raises :class:`~alpmbd.validation.InputError`.

    Checks ``T >= 2``, the schedule's parameters and that its stds are finite in float32 at
    this ``T`` (:func:`alpmbd.schedules.check_float32`), and ``init_mean``'s shape.
    """
    schedules_lib.check_float32(schedule, T)
    init_shape = tuple(np.shape(init_mean))
    validation.check_shape("init_mean", init_shape, shape if shape is not None else (None, None))


class Solver:
    """A compiled solve for one reward function and sampler configuration.

    Example::

        solver = Solver(reward_fn, SamplerConfig(num_samples=256))
        result = solver(jax.random.key(0), jnp.zeros((H, nu)), T=20, schedule=LPSchedule(1.8))
        result.mean            # (H, nu)
        result.info.final_reward

    ``T`` and the schedule's parameters may change between calls without recompiling
    (a new schedule *kind* compiles once more). Inputs are checked before compiling.
    """

    def __init__(
        self,
        reward_fn: RewardFn,
        config: SamplerConfig = SamplerConfig(),
        constraint_fn: ConstraintFn | None = None,
    ) -> None:
        self.reward_fn = reward_fn
        self.config = config
        self.constraint_fn = constraint_fn
        self.trace_count = 0

        def solve(key, init_mean, T, schedule):
            self.trace_count += 1
            return sample(reward_fn, key, init_mean, T, schedule, config, constraint_fn)

        self._solve = jax.jit(solve)

    def __call__(self, key: Array, init_mean: Array, T: Array | int, schedule: schedules_lib.Schedule) -> SampleResult:
        """Solve from ``init_mean`` ``(H, nu)`` with ``T`` levels; see :func:`sample`."""
        check_inputs(init_mean, T, schedule)
        return self._solve(key, as_f32(init_mean), as_i32(T), as_f32_tree(schedule))

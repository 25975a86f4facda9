"""The headroom of adaptivity: an oracle scheduler, and best-of-K fixed solves as its comparators.

**The oracle** chooses ``(T, sigma_max)`` of LP-MBD at every step from a grid, knowing what
each choice would give at that very state, and applies its choice to a *fresh* solve:

1. *probe*: from the step's state and warm start, solve ``probes`` times at every grid
   point, each with its own key (folded from the step's choice key, so independent of the
   applied solve); a point's *outcome* is the mean planning reward of its probe plans;
2. *choose*: the cheapest point (fewest levels ``T``; at equal ``T`` the higher outcome)
   whose outcome is within ``tolerance`` of the best: ``outcome >= best - tolerance |best|``
   (:func:`cheapest_sufficient`);
3. *apply*: solve once more at the chosen point with the step's solve key and apply that plan.

The outcome is the planning reward: the reward the planner's exact model (static
obstacles, the vehicle's own dynamics) predicts for the plan over the horizon, the very
quantity every solve maximizes, available without simulating further. Because the applied
solve is fresh, the oracle does not select the noise of what it applies: its gain over a
fixed schedule is the gain of choosing ``T`` and ``sigma_max``, not of keeping the luckiest of
several random solves. That second gain is what **best-of-K** measures: ``K`` solves at one
fixed point, the plan with the best planning reward applied, at ``K`` times the compute.

Compute is counted as the noise levels (and so sample rollouts, ``N`` per level) the applied
plan cost: the oracle's ``T``, best-of-K's ``K T``. The oracle's probes are the price of
knowing the answer, not of acting on it (:data:`OracleGrid.probe_levels` per step; the
benchmark in ``benchmarks/train.py`` times them).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import jax
import jax.numpy as jnp

from alpmbd import methods as methods_lib
from alpmbd import mpc, schedules, validation
from alpmbd import sampler as sampler_lib
from alpmbd.tasks.base import MPCTask

Array = jax.Array

ORACLE_TS: tuple[int, ...] = (3, 5, 9, 13, 17, 25)
"""The oracle's ``T`` values (the fixed sweep's range, and the schedules between)."""

ORACLE_SIGMAS: tuple[float, ...] = (0.3, 0.8)
"""The oracle's ``sigma_max`` values: the best fixed one on ``val`` at every ``T`` (0.3), and the
wide one the guard falls back to (0.8)."""

PROBE_KEY = 0x0AC1E
"""Folded into a step's choice key for the oracle's probe solves."""


@dataclasses.dataclass(frozen=True)
class OracleGrid:
    """The oracle's choices and its rule.

    Attributes:
      Ts: ``T`` values, each >= 2, increasing.
      sigmas: LP ``sigma_max`` values, each > 0.
      probes: probe solves per grid point, >= 1 (their mean planning reward is the outcome).
      tolerance: relative shortfall from the best outcome still counted sufficient, >= 0.
    """

    Ts: tuple[int, ...] = ORACLE_TS
    sigmas: tuple[float, ...] = ORACLE_SIGMAS
    probes: int = 1
    tolerance: float = 0.1

    def __post_init__(self) -> None:
        check_grid(self.Ts, self.sigmas, self.probes, self.tolerance)

    @property
    def probe_levels(self) -> int:
        """Noise levels of all probe solves of one step: ``probes * len(sigmas) * sum(T - 1)``."""
        return self.probes * len(self.sigmas) * sum(T - 1 for T in self.Ts)


def check_grid(Ts: tuple[int, ...], sigmas: tuple[float, ...], probes: int, tolerance: float) -> None:
    """Refuse, in one sentence, an oracle grid: no ``T`` or no ``sigma_max``, a ``T < 2``, ``Ts`` not increasing,
    a ``sigma_max <= 0``, fewer than 1 probe, a tolerance outside ``[0, 1)``."""
    if not Ts or not sigmas:
        raise validation.InputError("the oracle's grid needs at least one T and one sigma_max.")
    for T in Ts:
        validation.check_int_at_least("oracle T", T, 2)
    if list(Ts) != sorted(set(Ts)):
        raise validation.InputError(f"the oracle's Ts must increase, each once, got {Ts}.")
    validation.check_positive("oracle sigma_max", sigmas)
    validation.check_int_at_least("oracle probes", probes, 1)
    if not 0.0 <= float(tolerance) < 1.0:
        raise validation.InputError(f"the oracle's tolerance must lie in [0, 1), got {tolerance!r}.")


def cheapest_sufficient(cost: Array, outcome: Array, tolerance: float) -> Array:
    """Index of the cheapest choice whose outcome is within ``tolerance`` of the best. Pure.

    Args:
      cost: ``(C,)`` compute of each choice (e.g. ``T``).
      outcome: ``(C,)`` higher is better; non-finite outcomes never suffice.
      tolerance: sufficient means ``outcome >= best - tolerance * |best|``.

    Returns:
      The index (int32 scalar); at equal cost the higher outcome wins.
    """
    finite = jnp.isfinite(outcome)
    best = jnp.max(jnp.where(finite, outcome, -jnp.inf))
    enough = finite & (outcome >= best - tolerance * jnp.abs(best))
    # lexicographic: lowest cost, then highest outcome
    key = jnp.where(enough, cost.astype(jnp.float32), jnp.inf)
    cheapest = jnp.min(key)
    tied = enough & (key == cheapest)
    return jnp.argmax(jnp.where(tied, outcome, -jnp.inf)).astype(jnp.int32)


def oracle_choice(
    task: MPCTask, config: mpc.MPCConfig, grid: OracleGrid, state, plan: Array, k_choose: Array
) -> tuple[Array, Array]:
    """The oracle's ``(T, sigma_max)`` at ``state`` from the warm start ``plan``, decided on probe solves. Pure."""
    sigmas = jnp.asarray(grid.sigmas, jnp.float32)
    n_s, K = len(grid.sigmas), grid.probes
    outcomes = []
    for T in grid.Ts:  # one vmap per T: no solve runs more levels than its own
        keys = jax.random.split(jax.random.fold_in(jax.random.fold_in(k_choose, PROBE_KEY), T), n_s * K)

        def probe(sigma, k, T=T):
            return mpc.plan_step(task, config, k, state, plan, T, schedules.LPSchedule(sigma))[2].plan_reward

        rewards = jax.vmap(probe)(jnp.repeat(sigmas, K), keys)
        outcomes.append(jnp.mean(rewards.reshape(n_s, K), axis=1))
    outcome = jnp.concatenate(outcomes)  # (nT * nS,), T-major
    cost = jnp.repeat(jnp.asarray(grid.Ts, jnp.int32), n_s)
    pick = cheapest_sufficient(cost, outcome, grid.tolerance)
    return cost[pick], jnp.tile(sigmas, len(grid.Ts))[pick]


def oracle_step(
    task: MPCTask, config: mpc.MPCConfig, grid: OracleGrid, state, plan: Array, k_choose: Array, k_solve: Array
) -> tuple[Array, Array, mpc.StepInfo]:
    """One oracle step (module docstring): probe every grid point, choose, apply a fresh solve. Pure.

    Returns ``(u (nu,), plan (H, nu), StepInfo)``; ``info.T`` and ``info.sigma_max`` are the choice.
    """
    T, sigma = oracle_choice(task, config, grid, state, plan, k_choose)
    return mpc.plan_step(task, config, k_solve, state, plan, T, schedules.LPSchedule(sigma))


def best_of_k_step(
    task: MPCTask,
    config: mpc.MPCConfig,
    T: int,
    schedule: schedules.Schedule,
    k: int,
    state,
    plan: Array,
    k_choose: Array,
    k_solve: Array,
) -> tuple[Array, Array, mpc.StepInfo]:
    """``k`` solves at one fixed ``(T, schedule)`` (keys split from ``k_solve``); the best planning reward's plan
    is applied. Pure. ``info.T`` is ``T`` and ``info.extra_T`` the other solves' ``(k - 1) T``."""
    del k_choose
    keys = jax.random.split(k_solve, k)
    _, fulls, infos = jax.vmap(lambda key: mpc.plan_step(task, config, key, state, plan, T, schedule))(keys)
    best = jnp.argmax(jnp.where(jnp.isfinite(infos.plan_reward), infos.plan_reward, -jnp.inf))
    info = jax.tree_util.tree_map(lambda x: x[best], infos)
    return fulls[best][0], fulls[best], info._replace(extra_T=jnp.int32((k - 1) * T))


def oracle_episode(
    task: MPCTask, config: mpc.MPCConfig, grid: OracleGrid, key: Array, state0, num_steps: int
) -> mpc.EpisodeResult:
    """A whole episode driven by :func:`oracle_step` (:func:`alpmbd.mpc.run_planned_episode`). Pure."""

    def plan_fn(state, plan, k_choose, k_solve):
        return oracle_step(task, config, grid, state, plan, k_choose, k_solve)

    return mpc.run_planned_episode(task, config, key, state0, num_steps, plan_fn)


def best_of_k_episode(
    task: MPCTask,
    config: mpc.MPCConfig,
    T: int,
    schedule: schedules.Schedule,
    k: int,
    key: Array,
    state0,
    num_steps: int,
) -> mpc.EpisodeResult:
    """A whole episode of :func:`best_of_k_step` at one fixed ``(T, schedule)``. Pure."""

    def plan_fn(state, plan, k_choose, k_solve):
        return best_of_k_step(task, config, T, schedule, k, state, plan, k_choose, k_solve)

    return mpc.run_planned_episode(task, config, key, state0, num_steps, plan_fn)


def agreement(chosen: Sequence[float], reference: Sequence[float]) -> dict:
    """How a scheduler's per-step choices follow the oracle's at the same states: ``{"corr", "mean_abs_diff", "n"}``
    (Pearson correlation, :func:`alpmbd.evaluation.statistics.correlation`; None when either side is constant)."""
    import numpy as np

    from alpmbd.evaluation.statistics import correlation

    a, b = np.asarray(chosen, np.float64), np.asarray(reference, np.float64)
    keep = np.isfinite(a) & np.isfinite(b)
    a, b = a[keep], b[keep]
    return {
        "corr": correlation(a, b),
        "mean_abs_diff": float(np.mean(np.abs(a - b))) if a.size else None,
        "n": int(a.size),
    }


# -- as schedulers of the batched evaluation ------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class OracleScheduler:
    """The oracle as a scheduler of :func:`alpmbd.evaluation.batched_episodes.evaluate_episodes`.

    Its episodes' ``mean_T`` is the applied compute (the chosen ``T``), ``ms_per_step`` the
    measured latency of one LP-MBD solve at each step's ``T``; the latency table also holds
    the measured time of a whole oracle step, probes included (``"oracle_step"``).
    """

    grid: OracleGrid
    sampler: sampler_lib.SamplerConfig

    label = "Oracle"
    observation = "paper"

    def describe(self) -> dict:
        """JSON-able: kind, grid, probes, tolerance."""
        g = self.grid
        return {
            "kind": "oracle",
            "Ts": list(g.Ts),
            "sigmas": list(g.sigmas),
            "probes": g.probes,
            "tolerance": g.tolerance,
            "probe_levels_per_step": g.probe_levels,
        }

    def plan_fn(self, task, config):
        """``plan_fn(state, plan, k_choose, k_solve)`` of :func:`alpmbd.mpc.run_planned_episode`."""
        return lambda state, plan, kc, ks: oracle_step(task, config, self.grid, state, plan, kc, ks)

    def applied_latency(self, task, config, track, T: int, calls: int, seed: int) -> float:
        """Median ms of one LP-MBD solve at ``T`` (the applied compute of a step that chose ``T``)."""
        from alpmbd.evaluation import batched_episodes as be

        fixed = be.FixedScheduler(mpc_method(self.sampler, float(self.grid.sigmas[0])), T)
        return be.fixed_latency(task, fixed, config, track, calls, seed)[T]["median_ms"]


@dataclasses.dataclass(frozen=True)
class BestOfScheduler:
    """``k`` solves of one fixed LP/VP/MPPI point per step, the best plan applied (``mean_T`` counts all ``k``)."""

    method: methods_lib.Method
    T: int
    k: int
    params: tuple = ()

    @property
    def sampler(self):
        """The method's sampler settings."""
        return self.method.config

    @property
    def label(self) -> str:
        """E.g. ``LP-MBD best of 4``."""
        return f"{methods_lib.get_spec(self.method.name).label} best of {self.k}"

    observation = "paper"

    def describe(self) -> dict:
        """JSON-able: kind, method, ``T``, ``k``, parameters."""
        return {"kind": "best_of", "method": self.method.name, "T": self.T, "k": self.k, "params": dict(self.params)}

    def plan_fn(self, task, config):
        """``plan_fn(state, plan, k_choose, k_solve)`` of :func:`alpmbd.mpc.run_planned_episode`."""
        return lambda state, plan, kc, ks: best_of_k_step(
            task, config, self.T, self.method.schedule, self.k, state, plan, kc, ks
        )


def mpc_method(sampler_config, sigma_max: float):
    """LP-MBD at ``sigma_max`` with ``sampler_config`` (a :class:`alpmbd.methods.Method`)."""
    return methods_lib.Method("lp", schedules.LPSchedule(sigma_max), sampler_config)


def best_of_scheduler(method: str, T: int, k: int, params: dict, num_samples: int, temperature: float):
    """A :class:`BestOfScheduler` of a registered method (its parameters checked as for a fixed point)."""
    from alpmbd.evaluation import batched_episodes as be

    validation.check_int_at_least("best-of k", k, 2)
    fixed = be.fixed_scheduler(method, T, params, num_samples, temperature)
    return BestOfScheduler(fixed.method, fixed.T, k, tuple(sorted(fixed.params.items())))

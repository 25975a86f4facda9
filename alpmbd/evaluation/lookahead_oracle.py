"""A closed-loop look-ahead oracle: the headroom of adaptivity judged on what the choices do, not on what the
planner predicts.

The plan-reward oracle (:mod:`alpmbd.evaluation.oracle`) judges a choice by the planning
reward of one solve: what the planner *predicts* its plan earns over the horizon. That
prediction ignores re-planning, and a cheap solve's lucky probe passes its bar. This oracle
judges a choice by the task reward it *earns* in closed loop:

1. the episode is cut into segments of ``segment`` control steps; at a segment's start
   (its state and warm start),
2. *probe*: for every grid point ``(T, sigma_max)`` run ``probes`` closed-loop episodes of
   ``window >= segment`` steps with that point fixed, each probe ``j`` with its own keys,
   the same for every point (common random numbers, so the points are compared on equal
   noise); a point's *outcome* is the mean summed task reward of its probes (collisions
   included, 0 per step once the episode is done);
3. *choose*: the cheapest point whose outcome is within ``tolerance`` of the best
   (:func:`alpmbd.evaluation.oracle.cheapest_sufficient`);
4. *apply*: drive the segment's ``segment`` steps at that point with the episode's own keys
   (those of :func:`alpmbd.mpc.run_scheduled_episode`), which no probe used: the oracle
   does not select the noise of what it applies.

A window longer than the segment counts what a choice leaves behind (the state the next
segment starts from). Choosing per segment rather than per step is the price of a
closed-loop outcome: one step's choice moves the next steps' reward by less than the solves'
noise, so a per-step look-ahead would need far more probes than a segment's.

Compute is counted as the applied solves' levels (``T`` per step, a guard's fallback levels
added), as for every scheduler; the probes are the price of knowing the answer
(:attr:`LookaheadGrid.probe_levels_per_step`).

The grid's ``schedule`` says what its second axis is: LP-MBD's ``sigma_max`` (``"lp"``), or the
std of a constant schedule (``"constant"``: CEM's initial std with CEM's sampler settings, the
oracle over fixed CEM's ``T``). An optional :class:`~alpmbd.mpc.Guard` runs after every solve,
the probes' and the applied steps' alike, as it does for a guarded fixed schedule; so a one-point
grid with a guard drives the guarded fixed schedule's own episode.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp

from alpmbd import mpc, schedules, validation
from alpmbd import sampler as sampler_lib
from alpmbd.evaluation.oracle import ORACLE_SIGMAS, ORACLE_TS, cheapest_sufficient, check_grid
from alpmbd.tasks.base import MPCTask

Array = jax.Array

GRID_SCHEDULES = ("lp", "constant")
"""What a grid's second axis is: LP-MBD's ``sigma_max`` or a constant schedule's std (CEM's initial std)."""
LOOKAHEAD_PROBE_KEY = 0x1A4EAD
"""Folded into an episode's key for the look-ahead probes (the applied steps use the episode key itself)."""


@dataclasses.dataclass(frozen=True)
class LookaheadGrid:
    """The look-ahead oracle's choices and its rule (module docstring).

    Attributes:
      Ts: ``T`` values, each >= 2, increasing.
      sigmas: the schedule's top std: LP ``sigma_max`` values (``schedule="lp"``) or constant stds
        (``"constant"``, e.g. CEM's initial std), each > 0.
      probes: closed-loop probes per grid point and segment, >= 1.
      segment: control steps one choice is applied for, >= 1.
      window: closed-loop steps a probe runs, >= ``segment``.
      tolerance: relative shortfall from the best outcome still counted sufficient, in [0, 1).
      schedule: ``"lp"`` or ``"constant"``, the schedule family of :attr:`sigmas`.
    """

    Ts: tuple[int, ...] = ORACLE_TS
    sigmas: tuple[float, ...] = ORACLE_SIGMAS
    probes: int = 2
    segment: int = 20
    window: int = 40
    tolerance: float = 0.02
    schedule: str = "lp"

    def __post_init__(self) -> None:
        check_grid(self.Ts, self.sigmas, self.probes, self.tolerance)
        validation.check_choice("oracle schedule", self.schedule, GRID_SCHEDULES)
        validation.check_int_at_least("oracle segment (steps)", self.segment, 1)
        if not isinstance(self.window, int) or self.window < self.segment:
            raise validation.InputError(
                f"the oracle's look-ahead window must be a whole number of steps >= its segment ({self.segment}), "
                f"got {self.window!r}."
            )

    @property
    def probe_levels_per_step(self) -> float:
        """Noise levels the probes cost per applied step: ``probes * window / segment * len(sigmas) * sum(T - 1)``."""
        return self.probes * self.window / self.segment * len(self.sigmas) * sum(T - 1 for T in self.Ts)

    def make_schedule(self, sigma: Array | float) -> schedules.Schedule:
        """The grid's schedule at top std ``sigma`` (traced or not)."""
        if self.schedule == "lp":
            return schedules.LPSchedule(sigma)
        return schedules.ConstantSchedule(sigma)


def _keys(key: Array, t: Array) -> tuple[Array, Array]:
    """Step ``t``'s ``(k_choose, k_solve)``: the split of ``fold_in(key, t)`` (as :func:`mpc.run_scheduled_episode`)."""
    k_choose, k_solve = jax.random.split(jax.random.fold_in(key, t))
    return k_choose, k_solve


def drive_steps(
    task: MPCTask,
    config: mpc.MPCConfig,
    key: Array,
    t0: Array,
    state,
    plan: Array,
    n: int,
    T: Array | int,
    schedule: schedules.Schedule,
    guard: mpc.Guard | None = None,
):
    """``n`` (static) closed-loop steps at a fixed ``(T, schedule)`` from ``state`` and warm start ``plan`` ``(H, nu)``,
    step ``t0 + i`` solving with the solve key of ``fold_in(key, t0 + i)`` (and ``guard``, if given, after every
    solve, as :func:`alpmbd.mpc.run_scheduled_episode` applies it). Pure.

    Returns ``((state, plan), (states, controls, metrics, info, valid))``, the per-step parts with a
    leading axis ``n``; ``valid`` is False for steps taken after the episode was done (reward 0).
    """

    def body(carry, i):
        state, plan = carry
        _, k_solve = _keys(key, t0 + i)
        u, full, info = mpc.plan_step(task, config, k_solve, state, plan, T, schedule)
        if guard is not None:
            u, full, info = mpc.guard_step(task, config, guard, k_solve, state, plan, full, info)
        new_state, metrics = task.step(state, u)
        return (new_state, mpc.shift_plan(full)), (new_state, u, metrics, info, ~state.done)

    return jax.lax.scan(body, (state, plan), jnp.arange(n, dtype=jnp.int32))


def segment_outcomes(
    task: MPCTask,
    config: mpc.MPCConfig,
    grid: LookaheadGrid,
    key: Array,
    t0: Array,
    state,
    plan: Array,
    guard: mpc.Guard | None = None,
) -> Array:
    """The mean summed task reward of ``grid.window`` closed-loop steps at every grid point. Pure.

    Returns ``(len(Ts) * len(sigmas),)``, ``T``-major. Probe ``j`` uses the same keys at every point.
    """
    sigmas = jnp.asarray(grid.sigmas, jnp.float32)
    n_s, K = len(grid.sigmas), grid.probes
    probe_keys = jax.random.split(jax.random.fold_in(jax.random.fold_in(key, LOOKAHEAD_PROBE_KEY), t0), K)
    outcomes = []
    for T in grid.Ts:  # one vmap per T: no probe runs more levels than its own

        def probe(sigma, k, T=T):
            _, (_, _, metrics, _, _) = drive_steps(
                task, config, k, t0, state, plan, grid.window, T, grid.make_schedule(sigma), guard
            )
            return jnp.sum(metrics.reward)

        rewards = jax.vmap(probe)(jnp.repeat(sigmas, K), jnp.tile(probe_keys, (n_s,)))
        outcomes.append(jnp.mean(rewards.reshape(n_s, K), axis=1))
    return jnp.concatenate(outcomes)


def lookahead_choice(
    task: MPCTask,
    config: mpc.MPCConfig,
    grid: LookaheadGrid,
    key: Array,
    t0: Array,
    state,
    plan: Array,
    guard: mpc.Guard | None = None,
) -> tuple[Array, Array]:
    """The oracle's ``(T, sigma)`` for the segment starting at step ``t0`` (module docstring). Pure."""
    outcome = segment_outcomes(task, config, grid, key, t0, state, plan, guard)
    cost = jnp.repeat(jnp.asarray(grid.Ts, jnp.int32), len(grid.sigmas))
    pick = cheapest_sufficient(cost, outcome, grid.tolerance)
    return cost[pick], jnp.tile(jnp.asarray(grid.sigmas, jnp.float32), len(grid.Ts))[pick]


def lookahead_episode(
    task: MPCTask,
    config: mpc.MPCConfig,
    grid: LookaheadGrid,
    key: Array,
    state0,
    num_steps: int,
    guard: mpc.Guard | None = None,
) -> mpc.EpisodeResult:
    """A whole episode of the look-ahead oracle, at most ``num_steps`` (static) steps, ``guard`` (if given) after
    every solve. Pure.

    The rows are those of :func:`alpmbd.mpc.run_episode` (``num_steps`` of them, ``valid`` marking the
    steps taken, the final state after the end); ``info.T`` and ``info.sigma_max`` hold each step's choice.
    Under ``vmap`` the segments run until every episode of the batch is done.
    """
    S = grid.segment
    n_seg = math.ceil(num_steps / S)
    plan0 = jnp.zeros((config.horizon, task.control_dim), jnp.float32)

    def segment(state, plan, s):
        t0 = s * S
        T, sigma = lookahead_choice(task, config, grid, key, t0, state, plan, guard)
        return drive_steps(task, config, key, t0, state, plan, S, T, grid.make_schedule(sigma), guard)

    shapes = jax.eval_shape(segment, state0, plan0, jnp.int32(0))[1]
    buffers = jax.tree_util.tree_map(lambda x: jnp.zeros((n_seg, *x.shape), x.dtype), shapes)

    def cond(carry):
        s, state, _, _ = carry
        return (s < n_seg) & ~state.done & (s * S < num_steps)

    def body(carry):
        s, state, plan, bufs = carry
        (state, plan), rows = segment(state, plan, s)
        bufs = jax.tree_util.tree_map(lambda b, x: b.at[s].set(x), bufs, rows)
        return s + 1, state, plan, bufs

    _, final, _, bufs = jax.lax.while_loop(cond, body, (jnp.int32(0), state0, plan0, buffers))
    states, controls, metrics, info, valid = jax.tree_util.tree_map(
        lambda b: b.reshape((n_seg * S, *b.shape[2:]))[:num_steps], bufs
    )

    def fill(buf, value):
        mask = valid.reshape((num_steps,) + (1,) * (buf.ndim - 1))
        return jnp.where(mask, buf, value)

    states = jax.tree_util.tree_map(lambda b, f: fill(b, f[None]), states, final)
    controls = fill(controls, 0.0)
    metrics = jax.tree_util.tree_map(lambda b: fill(b, jnp.zeros((), b.dtype)), metrics)
    return mpc.EpisodeResult(states, controls, metrics, info, valid)


@dataclasses.dataclass(frozen=True)
class LookaheadOracleScheduler:
    """The look-ahead oracle as a scheduler of :func:`alpmbd.evaluation.batched_episodes.evaluate_episodes`.

    Its episodes' ``mean_T`` is the applied compute, ``ms_per_step`` the measured latency of one
    solve of the grid's schedule at each step's ``T`` (the probes are not timed: they are not the
    controller's cost). ``sampler`` is every solve's sampler (CEM's for a ``"constant"`` grid of CEM's
    stds); ``guard``, if given, runs after every solve (module docstring).
    """

    grid: LookaheadGrid
    sampler: sampler_lib.SamplerConfig
    guard: mpc.Guard | None = None

    label = "Look-ahead oracle"
    observation = "paper"

    def describe(self) -> dict:
        """JSON-able: kind, outcome, grid, probes, segment, window, tolerance; the grid's schedule and the guard
        where they are not the defaults (LP-MBD, none), so the records of earlier oracles keep their keys."""
        g = self.grid
        out = {
            "kind": "oracle",
            "outcome": "closed-loop look-ahead",
            "Ts": list(g.Ts),
            "sigmas": list(g.sigmas),
            "probes": g.probes,
            "segment": g.segment,
            "window": g.window,
            "tolerance": g.tolerance,
            "probe_levels_per_step": g.probe_levels_per_step,
        }
        if g.schedule != "lp":
            out["schedule"] = g.schedule
            out["weighting"] = self.sampler.weighting
            out["adapt_std"] = self.sampler.adapt_std
        if self.guard is not None:
            out["guard"] = self.guard.describe()
        return out

    def episode_fn(self, task, config, num_steps: int):
        """``episode(state0, key) -> EpisodeResult`` (:func:`lookahead_episode`)."""
        return lambda state0, key: lookahead_episode(task, config, self.grid, key, state0, num_steps, self.guard)

    def applied_latency(self, task, config, track, T: int, calls: int, seed: int) -> float:
        """Median ms of one solve of the grid's schedule at ``T`` (the applied compute of a step that chose ``T``)."""
        from alpmbd import methods as methods_lib
        from alpmbd.evaluation import batched_episodes as be

        schedule = self.grid.make_schedule(float(self.grid.sigmas[0]))
        fixed = be.FixedScheduler(methods_lib.Method(self.grid.schedule, schedule, self.sampler), T)
        return be.fixed_latency(task, fixed, config, track, calls, seed)[T]["median_ms"]

"""Receding-horizon control over any task with any schedule and weighting.

At every control step: plan ``H`` controls with the sampler from a warm start, apply the
first one, and warm start the next plan by shifting the last plan one step (the final
control is repeated). ``T`` and the schedule may change at every step (that is what the
adaptive scheduler does) without recompiling.

A *task* is any :class:`~alpmbd.tasks.base.MPCTask`: an object with

* ``control_dim: int``;
* ``step(state, u) -> (state, metrics)`` where ``metrics.reward`` is the step reward and
  ``state.done`` says the episode is over (a done state stays as it is);
* ``plan_reward(state) -> reward_fn`` with ``reward_fn: (N, H, nu) -> (N,)``;
* ``reset(...) -> state`` (used by the callers, not here).

Two ways to run it:

* :func:`run_episode` -- the whole episode under one ``jit`` (``lax.scan`` over control
  steps; vmap it over keys for seeds), for experiments; :func:`run_scheduled_episode`
  is the same with ``(T, schedule)`` chosen from the state at every step (a scheduler);
* :class:`Controller` -- one compiled control step for real-time use, returning the
  control and diagnostics.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import sampler, validation
from alpmbd import schedules as schedules_lib
from alpmbd.tasks.base import MPCTask

Array = jax.Array


@dataclasses.dataclass(frozen=True)
class MPCConfig:
    """Static MPC settings.

    Attributes:
      horizon: ``H``, controls planned per step, >= 1.
      sampler: the sampler settings (samples ``N``, weighting, temperature, noise).
    """

    horizon: int = 50
    sampler: sampler.SamplerConfig = sampler.SamplerConfig(num_samples=100)

    def __post_init__(self) -> None:
        validation.check_int_at_least("H (horizon)", self.horizon, 1)


class StepInfo(NamedTuple):
    """Diagnostics of one control step (scalars).

    Attributes:
      T: number of noise levels used.
      sigma_max: the schedule's top-level std (LP's ``sigma_max``; VP's and constant's
        top std), for reporting.
      best_reward: best sampled (planning) reward.
      mean_reward: mean sampled reward at the last level.
      plan_reward: planning reward of the returned plan.
      extra_T: noise levels of the :class:`Guard`'s fallback solve (0 when it did not fire);
        the step's compute is ``T + extra_T``.
      fallback: the fallback's plan was applied (it fired and planned better).
    """

    T: Array
    sigma_max: Array
    best_reward: Array
    mean_reward: Array
    plan_reward: Array
    extra_T: Array
    fallback: Array


@dataclasses.dataclass(frozen=True)
class Guard:
    """A safety net for a scheduler's solve: a fixed, robust fallback schedule.

    When the planning reward of the scheduler's plan is below ``threshold`` (or not
    finite), the step solves again from the same warm start with ``T`` levels of
    ``schedule`` and a fresh key, and applies whichever of the two plans has the higher
    planning reward. For the vehicle task a plan predicting one collision step costs
    ``w_col = 100``, so a threshold near ``-100`` fires when the plan predicts a collision.
    The fallback's levels count in the step's compute (:attr:`StepInfo.extra_T`).

    Attributes:
      threshold: planning reward (the task's units) below which the fallback fires; finite.
      T: noise levels of the fallback solve, >= 2.
      schedule: its schedule (e.g. ``LPSchedule(0.3)``).
    """

    threshold: float
    T: int
    schedule: schedules_lib.Schedule

    def __post_init__(self) -> None:
        if not np.isfinite(self.threshold):
            raise validation.InputError(f"the guard's threshold must be a finite reward, got {self.threshold!r}.")
        validation.check_int_at_least("the guard's T", self.T, 2)
        self.schedule.validate()

    def describe(self) -> dict:
        """JSON-able: threshold, ``T``, schedule kind and parameters."""
        params = {k: float(v) for k, v in dataclasses.asdict(self.schedule).items()}
        return {"threshold": float(self.threshold), "T": int(self.T), "schedule": self.schedule.name, **params}


GUARD_KEY = 0x6A7D
"""Folded into a step's solve key for the guard's fallback solve."""


def guard_step(
    task: MPCTask,
    config: MPCConfig,
    guard: Guard,
    key: Array,
    state: Any,
    plan: Array,
    full: Array,
    info: StepInfo,
) -> tuple[Array, Array, StepInfo]:
    """Apply ``guard`` to a solved step (``full`` ``(H, nu)`` and its ``info``, from ``plan`` with ``key``). Pure.

    Returns ``(u (nu,), plan (H, nu), info)``: the scheduler's plan, or the fallback's when
    it fired and planned better; ``info`` then carries the applied plan's reward,
    ``extra_T = guard.T`` and ``fallback``. A step where it does not fire runs no fallback
    solve (``lax.cond``); under ``vmap`` both branches run, but the fallback's sampler loop runs
    ``guard.T - 1`` levels only for the episodes where it fired (one level for the others), so a
    batch pays for the fallback only at steps where some episode needs it.
    """

    fire = ~(info.plan_reward >= guard.threshold)

    def fallback(_):
        k = jax.random.fold_in(key, GUARD_KEY)
        T = jnp.where(fire, jnp.int32(guard.T), jnp.int32(2))  # guard.T whenever this branch is taken alone
        _, g_full, g_info = plan_step(task, config, k, state, plan, T, guard.schedule)
        better = g_info.plan_reward > info.plan_reward
        return jnp.where(better, g_full, full), jnp.where(better, g_info.plan_reward, info.plan_reward), better

    def keep(_):
        return full, info.plan_reward, jnp.bool_(False)

    full, reward, used = jax.lax.cond(fire, fallback, keep, None)
    extra = jnp.where(fire, jnp.int32(guard.T), jnp.int32(0))
    return full[0], full, info._replace(plan_reward=reward, extra_T=extra, fallback=used)


def step_compiler_options() -> dict:
    """XLA options for the compiled per-step controllers (:class:`Controller`, ALP's).

    On a CPU, XLA (jax 0.10) hands small dots and reductions to YNNPACK "library
    fusions"; at MPC sizes (``N = 100, H = 50``) their call overhead outweighs the
    kernels, so they are turned off (``xla_cpu_experimental_ynn_fusion_type=""``);
    ``benchmarks/vehicle_mpc.py`` times a vehicle control step with and without them
    (the measured ratio is in ``docs/conventions.md``).
    Other platforms: no options.
    """
    if jax.default_backend() != "cpu":
        return {}
    return {"xla_cpu_experimental_ynn_fusion_type": ""}


def top_std(schedule: schedules_lib.Schedule, T: Array) -> Array:
    """The std a schedule uses at its top level ``T - 1`` (a traced scalar)."""
    return schedule.step(schedule.start(T), T - 1, T)[0]


def shift_plan(plan: Array) -> Array:
    """Warm start: drop the applied control, repeat the last one. ``(H, nu) -> (H, nu)``."""
    return jnp.concatenate([plan[1:], plan[-1:]], axis=0)


def plan_step(
    task: MPCTask,
    config: MPCConfig,
    key: Array,
    state: Any,
    plan: Array,
    T: Array | int,
    schedule: schedules_lib.Schedule,
) -> tuple[Array, Array, StepInfo]:
    """Plan from ``plan`` (warm start, ``(H, nu)``) at ``state``. Pure.

    Returns ``(u, optimized_plan, info)``: the control to apply ``(nu,)``, the full plan
    ``(H, nu)`` (shift it for the next step) and the step's diagnostics.
    """
    T = jnp.asarray(T, jnp.int32)
    result = sampler.sample(task.plan_reward(state), key, plan, T, schedule, config.sampler)
    info = StepInfo(
        T=T,
        sigma_max=top_std(schedule, T),
        best_reward=result.info.best_reward,
        mean_reward=result.info.mean_reward,
        plan_reward=result.info.final_reward,
        extra_T=jnp.int32(0),
        fallback=jnp.bool_(False),
    )
    return result.mean[0], result.mean, info


class EpisodeResult(NamedTuple):
    """A whole episode, padded to the step limit (``valid`` marks the steps taken).

    Attributes:
      states: the task state after each step (the task's own pytree, leading axis ``S``).
      controls: ``(S, nu)`` applied (normalized) controls.
      metrics: the task's per-step metrics, leading axis ``S``.
      info: :class:`StepInfo` per step, leading axis ``S``.
      valid: ``(S,)`` True for steps taken before the episode ended.
    """

    states: Any
    controls: Array
    metrics: Any
    info: StepInfo
    valid: Array


def _drive(
    task: MPCTask,
    config: MPCConfig,
    key: Array,
    state0: Any,
    num_steps: int,
    choose: Callable[[Any, Array], tuple[Array | int, schedules_lib.Schedule]] | None,
    split_keys: bool,
    guard: Guard | None = None,
    plan_fn: Callable | None = None,
) -> EpisodeResult:
    """The episode loop of :func:`run_episode`, :func:`run_scheduled_episode` and :func:`run_planned_episode`.

    A ``lax.while_loop`` that stops when the episode is done or after ``num_steps`` steps,
    writing each step into buffers of ``num_steps`` rows; the rows after the end then hold
    what a done state gives (the final state, zero control and metrics, NaN rewards).
    Under ``vmap`` the loop runs until every episode of the batch is done, so a batch costs
    its longest episode, not ``num_steps``.
    """
    nu = task.control_dim
    plan0 = jnp.zeros((config.horizon, nu), jnp.float32)

    def keys(t):
        k = jax.random.fold_in(key, t)
        return tuple(jax.random.split(k)) if split_keys else (k, k)

    def solve(state, plan, t):
        k_choose, k_solve = keys(t)
        if plan_fn is not None:
            u, full, info = plan_fn(state, plan, k_choose, k_solve)
            new_state, metrics = task.step(state, u)
            return new_state, shift_plan(full), u, metrics, info
        T, schedule = choose(state, k_choose)
        T = jnp.asarray(T, jnp.int32)
        u, full, info = plan_step(task, config, k_solve, state, plan, T, schedule)
        if guard is not None:
            u, full, info = guard_step(task, config, guard, k_solve, state, plan, full, info)
        new_state, metrics = task.step(state, u)
        return new_state, shift_plan(full), u, metrics, info

    shapes = jax.eval_shape(solve, state0, plan0, 0)
    rows = jax.tree_util.tree_map(lambda x: jnp.zeros((num_steps, *x.shape), x.dtype), shapes[2:])
    buffers = (jax.tree_util.tree_map(lambda x: jnp.zeros((num_steps, *x.shape), x.dtype), shapes[0]), *rows)

    def cond(carry):
        t, state, _, _ = carry
        return (t < num_steps) & ~state.done

    def body(carry):
        t, state, plan, bufs = carry
        new_state, plan, u, metrics, info = solve(state, plan, t)
        bufs = jax.tree_util.tree_map(lambda b, x: b.at[t].set(x), bufs, (new_state, u, metrics, info))
        return t + 1, new_state, plan, bufs

    t_end, final, _, (states, controls, metrics, info) = jax.lax.while_loop(
        cond, body, (jnp.int32(0), state0, plan0, buffers)
    )
    steps = jnp.arange(num_steps)
    valid = steps < t_end

    def after(buf, fill):  # rows from t_end on: ``fill`` (broadcast over the rows)
        mask = valid.reshape((num_steps,) + (1,) * (buf.ndim - 1))
        return jnp.where(mask, buf, fill)

    states = jax.tree_util.tree_map(lambda b, f: after(b, f[None]), states, final)
    controls = after(controls, 0.0)
    metrics = jax.tree_util.tree_map(lambda b: after(b, jnp.zeros((), b.dtype)), metrics)

    def idle_info(t):  # what an idle step reports: the choice at the final state, no solve
        if choose is None:
            nan = jnp.float32(jnp.nan)
            return StepInfo(jnp.int32(0), nan, nan, nan, nan, jnp.int32(0), jnp.bool_(False))
        T, schedule = choose(final, keys(t)[0])
        T = jnp.asarray(T, jnp.int32)
        return StepInfo(T, top_std(schedule, T), *(jnp.float32(jnp.nan),) * 3, jnp.int32(0), jnp.bool_(False))

    idle = jax.vmap(idle_info)(steps)
    info = jax.tree_util.tree_map(lambda b, f: after(b, f.astype(b.dtype)), info, idle)
    return EpisodeResult(states, controls, metrics, info, valid)


def run_episode(
    task: MPCTask,
    config: MPCConfig,
    key: Array,
    state0: Any,
    num_steps: int,
    T: Array | int,
    schedule: schedules_lib.Schedule,
) -> EpisodeResult:
    """Receding-horizon episode of at most ``num_steps`` (static) steps under one ``jit``. Pure.

    The key of step ``t`` is ``fold_in(key, t)``. The loop stops when the episode is done;
    the result keeps ``num_steps`` rows, those after the end marked invalid (a done
    state, zero controls and metrics). Under ``vmap`` a batch runs until its longest
    episode ends.
    """
    T = jnp.asarray(T, jnp.int32)
    return _drive(task, config, key, state0, num_steps, lambda state, k: (T, schedule), split_keys=False)


def run_scheduled_episode(
    task: MPCTask,
    config: MPCConfig,
    key: Array,
    state0: Any,
    num_steps: int,
    choose: Callable[[Any, Array], tuple[Array | int, schedules_lib.Schedule]],
    guard: Guard | None = None,
) -> EpisodeResult:
    """Like :func:`run_episode`, but ``(T, schedule) = choose(state, key)`` is picked at every step. Pure.

    The key of step ``t`` is ``fold_in(key, t)``, split in two: the first half goes to
    ``choose``, the second to the solve (the key discipline of
    :func:`alpmbd.adaptive.controller.adaptive_step`, so a scheduler policy's episode here
    is the one its per-step :class:`~alpmbd.adaptive.AdaptiveController` drives). ``choose``
    must return a schedule of the same pytree structure at every step and ``T >= 2``
    (traced values are not checked). Rows after the episode ends are marked invalid;
    their :attr:`EpisodeResult.info` holds the choice at the final state.
    :attr:`EpisodeResult.info` holds the chosen ``T`` and ``sigma_max`` (the schedule's
    top std) of every step.

    Args:
      task: an :class:`~alpmbd.tasks.base.MPCTask`.
      config: horizon and sampler.
      key: the episode's ``jax.random`` key.
      state0: the initial state.
      num_steps: most steps (static), >= 1.
      choose: ``choose(state, key) -> (T, schedule)``, traceable.
      guard: an optional :class:`Guard` applied after every solve (:func:`guard_step`).
    """
    return _drive(task, config, key, state0, num_steps, choose, split_keys=True, guard=guard)


def run_planned_episode(
    task: MPCTask,
    config: MPCConfig,
    key: Array,
    state0: Any,
    num_steps: int,
    plan_fn: Callable[[Any, Array, Array, Array], tuple[Array, Array, StepInfo]],
) -> EpisodeResult:
    """Like :func:`run_scheduled_episode`, but each step is ``plan_fn(state, plan, k_choose, k_solve) ->
    (u, full plan (H, nu), StepInfo)``: a planner of its own (an oracle, best-of-K solves). Pure.

    The keys are those of :func:`run_scheduled_episode`; rows after the episode ends report
    ``T = 0`` and NaN rewards.
    """
    return _drive(task, config, key, state0, num_steps, None, split_keys=True, plan_fn=plan_fn)


class Controller:
    """One compiled control step, for real-time use.

    Example::

        ctrl = Controller(task, MPCConfig())
        plan = ctrl.initial_plan()
        u, plan, info = ctrl(key, state, plan, T=17, schedule=LPSchedule(1.8))
        state, metrics = task.step(state, u)

    ``plan`` returned is already shifted for the next call (warm start). ``T`` and the
    schedule parameters can change per call without recompiling; an unchanged ``(T,
    schedule)`` pair (the same schedule object) is checked and converted only once.
    For the lowest latency, make the per-step keys ahead of time
    (``list(jax.random.split(key, steps))``): making ``jax.random.key(i)`` inside the
    loop adds its own dispatch to every call.

    Args:
      task: the task (an :class:`~alpmbd.tasks.base.MPCTask`: ``control_dim``, ``step``, ``plan_reward``).
      config: horizon and sampler.
      compiler_options: XLA options of the compiled step (default:
        :func:`step_compiler_options`; ``{}`` for XLA's defaults).
    """

    def __init__(self, task: MPCTask, config: MPCConfig = MPCConfig(), compiler_options: dict | None = None) -> None:
        self.task = task
        self.config = config
        self.trace_count = 0

        def step(key, state, plan, T, schedule):
            self.trace_count += 1
            u, full, info = plan_step(task, config, key, state, plan, T, schedule)
            return u, shift_plan(full), info

        options = step_compiler_options() if compiler_options is None else compiler_options
        self._step = jax.jit(step, compiler_options=options)
        self._checked: tuple = ()  # the last (schedule, T) that passed the input checks
        self._converted: tuple = ()  # ... and their int32 / float32 forms

    def initial_plan(self) -> Array:
        """All-zero plan ``(H, nu)`` (mid-range controls)."""
        return jnp.zeros((self.config.horizon, self.task.control_dim), jnp.float32)

    def __call__(
        self, key: Array, state: Any, plan: Array, T: Array | int, schedule: schedules_lib.Schedule
    ) -> tuple[Array, Array, StepInfo]:
        """Plan and return ``(u (nu,), next warm-start plan (H, nu), StepInfo)``."""
        shape = (self.config.horizon, self.task.control_dim)
        checked = self._checked
        if checked and checked[0] is schedule and isinstance(T, int | np.integer) and checked[1] == T:
            validation.check_shape("plan", tuple(np.shape(plan)), shape)  # (T, schedule) checked before
        else:  # checked and converted once per new (T, schedule): a real-time loop usually keeps them
            sampler.check_inputs(plan, T, schedule, shape=shape)
            self._checked, self._converted = (schedule, T), (sampler.as_i32(T), sampler.as_f32_tree(schedule))
        return self._step(key, state, plan, *self._converted)

"""Whole receding-horizon episodes under one ``jit``: fixed, scheduled or own-planner steps.

All three share one ``lax.while_loop`` (:func:`_drive`) that stops when the episode is done.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from alpmbd import schedules as schedules_lib
from alpmbd.mpc.guard import Guard, guard_step
from alpmbd.mpc.step import MPCConfig, StepInfo, plan_step, shift_plan, top_std
from alpmbd.tasks.base import MPCTask

Array = jax.Array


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

"""The compiled batched episodes (``jit(vmap)`` over tracks) of every kind of scheduler, and the measured latency
of one compiled control step at every ``T`` the episodes used."""

from __future__ import annotations

import functools
import time
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import mpc
from alpmbd.adaptive.controller import AdaptiveController, choose_schedule
from alpmbd.adaptive.policy import SchedulerPolicy
from alpmbd.evaluation.episode_schedulers import MIN_LATENCY_CALLS, FixedScheduler, Scheduler
from alpmbd.tasks import vehicle
from alpmbd.tasks.vehicle import track_files


# -- the batched episodes -----------------------------------------------------------------------
def _reduce(result: mpc.EpisodeResult, keep_states: bool) -> dict:
    """What the host needs of an episode (``S`` = scanned steps)."""
    valid = result.valid
    last = jax.tree_util.tree_map(lambda a: a[-1], result.states)
    out = {
        "reward": jnp.sum(jnp.where(valid, result.metrics.reward, 0.0)),
        "collision_steps": jnp.sum(valid & result.metrics.collision).astype(jnp.int32),
        "reached_goal": last.reached_goal,
        "steps": last.t,
        "nonfinite": last.nonfinite,
        "T": result.info.T,
        "extra_T": result.info.extra_T,
        "fallback": result.info.fallback,
        "sigma_max": result.info.sigma_max,
        "valid": valid,
    }
    if keep_states:  # the state after every step, without its (per-episode constant) track
        out["states"] = result.states._replace(track=None)
    return out


@functools.lru_cache(maxsize=16)
def _fixed_runner(task: vehicle.VehicleTask, config: mpc.MPCConfig, num_steps: int):
    """``jit(vmap)``: ``(tracks (B, ...), keys (B,), T, schedule) -> reduced episodes``; cached per setting."""

    def one(data, key, T, schedule):
        state0 = task.reset(track=data)
        return _reduce(mpc.run_episode(task, config, key, state0, num_steps, T, schedule), keep_states=False)

    return jax.jit(jax.vmap(one, in_axes=(0, 0, None, None)))


@functools.lru_cache(maxsize=8)
def _planned_runner(task: vehicle.VehicleTask, config: mpc.MPCConfig, num_steps: int, scheduler):
    """``jit(vmap)``: ``(tracks (B, ...), keys (B,)) -> reduced episodes`` of a scheduler that plans by itself
    (``scheduler.plan_fn``: the oracle, best-of-K; :func:`alpmbd.mpc.run_planned_episode`)."""
    plan_fn = scheduler.plan_fn(task, config)

    def one(data, key):
        state0 = task.reset(track=data)
        return _reduce(mpc.run_planned_episode(task, config, key, state0, num_steps, plan_fn), keep_states=False)

    return jax.jit(jax.vmap(one))


@functools.lru_cache(maxsize=8)
def _episode_runner(task: vehicle.VehicleTask, config: mpc.MPCConfig, num_steps: int, scheduler):
    """``jit(vmap)``: ``(tracks (B, ...), keys (B,)) -> reduced episodes`` of a scheduler that drives whole episodes
    (``scheduler.episode_fn``: the look-ahead oracle, :mod:`alpmbd.evaluation.lookahead_oracle`)."""
    episode = scheduler.episode_fn(task, config, num_steps)

    def one(data, key):
        return _reduce(episode(task.reset(track=data), key), keep_states=False)

    return jax.jit(jax.vmap(one))


def _planned_latency(task, scheduler, config, track, used_T: list[int], calls: int, seed: int) -> dict[int, dict]:
    """``{T: row}`` of a self-planning scheduler: best-of-K's whole compiled step; the oracle's applied solve
    at every used ``T`` (plus its whole step, probes included, under the key ``-1``)."""
    keys = list(jax.random.split(jax.random.key(seed), calls + 1))
    state = task.reset(track=track)
    plan = jnp.zeros((config.horizon, task.control_dim), jnp.float32)
    fn = scheduler.plan_fn(task, config)
    step = jax.jit(lambda k, s, p: fn(s, p, *jax.random.split(k)), compiler_options=mpc.step_compiler_options())
    jax.block_until_ready(step(keys[-1], state, plan)[0])  # compile
    whole = _median_call_ms(lambda i: step(keys[i], state, plan), calls)
    if not hasattr(scheduler, "applied_latency"):  # best-of-K: one T, its step is the whole cost
        return {scheduler.T: {"median_ms": whole, "calls": calls, "source": "measured"}}
    table = {
        T: {
            "median_ms": scheduler.applied_latency(task, config, track, T, calls, seed),
            "calls": calls,
            "source": "measured (the applied solve)",
        }
        for T in used_T
    }
    table[-1] = {"median_ms": whole, "calls": calls, "source": "measured (a whole oracle step, probes included)"}
    return table


@functools.lru_cache(maxsize=8)
def _policy_runner(
    task: vehicle.VehicleTask,
    config: mpc.MPCConfig,
    num_steps: int,
    policy: SchedulerPolicy,
    guard: mpc.Guard | None = None,
):
    """``jit(vmap)``: ``(tracks (B, ...), keys (B,), params) -> reduced episodes`` of the policy's mode actions."""

    def one(data, key, params):
        def choose(state, k):
            T, schedule, _, _ = choose_schedule(policy, params, task.observation(state), k, True)
            return T, schedule

        state0 = task.reset(track=data)
        episode = mpc.run_scheduled_episode(task, config, key, state0, num_steps, choose, guard)
        return _reduce(episode, keep_states=True)

    return jax.jit(jax.vmap(one, in_axes=(0, 0, None)))


@functools.lru_cache(maxsize=8)
def _controller(task: vehicle.VehicleTask, config: mpc.MPCConfig) -> mpc.Controller:
    """One per-step controller per setting (it compiles once per schedule kind)."""
    return mpc.Controller(task, config)


def _median_call_ms(call, calls: int) -> float:
    """Median wall time (ms) of ``calls`` calls of ``call(i)`` (each returns ``(u, plan, info)``)."""
    times = []
    for i in range(calls):
        start = time.perf_counter()
        u, _, _ = call(i)
        jax.block_until_ready(u)
        times.append((time.perf_counter() - start) * 1e3)
    return float(np.median(times))


def _index(tree: Any, *idx: int) -> Any:
    return jax.tree_util.tree_map(lambda a: a[idx], tree)


def fixed_latency(
    task: vehicle.VehicleTask,
    scheduler: FixedScheduler,
    config: mpc.MPCConfig,
    track: track_files.TrackData,
    calls: int = MIN_LATENCY_CALLS,
    seed: int = 0,
) -> dict[int, dict]:
    """``{T: {"median_ms", "calls", "source"}}``: a fixed method's compiled per-step call at the start of ``track``.

    The median of ``calls`` calls after the compile (on this machine, now: time it with
    nothing else running).
    """
    keys = list(jax.random.split(jax.random.key(seed), calls + 1))
    ctrl = _controller(task, config)
    state = task.reset(track=track)
    plan = ctrl.initial_plan()
    T, schedule = scheduler.T, scheduler.method.schedule
    jax.block_until_ready(ctrl(keys[-1], state, plan, T, schedule)[0])  # compile
    ms = _median_call_ms(lambda i: ctrl(keys[i], state, plan, T, schedule), calls)
    return {T: {"median_ms": ms, "calls": calls, "source": "measured"}}


def _measure_latency(
    task: vehicle.VehicleTask,
    scheduler: Scheduler,
    config: mpc.MPCConfig,
    stacked: track_files.TrackData,
    outputs: dict,
    episodes: list[tuple[int, int]],
    used_T: list[int],
    calls: int,
    seed: int,
) -> dict[int, dict]:
    """``{T: {"median_ms", "calls", "source"}}`` of one compiled per-step controller call for every used ``T``."""
    keys = list(jax.random.split(jax.random.key(seed), calls + 1))
    if isinstance(scheduler, FixedScheduler):
        return fixed_latency(task, scheduler, config, _index(stacked, 0), calls, seed)

    ctrl = AdaptiveController(task, config, scheduler.policy, scheduler.params, deterministic=True)
    plan = ctrl.initial_plan()
    table: dict[int, dict] = {}
    T_steps, valid = outputs["T"], outputs["valid"]
    for target in used_T:
        for e, t in list(zip(*np.nonzero(valid & (T_steps == target)), strict=True))[:8]:
            track_index = episodes[e][0]
            data = _index(stacked, track_index)
            state = task.reset(track=data) if t == 0 else _index(outputs["states"], e, t - 1)._replace(track=data)
            _, _, info = ctrl(keys[-1], state, plan)  # compiles on the first call
            if int(info.T) == target:  # the policy picks this T again at this state
                ms = _median_call_ms(lambda i, s=state: ctrl(keys[i], s, plan), calls)
                table[target] = {"median_ms": ms, "calls": calls, "source": "measured"}
                break
    for target in used_T:  # a T no recorded state reproduced (a rounding tie): the nearest measured one
        if target not in table and table:
            near = min(table, key=lambda m: (abs(m - target), m))
            table[target] = {"median_ms": table[near]["median_ms"], "calls": 0, "source": f"nearest measured T={near}"}
    return dict(sorted(table.items()))

"""Whole vehicle episodes of one controller on many tracks, batched under one ``jit(vmap)``.

The controller is a :class:`FixedScheduler` (a registered method with its ``T`` and
schedule parameters) or a :class:`PolicyScheduler` (a trained scheduler policy: its most
likely ``(T, schedule)`` from the task's observation at every step). :func:`evaluate_episodes`
runs every ``(track, seed j)`` episode (:func:`alpmbd.mpc.run_episode`, or
:func:`alpmbd.mpc.run_scheduled_episode` for a policy) under one ``jit`` of a ``vmap`` over
batches, every track padded to one shape (:func:`alpmbd.tasks.vehicle.track_files.stack_tracks`), and
measures the per-step latency of the compiled controller at every ``T`` the episodes used.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import methods, mpc, sampler, validation
from alpmbd.evaluation import statistics
from alpmbd.evaluation.episode_runners import (  # noqa: F401  (re-exported)
    _controller,
    _episode_runner,
    _fixed_runner,
    _index,
    _measure_latency,
    _median_call_ms,
    _planned_latency,
    _planned_runner,
    _policy_runner,
    _reduce,
    fixed_latency,
)
from alpmbd.evaluation.episode_schedulers import (  # noqa: F401  (re-exported)
    DEFAULT_BATCH,
    DEFAULT_T,
    GUARD_SIGMA_MAX,
    GUARD_T,
    GUARD_THRESHOLD,
    MIN_LATENCY_CALLS,
    FixedScheduler,
    PolicyScheduler,
    Scheduler,
    fixed_scheduler,
    policy_observation,
    policy_scheduler,
)
from alpmbd.tasks import vehicle
from alpmbd.tasks.vehicle import track_files
from alpmbd.tasks.vehicle import tracks as tracks_lib


def evaluate_episodes(
    track_list: Sequence[tracks_lib.Track],
    scheduler: Scheduler,
    *,
    groups: Sequence[str] | None = None,
    seeds: int = 1,
    seed: int = 0,
    horizon: int = 50,
    batch: int = DEFAULT_BATCH,
    latency_calls: int = MIN_LATENCY_CALLS,
    progress: bool = False,
    desc: str | None = None,
) -> dict:
    """Run every ``(track, seed j)`` episode batched under one ``jit(vmap)``; measure the per-step latency.

    Episode ``(i, j)`` (track ``i``, ``j = 0 .. seeds-1``) starts at track ``i``'s start pose
    and uses the key ``fold_in(key(seed + j), i)``. Episodes run in batches of
    ``min(batch, episodes)`` (the last one padded with copies; episodes grouped by track
    length), every track padded to the set's largest and every episode allowed the set's
    largest step limit (a batch stops when its last episode ends), so the set compiles once
    per scheduler kind (later calls with the same tracks, sizes and schedule kind reuse it).

    Args:
      track_list: the tracks, at least one.
      scheduler: a :class:`FixedScheduler` or :class:`PolicyScheduler` (see :func:`fixed_scheduler`,
        :func:`policy_scheduler`).
      groups: the group name of each track (default: each track's name).
      seeds: episodes per track, >= 1.
      seed: base seed, >= 0.
      horizon: ``H``, >= 1.
      batch: episodes per compiled batch, >= 1.
      latency_calls: timed controller calls per ``T``, >= :data:`MIN_LATENCY_CALLS`.
      progress: show a tqdm bar over the episodes.
      desc: the bar's label (default: the scheduler's label).

    Returns:
      ``{"episodes": [record per episode], "latency_ms": {str(T): {"median_ms", "calls",
      "source"}}, "wall_s": {"compile", "episodes", "latency", "total"}, "num_steps",
      "batch", "num_episodes", "backend"}``. A record holds ``track``, ``track_index``,
      ``group``, ``seed`` (``seed + j``), ``reward`` (the summed task reward; None when not
      finite), ``collision_steps``, ``reached_goal``, ``steps``, ``nonfinite``, ``mean_T`` (a
      guard's fallback levels included), ``guard_fire_rate`` and ``fallback_rate`` (shares of
      steps where a guard fired, and where its plan was applied; 0 without one),
      ``mean_sigma_max`` (over its steps) and ``ms_per_step`` (the mean of the measured
      latency of each step's ``T``). ``wall_s["compile"]`` is the batched function's compile
      (about 0 when cached) and ``wall_s["episodes"]`` running all batches.
    """
    from tqdm import tqdm

    track_list = tuple(track_list)
    if not track_list:
        raise validation.InputError("evaluate_episodes needs at least one track, got none.")
    groups = tuple(groups) if groups is not None else tuple(t.name for t in track_list)
    if len(groups) != len(track_list):
        raise validation.InputError(f"groups must name one group per track ({len(track_list)}), got {len(groups)}.")
    validation.check_int_at_least("seeds", seeds, 1)
    validation.check_int_at_least("seed", seed, 0)
    validation.check_int_at_least("H (horizon)", horizon, 1)
    validation.check_int_at_least("batch", batch, 1)
    validation.check_int_at_least("latency_calls", latency_calls, MIN_LATENCY_CALLS)
    started = time.perf_counter()

    observation = getattr(scheduler, "observation", "paper")
    task = vehicle.make_task(track_list[0], observation=observation)
    sampler_config = scheduler.method.config if isinstance(scheduler, FixedScheduler) else scheduler.sampler
    config = mpc.MPCConfig(horizon=horizon, sampler=sampler_config)
    stacked = track_files.stack_tracks(track_list)
    num_steps = int(np.max(np.asarray(task.step_limit(stacked.length))))

    episodes = [(i, j) for i in range(len(track_list)) for j in range(seeds)]
    size = min(batch, len(episodes))
    # run in order of track length, so that a batch's episodes end at about the same step
    # (a batch runs until its longest episode ends); the records keep the episodes' order
    lengths = np.asarray(stacked.length)
    order = sorted(range(len(episodes)), key=lambda e: (float(lengths[episodes[e][0]]), e))
    run_order = [episodes[e] for e in order]
    padded = run_order + [run_order[-1]] * (-len(run_order) % size)
    keys = jnp.stack([jax.random.fold_in(jax.random.key(seed + j), i) for i, j in padded])

    if isinstance(scheduler, FixedScheduler):
        runner = _fixed_runner(task, config, num_steps)
        extra: tuple = (sampler.as_i32(scheduler.T), sampler.as_f32_tree(scheduler.method.schedule))
    elif hasattr(scheduler, "plan_fn"):
        runner, extra = _planned_runner(task, config, num_steps, scheduler), ()
    elif hasattr(scheduler, "episode_fn"):
        runner, extra = _episode_runner(task, config, num_steps, scheduler), ()
    else:
        runner = _policy_runner(task, config, num_steps, scheduler.policy, scheduler.guard)
        extra = (scheduler.params,)

    def batch_args(b: int) -> tuple:
        index = np.asarray([i for i, _ in padded[b * size : (b + 1) * size]])
        return (_index(stacked, index), keys[b * size : (b + 1) * size], *extra)

    t0 = time.perf_counter()
    compiled = runner.lower(*batch_args(0)).compile()
    compile_s = time.perf_counter() - t0
    chunks = []
    t0 = time.perf_counter()
    with tqdm(total=len(episodes), desc=desc or scheduler.label, disable=not progress, unit="episode") as bar:
        for b in range(len(padded) // size):
            chunks.append(jax.device_get(compiled(*batch_args(b))))
            bar.update(min(size, len(episodes) - b * size))
    episodes_s = time.perf_counter() - t0
    back = np.argsort(np.asarray(order))  # run position of each episode
    outputs = jax.tree_util.tree_map(lambda *xs: np.concatenate(xs)[: len(episodes)][back], *chunks)

    used_T = sorted({int(T) for T in outputs["T"][outputs["valid"]]})
    t0 = time.perf_counter()
    if hasattr(scheduler, "episode_fn"):  # drives whole episodes by itself: the applied solve at each used T
        latency = {
            T: {
                "median_ms": scheduler.applied_latency(task, config, _index(stacked, 0), T, latency_calls, seed),
                "calls": latency_calls,
                "source": "measured (the applied solve)",
            }
            for T in used_T
        }
    elif hasattr(scheduler, "plan_fn"):
        latency = _planned_latency(task, scheduler, config, _index(stacked, 0), used_T, latency_calls, seed)
    else:
        latency = _measure_latency(task, scheduler, config, stacked, outputs, episodes, used_T, latency_calls, seed)
    guard = scheduler.guard if isinstance(scheduler, PolicyScheduler) else None
    fallback_ms = 0.0
    if guard is not None:  # the fallback solve's own latency, added to every step where the guard fired
        fixed = FixedScheduler(methods.Method(guard.schedule.name, guard.schedule, config.sampler), guard.T)
        fallback_ms = fixed_latency(task, fixed, config, _index(stacked, 0), latency_calls, seed)[guard.T]["median_ms"]
    latency_s = time.perf_counter() - t0
    ms_of_T = {T: row["median_ms"] for T, row in latency.items()}

    records = []
    for e, (i, j) in enumerate(episodes):
        valid = outputs["valid"][e]
        T_steps = outputs["T"][e][valid]
        extra = outputs["extra_T"][e][valid]
        fired = (extra > 0) if guard is not None else np.zeros(extra.shape, bool)  # best-of-K: extra is no guard
        records.append(
            {
                "track": track_list[i].name,
                "track_index": i,
                "group": groups[i],
                "seed": seed + j,
                "reward": statistics.json_float(outputs["reward"][e]),
                "collision_steps": int(outputs["collision_steps"][e]),
                "reached_goal": bool(outputs["reached_goal"][e]),
                "steps": int(outputs["steps"][e]),
                "nonfinite": bool(outputs["nonfinite"][e]),
                "mean_T": float(np.mean(T_steps + extra)),
                "mean_sigma_max": statistics.json_float(np.mean(outputs["sigma_max"][e][valid])),
                "ms_per_step": float(np.mean([ms_of_T[int(T)] for T in T_steps]) + fallback_ms * np.mean(fired)),
                "guard_fire_rate": float(np.mean(fired)),
                "fallback_rate": float(np.mean(outputs["fallback"][e][valid])),
            }
        )
    return {
        "episodes": records,
        "latency_ms": {str(T): row for T, row in latency.items()},
        "wall_s": {
            "compile": compile_s,
            "episodes": episodes_s,
            "latency": latency_s,
            "total": time.perf_counter() - started,
        },
        "num_steps": num_steps,
        "batch": size,
        "num_episodes": len(episodes),
        "backend": jax.default_backend(),
    }

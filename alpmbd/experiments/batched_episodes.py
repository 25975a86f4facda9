"""Whole vehicle episodes of one controller on many tracks, batched under one ``jit(vmap)``.

The controller is a :class:`FixedScheduler` (a registered method with its ``T`` and
schedule parameters) or a :class:`PolicyScheduler` (a trained scheduler policy: its most
likely ``(T, schedule)`` from the task's observation at every step). :func:`evaluate_episodes`
runs every ``(track, seed j)`` episode (:func:`alpmbd.mpc.run_episode`, or
:func:`alpmbd.mpc.run_scheduled_episode` for a policy) under one ``jit`` of a ``vmap`` over
batches, every track padded to one shape (:func:`alpmbd.tasks.track_io.stack_tracks`), and
measures the per-step latency of the compiled controller at every ``T`` the episodes used.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import methods, mpc, provenance, sampler, validation
from alpmbd.adaptive.controller import AdaptiveController, choose_schedule
from alpmbd.adaptive.policy import SchedulerPolicy
from alpmbd.adaptive.policy_io import load_policy, observation_kind
from alpmbd.adaptive.spaces import SPACE_LABELS
from alpmbd.experiments import common
from alpmbd.tasks import track_io, vehicle
from alpmbd.tasks import tracks as tracks_lib

DEFAULT_T = 17
"""``T`` of a fixed method when none is given."""

DEFAULT_BATCH = 26
"""Episodes per compiled batch (the 50 validation tracks: two batches)."""

GUARD_THRESHOLD = -1.5
"""The guard's planning-reward threshold by default: the vehicle's planning reward is the mean
reward per planned step (about -0.5 on a clear road), and one predicted collision step costs
``w_col / H = 2`` more, so -1.5 fires when the plan predicts a collision. Chosen on ``val``
(``evals/val/guard/``, ``docs/adaptive.md``)."""

GUARD_T = 25
"""``T`` of the guard's LP-MBD fallback solve by default (where the fixed schedules stop improving on ``val``)."""

GUARD_SIGMA_MAX = 0.8
"""``sigma_max`` of the guard's LP-MBD fallback solve by default: wider than the best fixed
``sigma_max`` (0.3 on ``val``), so that a fallback can find a way the narrow plan missed.
Chosen on ``val`` (``evals/val/guard/``)."""

MIN_LATENCY_CALLS = 20
"""Fewest timed controller calls per ``T`` (after the compile)."""


# -- what drives the episodes -----------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class FixedScheduler:
    """A fixed-schedule method: the same ``(T, schedule)`` at every step.

    Attributes:
      method: the built method (schedule and sampler settings, :func:`alpmbd.methods.make_method`).
      T: noise levels per solve, >= 2.
      params: the method's own parameters by name (for the records), e.g. ``{"sigma_max": 1.8}``.
    """

    method: methods.Method
    T: int
    params: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        validation.check_int_at_least("T", self.T, 2)
        self.method.schedule.validate()

    @property
    def label(self) -> str:
        """Display name, e.g. ``LP-MBD``."""
        return methods.get_spec(self.method.name).label

    def describe(self) -> dict:
        """JSON-able description: kind, method, ``T``, parameters and the schedule's top std."""
        top = float(mpc.top_std(self.method.schedule, jnp.int32(self.T)))
        return {"kind": "fixed", "method": self.method.name, "T": self.T, "params": dict(self.params), "sigma_max": top}


@dataclasses.dataclass(frozen=True)
class PolicyScheduler:
    """A trained scheduler policy choosing its most likely ``(T, schedule)`` at every step.

    Attributes:
      policy: the policy (action space and networks).
      params: its parameters.
      sampler: the sampler settings (``N``, temperature) of every solve.
      observation: the task's observation kind the policy reads (``paper`` or ``preview``).
      meta: the policy file's payload (``policy.json``), for the records.
      path: the policy folder, for the records.
      guard: an optional :class:`~alpmbd.mpc.Guard` (a fixed fallback solve when the plan looks bad).
    """

    policy: SchedulerPolicy
    params: Any
    sampler: sampler.SamplerConfig
    observation: str = "paper"
    meta: dict = dataclasses.field(default_factory=dict)
    path: str = ""
    guard: mpc.Guard | None = None

    @property
    def label(self) -> str:
        """Display name, e.g. ``ALP-MBD``."""
        return SPACE_LABELS[self.policy.space.kind]

    def describe(self) -> dict:
        """JSON-able description: kind, folder, scheduler kind, observation, training seed and iteration."""
        space = self.policy.space
        return {
            "kind": "policy",
            "path": self.path,
            "scheduler": space.kind,
            "T_range": [space.T_min, space.T_max],
            "observation": self.observation,
            "seed": self.meta.get("seed"),
            "iteration": self.meta.get("iteration"),
            "code_revision": self.meta.get("code_revision") or "not recorded",
            "guard": None if self.guard is None else self.guard.describe(),
        }


Scheduler = FixedScheduler | PolicyScheduler


policy_observation = observation_kind


def fixed_scheduler(
    method: str,
    T: int = DEFAULT_T,
    params: dict | None = None,
    num_samples: int = 100,
    temperature: float = vehicle.TEMPERATURE,
) -> FixedScheduler:
    """A registered method with its parameters (defaults where missing) and sampler sizes; checks them all."""
    spec = methods.get_spec(method)
    own = spec.pick_params(params or {})
    built = spec.build(own, num_samples=num_samples, temperature=temperature)
    return FixedScheduler(built, T, own)


def policy_scheduler(
    path: str | Path,
    num_samples: int = 100,
    temperature: float = vehicle.TEMPERATURE,
    observation: str | None = None,
    guard: mpc.Guard | None = None,
) -> PolicyScheduler:
    """Load the policy folder ``path``; ``observation`` (None: the policy's own) must equal the policy's.

    Raises:
      InputError: a missing folder, a bad policy file (also a network whose input count is not
        that of its recorded observation), or ``observation`` differing from the policy's.
    """
    folder = Path(path)
    if not folder.is_dir():
        raise validation.InputError(f"policy folder {folder} does not exist (or is not a folder).")
    policy, params, meta = load_policy(folder, expect_task="vehicle")
    own = policy_observation(meta)
    validation.check_choice(f"observation of the policy in {folder}", own, vehicle.OBSERVATIONS)
    inputs = len(vehicle.make_task("s", observation=own).observation_scale)
    if len(policy.config.obs_scale) != inputs:
        raise validation.InputError(
            f"the policy in {folder} has a network for {len(policy.config.obs_scale)} inputs, but its recorded "
            f"observation {own!r} has {inputs}; the policy file is inconsistent."
        )
    if observation is not None and observation != own:
        raise validation.InputError(
            f"--observation {observation} differs from the observation {own!r} the policy in {folder} was "
            f"trained on; use --observation {own} or leave it out."
        )
    config = sampler.SamplerConfig(num_samples=num_samples, temperature=temperature)
    return PolicyScheduler(policy, params, config, own, meta, provenance.portable_path(folder), guard)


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
    (``scheduler.episode_fn``: the look-ahead oracle, :mod:`alpmbd.experiments.lookahead_oracle`)."""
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
    track: track_io.TrackData,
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
    stacked: track_io.TrackData,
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
    stacked = track_io.stack_tracks(track_list)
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
                "reward": common.json_float(outputs["reward"][e]),
                "collision_steps": int(outputs["collision_steps"][e]),
                "reached_goal": bool(outputs["reached_goal"][e]),
                "steps": int(outputs["steps"][e]),
                "nonfinite": bool(outputs["nonfinite"][e]),
                "mean_T": float(np.mean(T_steps + extra)),
                "mean_sigma_max": common.json_float(np.mean(outputs["sigma_max"][e][valid])),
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

"""``alpmbd evaluate --task NAME``: a fixed method or a trained scheduler on any registered schedulable task.

The vehicle's evaluation runs on track sets (:mod:`alpmbd.experiments.evaluate`); a task of
:mod:`alpmbd.tasks.registry` without tracks is evaluated on ``episodes`` starts drawn by its own
``random_start``, episode ``i`` from ``fold_in(key(seed), EVAL_STREAM, i)``, a stream apart from
the keys PPO draws its training starts from (``key(ppo.seed)`` split). A task with a fixed set of
starts (``num_starts`` and ``indexed_start``, e.g. traffic's scenarios) drives start ``i % num_starts``
in episode ``i`` instead: every scenario once when ``episodes = num_starts``; its records hold
``track_index`` = the start and ``seed`` = ``seed + i // num_starts`` (the repeat), so that two
schedulers pair by scenario. Every episode runs
``task.max_steps`` control steps at most, all of them under one ``jit(vmap)`` per batch, with the
key discipline of :func:`alpmbd.mpc.run_scheduled_episode` (so a policy's episode is the one its
:class:`~alpmbd.adaptive.AdaptiveController` drives, most likely actions).

A policy is evaluated on the task it records (refused, in one sentence, for another), with its
recorded task options unless ``--task-option`` overrides one.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import mpc, sampler, validation
from alpmbd.adaptive.controller import choose_schedule
from alpmbd.adaptive.policy import SchedulerPolicy
from alpmbd.adaptive.policy_io import load_policy
from alpmbd.adaptive.spaces import SPACE_LABELS
from alpmbd.evaluation import risk, statistics
from alpmbd.tasks import registry

EVAL_STREAM = 0xE7A15
"""Folded into ``key(seed)`` before the episode index: the evaluation starts' own stream."""


@dataclasses.dataclass(frozen=True)
class TaskPolicy:
    """A trained scheduler for a registered task (its most likely ``(T, schedule)`` at every step)."""

    policy: SchedulerPolicy
    params: Any
    sampler: sampler.SamplerConfig
    meta: dict
    path: str
    guard: mpc.Guard | None = None

    @property
    def label(self) -> str:
        """The space's display name: ``ALP-MBD``, ``AVP-MBD`` or ``ACEM``."""
        return SPACE_LABELS[self.policy.space.kind]

    def describe(self) -> dict:
        """JSON-able: kind, path, the scheduler's space (``alp``, ``avp``, ``acem``) and its ``T`` range, the policy's
        task, seed and iteration, and its guard (None without one)."""
        m = self.meta
        space = self.policy.space
        return {
            "kind": "policy",
            "path": self.path,
            "scheduler": space.kind,
            "T_range": [space.T_min, space.T_max],
            "task": m.get("task"),
            "seed": m.get("seed"),
            "iteration": m.get("iteration"),
            "guard": None if self.guard is None else self.guard.describe(),
        }


@dataclasses.dataclass(frozen=True)
class GuardedFixed:
    """A fixed method at its ``T`` with a :class:`~alpmbd.mpc.Guard`: the same ``(T, schedule)`` at every step,
    and the guard's fallback solve where its plan looks bad. On a non-vehicle task, the comparator that says
    what a guard alone buys, without a learned scheduler.

    Attributes:
      fixed: the fixed method (:func:`alpmbd.evaluation.episode_schedulers.fixed_scheduler`).
      guard: the guard.
    """

    fixed: Any
    guard: mpc.Guard

    @property
    def label(self) -> str:
        """The method's display name, e.g. ``LP-MBD``."""
        return self.fixed.label

    @property
    def method(self):
        """The fixed method (its schedule and sampler settings)."""
        return self.fixed.method

    @property
    def T(self) -> int:
        """The fixed method's noise levels."""
        return self.fixed.T

    def describe(self) -> dict:
        """The fixed method's description with ``guard`` added."""
        return {**self.fixed.describe(), "guard": self.guard.describe()}


def load_task_policy(
    path: str | Path, task_name: str, num_samples: int, temperature: float, guard: mpc.Guard | None = None
) -> TaskPolicy:
    """The policy in ``path`` (a folder, or a packed one ``BOOK.jsonl#NAME``), trained on ``task_name``, with an
    optional ``guard``."""
    from alpmbd import provenance, records

    book, name = records.split_ref(path)
    if name is None and not book.is_dir():
        raise validation.InputError(f"policy folder {book} does not exist (or is not a folder).")
    policy, params, meta = load_policy(path, expect_task=task_name)
    config = policy.space.sampler_config(num_samples, temperature)
    return TaskPolicy(policy, params, config, meta, provenance.portable_ref(path), guard)


def build_task(name: str, options: dict, policy: TaskPolicy | None):
    """Task ``name`` with ``options`` over the policy's recorded ones; its observation checked against the policy."""
    recorded = dict(policy.meta.get("task_options") or {}) if policy is not None else {}
    task = registry.make_task(name, recorded | dict(options))
    steps = getattr(task, "max_steps", None)
    if not isinstance(steps, int) or steps < 1:
        raise validation.InputError(
            f"task {name!r} has no whole max_steps >= 1 (got {steps!r}); evaluate runs that many steps per episode."
        )
    if policy is not None:
        obs = jax.eval_shape(lambda: task.observation(task.random_start(jax.random.key(0))))
        if tuple(obs.shape) != (policy.policy.config.obs_dim,):
            raise validation.InputError(
                f"the policy in {policy.path} reads {policy.policy.config.obs_dim} observation components, but task "
                f"{name!r} with these options gives {tuple(obs.shape)}."
            )
    return task


def indexed_starts(task) -> int | None:
    """How many fixed starts ``task`` evaluates in order (its ``num_starts``), or None for random starts."""
    if not hasattr(task, "indexed_start"):
        return None
    count = getattr(task, "num_starts", None)
    if not isinstance(count, int) or count < 1:
        raise validation.InputError(f"a task with indexed_start needs a whole num_starts >= 1, got {count!r}.")
    return count


def sealed_notice(task) -> str | None:
    """The sentence a result on a task's sealed set carries (its ``sealed_set``), or None."""
    name = getattr(task, "sealed_set", None)
    if not name:
        return None
    return f"this result opens the sealed set {name}: report it for the final candidate only, and make no choice on it."


def episode_keys(seed: int, episodes: int) -> tuple[jax.Array, jax.Array]:
    """``(start keys, episode keys)`` ``(episodes,)`` each: episode ``i``'s start and its MPC keys."""
    base = jax.random.fold_in(jax.random.key(seed), EVAL_STREAM)
    keys = jnp.stack([jax.random.fold_in(base, i) for i in range(episodes)])
    both = jax.vmap(jax.random.split)(keys)
    return both[:, 0], both[:, 1]


@functools.lru_cache(maxsize=8)
def _runner(
    task,
    config: mpc.MPCConfig,
    num_steps: int,
    policy: SchedulerPolicy | None,
    driver=None,
    guard: mpc.Guard | None = None,
):
    """``jit(vmap)``: ``(starts (B,), keys (B,), extra) -> per-episode outputs``; cached per setting.

    A start is a key for :meth:`random_start`, or an int32 index for a task with ``indexed_start``.
    ``driver`` is a scheduler that plans by itself (``plan_fn``: the plan oracle, best-of-K) or drives
    whole episodes (``episode_fn``: the look-ahead oracle); then ``extra`` is empty. ``guard`` (a policy or
    a fixed method) is applied after every solve (:func:`alpmbd.mpc.guard_step`).
    """
    start = task.indexed_start if indexed_starts(task) is not None else task.random_start

    def tags(state0) -> dict:
        return dict(task.episode_tags(state0)) if hasattr(task, "episode_tags") else {}

    def reduce(result: mpc.EpisodeResult, state0) -> dict:
        valid = result.valid
        collision = getattr(result.metrics, "collision", None)
        return {
            "tags": tags(state0),
            "reward": jnp.sum(jnp.where(valid, result.metrics.reward, 0.0)),
            "steps": jnp.sum(valid).astype(jnp.int32),
            "collision_steps": jnp.int32(-1) if collision is None else jnp.sum(valid & collision).astype(jnp.int32),
            "T": result.info.T,
            "extra_T": result.info.extra_T,
            "fallback": result.info.fallback,
            "sigma_max": result.info.sigma_max,
            "valid": valid,
        }

    if driver is not None:
        if hasattr(driver, "plan_fn"):
            plan_fn = driver.plan_fn(task, config)
            episode = lambda state0, key: mpc.run_planned_episode(task, config, key, state0, num_steps, plan_fn)  # noqa: E731
        else:
            episode = driver.episode_fn(task, config, num_steps)

        def one_episode(k_start, key):
            state0 = start(k_start)
            return reduce(episode(state0, key), state0)

        return jax.jit(jax.vmap(one_episode))
    if policy is None:

        def one(k_start, key, T, schedule):
            choose = lambda state, k: (T, schedule)  # noqa: E731
            state0 = start(k_start)
            return reduce(mpc.run_scheduled_episode(task, config, key, state0, num_steps, choose, guard), state0)

        return jax.jit(jax.vmap(one, in_axes=(0, 0, None, None)))

    def one(k_start, key, params):
        def choose(state, k):
            T, schedule, _, _ = choose_schedule(policy, params, task.observation(state), k, True)
            return T, schedule

        state0 = start(k_start)
        return reduce(mpc.run_scheduled_episode(task, config, key, state0, num_steps, choose, guard), state0)

    return jax.jit(jax.vmap(one, in_axes=(0, 0, None)))


@dataclasses.dataclass(frozen=True)
class EpisodeBatches:
    """The episodes of one evaluation, cut into batches of one compiled ``jit(vmap)`` (:func:`prepare_batches`).

    Attributes:
      runner: the compiled function of :func:`_runner`.
      extra: its arguments after the starts and keys (a policy's parameters, a fixed ``(T, schedule)``).
      starts: ``(num_batches * size,)`` every episode's start (a key, or an int32 scenario index), padded.
      keys: ``(num_batches * size,)`` every episode's MPC key, padded with copies of the last.
      size: episodes per batch.
      episodes: episodes without the padding.
      num_steps: the control steps of every episode.
      indexed: the task's number of fixed starts (:func:`indexed_starts`), or None.
      guarded: whether a guard re-solves after every plan.
    """

    runner: Any
    extra: tuple
    starts: jax.Array
    keys: jax.Array
    size: int
    episodes: int
    num_steps: int
    indexed: int | None
    guarded: bool

    @property
    def num_batches(self) -> int:
        """Batches to run."""
        return len(self.keys) // self.size


def prepare_batches(task, scheduler, episodes: int, seed: int, horizon: int, batch: int) -> EpisodeBatches:
    """The batches of ``episodes`` episodes of ``scheduler`` on ``task`` (see :func:`evaluate_task`), not yet run."""
    validation.check_int_at_least("episodes", episodes, 1)
    validation.check_int_at_least("seed", seed, 0)
    validation.check_int_at_least("batch", batch, 1)
    is_policy = isinstance(scheduler, TaskPolicy)
    drives = hasattr(scheduler, "plan_fn") or hasattr(scheduler, "episode_fn")
    sampler_config = scheduler.sampler if is_policy or drives else scheduler.method.config
    config = mpc.MPCConfig(horizon=horizon, sampler=sampler_config)
    num_steps = int(task.max_steps)
    guard = getattr(scheduler, "guard", None)
    runner = _runner(
        task, config, num_steps, scheduler.policy if is_policy else None, scheduler if drives else None, guard
    )
    if is_policy:
        extra: tuple = (scheduler.params,)
    elif drives:
        extra = ()
    else:
        extra = (sampler.as_i32(scheduler.T), sampler.as_f32_tree(scheduler.method.schedule))
    start_keys, keys = episode_keys(seed, episodes)
    count = indexed_starts(task)
    starts = start_keys if count is None else jnp.arange(episodes, dtype=jnp.int32) % count
    size = min(batch, episodes)
    pad = -episodes % size
    starts = jnp.concatenate([starts, jnp.repeat(starts[-1:], pad, axis=0)])
    keys = jnp.concatenate([keys, jnp.repeat(keys[-1:], pad, axis=0)])
    return EpisodeBatches(runner, extra, starts, keys, size, episodes, num_steps, count, guard is not None)


def run_batch(batches: EpisodeBatches, b: int) -> dict:
    """Batch ``b``'s per-episode outputs (a tree of NumPy arrays, ``(size, ...)`` each)."""
    part = slice(b * batches.size, (b + 1) * batches.size)
    return jax.device_get(batches.runner(batches.starts[part], batches.keys[part], *batches.extra))


def _run_here(batches: EpisodeBatches, todo: list[int], done: Callable[[int, dict], None]) -> None:
    """Run the batches ``todo`` here, in order (:func:`evaluate_task`'s default ``run_batches``)."""
    for b in todo:
        done(b, run_batch(batches, b))


def evaluate_task(
    task,
    scheduler,
    episodes: int,
    seed: int,
    horizon: int,
    batch: int,
    progress: bool = True,
    *,
    store=None,
    run_batches: Callable[[EpisodeBatches, list[int], Callable[[int, dict], None]], None] | None = None,
) -> dict:
    """Run ``episodes`` episodes of ``scheduler`` on ``task``: a fixed scheduler, a :class:`TaskPolicy`, an
    oracle (:mod:`~alpmbd.evaluation.oracle`, :mod:`~alpmbd.evaluation.lookahead_oracle`) or best-of-K.

    The episodes run in batches of ``min(batch, episodes)`` (the last padded with copies). With a
    ``store`` (:class:`~alpmbd.evaluation.batch_store.BatchStore`) each finished batch is written as it
    comes in and the batches already there are not run again. ``run_batches(batches, todo, done)``
    runs the batches ``todo`` and calls ``done(b, outputs)`` here for each as it finishes (default:
    :func:`run_batch` on each, here, in order; ``alpmbd evaluate --executor ray`` runs them on a
    cluster). The records are the same whoever ran the batches, and whatever was resumed.

    Returns ``{"episodes": [record], "sealed", "num_steps", "batch", "wall_s", "resumed_batches", "backend"}``
    (``resumed_batches``: the batches read from ``store``, not run); a record
    holds ``track_index`` (the episode's index, or its start's for a task with ``indexed_start``) and
    ``episode`` (its index), ``seed`` (plus the repeat ``i // num_starts`` for such a task),
    ``reward`` (summed; None when not finite),
    ``steps``, ``collision_steps`` (None for a task without a ``collision`` metric), ``mean_T`` (every solve's
    levels: a guard's fallback and best-of-K's other solves included) and ``mean_sigma_max`` over its steps,
    ``guard_fire_rate`` and ``fallback_rate`` (the shares of steps where a guard fired, and where its plan was
    applied; 0 without a guard), and, for a task with ``episode_tags(state)`` (e.g. the traffic
    scenario's kind), ``tags``: those scalars of the start state.
    """
    from tqdm import tqdm

    started = time.perf_counter()
    batches = prepare_batches(task, scheduler, episodes, seed, horizon, batch)
    size, count = batches.size, batches.indexed
    chunks = {} if store is None else store.read(batches.num_batches)
    todo = [b for b in range(batches.num_batches) if b not in chunks]
    done = sum(min(size, episodes - b * size) for b in chunks)
    with tqdm(total=episodes, initial=done, desc=scheduler.label, disable=not progress, unit="episode") as bar:

        def finished(b: int, out: dict) -> None:
            if store is not None:
                store.write(b, out)
            chunks[b] = out
            bar.update(min(size, episodes - b * size))

        (run_batches or _run_here)(batches, todo, finished)
    ordered = [chunks[b] for b in range(batches.num_batches)]
    out = jax.tree_util.tree_map(lambda *xs: np.concatenate(xs)[:episodes], *ordered)
    records = []
    for i in range(episodes):
        valid = out["valid"][i]
        levels = (out["T"][i] + out["extra_T"][i])[valid]
        fired = (out["extra_T"][i][valid] > 0) if batches.guarded else np.zeros(levels.shape, bool)
        records.append(
            {
                "track_index": i if count is None else i % count,
                "episode": i,
                "seed": seed if count is None else seed + i // count,
                "reward": statistics.json_float(out["reward"][i]),
                "steps": int(out["steps"][i]),
                "collision_steps": None if out["collision_steps"][i] < 0 else int(out["collision_steps"][i]),
                "mean_T": float(np.mean(levels)) if valid.any() else None,
                "mean_sigma_max": statistics.json_float(np.mean(out["sigma_max"][i][valid])) if valid.any() else None,
                "guard_fire_rate": float(np.mean(fired)) if valid.any() else 0.0,
                "fallback_rate": float(np.mean(out["fallback"][i][valid])) if valid.any() else 0.0,
                **({"tags": {k: v[i].item() for k, v in out["tags"].items()}} if out["tags"] else {}),
            }
        )
    return {
        "episodes": records,
        "sealed": sealed_notice(task),
        "num_steps": batches.num_steps,
        "batch": size,
        "wall_s": {"total": time.perf_counter() - started},
        "resumed_batches": batches.num_batches - len(todo),
        "backend": jax.default_backend(),
    }


def summarize(records: list[dict]) -> dict:
    """Mean reward with its Student-t interval, worst episode, mean of the worst 10%, mean ``T`` and ``sigma_max``,
    the collision rate (None for a task without a ``collision`` metric) and the guard's mean fire and fallback
    rates (None for records made before they were kept)."""
    rewards = [r["reward"] for r in records if r["reward"] is not None]
    tail = risk.episode_risk(records)
    collisions = [r["collision_steps"] for r in records if r["collision_steps"] is not None]

    def mean(key):
        vals = [r.get(key) for r in records if r.get(key) is not None]
        return float(np.mean(vals)) if vals else None

    return {
        "episodes": len(records),
        "reward": statistics.t_interval(rewards),
        "worst_reward": tail["worst"],
        "worst_episode": tail["worst_episode"],
        "tail_mean_reward": tail["tail_mean"],
        "collision_rate": float(np.mean([c > 0 for c in collisions])) if collisions else None,
        "mean_T": mean("mean_T"),
        "mean_sigma_max": mean("mean_sigma_max"),
        "guard_fire_rate": mean("guard_fire_rate"),
        "fallback_rate": mean("fallback_rate"),
        "nonfinite_episodes": len(records) - len(rewards),
    }


def summary_payload(task_name: str, scheduler, result: dict) -> dict:
    """``summary.json``'s payload of :func:`evaluate_task`'s ``result`` for ``scheduler`` on task ``task_name``:
    ``sealed`` (:func:`sealed_notice` of the task), ``method``, ``scheduler``, ``task``, ``summary``
    (:func:`summarize`), ``wall_s``, ``num_steps``, ``batch``, ``resumed_batches`` and ``backend``."""
    return {
        "sealed": result.get("sealed"),
        "method": scheduler.label,
        "scheduler": scheduler.describe(),
        "task": task_name,
        "summary": summarize(result["episodes"]),
        "wall_s": result["wall_s"],
        "num_steps": result["num_steps"],
        "batch": result["batch"],
        "resumed_batches": result.get("resumed_batches", 0),
        "backend": result["backend"],
    }


def format_summary(payload: dict) -> str:
    """One line: method, task, episodes, reward with its interval, worst episode, worst 10%, mean T."""
    s = payload["summary"]

    def num(x, fmt):
        return "n/a" if x is None else format(x, fmt)

    collisions = "" if s["collision_rate"] is None else f", collision rate {s['collision_rate']:.2f}"
    return (
        f"{payload['method']} on task {payload['task']}: {s['episodes']} episodes, reward "
        f"{statistics.format_interval(s['reward'], prefix='95% CI ')}, worst episode {num(s['worst_reward'], '.2f')}, "
        f"worst 10% {num(s['tail_mean_reward'], '.2f')}{collisions}, mean T {num(s['mean_T'], '.2f')}, "
        f"{payload['wall_s']['total']:.1f} s wall"
    )

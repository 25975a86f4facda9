"""Evaluate one controller on a set of tracks, all episodes batched (``alpmbd evaluate``).

The controller is a fixed-schedule method (``--method vp|lp|mppi|cem`` with its ``T`` and
schedule parameters) or a trained scheduler policy (``--policy DIR``: its most likely
``(T, schedule)`` from the task's observation at every step). The episodes are every
``(track, seed j)`` pair of ``--tracks`` (``val``, the 50 validation tracks, by default;
``dev``, ``test``, ``ood`` (:mod:`alpmbd.experiments.track_sets`), ``s``, ``oval``,
``eight``, a ``.json`` track file, or a comma-separated list of those, each one *group*)
and ``j = 0 .. seeds-1``; the episode key is ``fold_in(key(seed + j), track_index)``.
All episodes run as whole episodes (:func:`alpmbd.mpc.run_episode`, or
:func:`alpmbd.mpc.run_scheduled_episode` for a policy) under one ``jit`` of a ``vmap``
over batches of ``batch`` episodes, every track padded to one shape
(:func:`alpmbd.tasks.track_io.stack_tracks`) and every episode scanned for the largest
step limit of the set, so the whole set compiles once.

Runtime is measured, not assumed: the latency of one compiled per-step controller call
(:class:`alpmbd.mpc.Controller` for a fixed method, :class:`~alpmbd.adaptive.AdaptiveController`
for a policy, its policy forward pass included) is the median over ``latency_calls`` calls
after compile, for every ``T`` the episodes used (a policy: at a recorded state where it
chose that ``T``); an episode's ``ms_per_step`` is the mean of ``latency(T_t)`` over its steps.

Writes ``episodes.json`` (one record per episode), ``summary.json`` (the method's
summary, per track group when there are several, the latency table and the wall time of
the batched evaluation) and ``config.json``. The Python API is
:func:`alpmbd.experiments.batched_episodes.evaluate_episodes`, re-exported here (``alpmbd
sweep`` calls it for every grid point); the ``--tracks`` groups are
:mod:`alpmbd.experiments.track_sets`.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from alpmbd import io, methods, mpc, schedules, validation
from alpmbd import sampler as sampler_lib
from alpmbd.experiments import common, risk, task_evaluation, track_sets
from alpmbd.experiments import lookahead_oracle as lookahead_lib
from alpmbd.experiments import oracle as oracle_lib
from alpmbd.experiments.batched_episodes import (  # noqa: F401  (the Python API, re-exported)
    DEFAULT_BATCH,
    DEFAULT_T,
    GUARD_SIGMA_MAX,
    GUARD_T,
    GUARD_THRESHOLD,
    MIN_LATENCY_CALLS,
    FixedScheduler,
    PolicyScheduler,
    Scheduler,
    evaluate_episodes,
    fixed_latency,
    fixed_scheduler,
    policy_observation,
    policy_scheduler,
)
from alpmbd.experiments.track_sets import (  # noqa: F401  (re-exported)
    DEV_GROUP,
    OOD_GROUP,
    TEST_GROUP,
    TRACK_GROUPS,
    VALIDATION_GROUP,
    parse_tracks,
    resolve_tracks,
)
from alpmbd.tasks import registry, vehicle


# -- summaries ------------------------------------------------------------------------------------
def summarize(records: Sequence[dict]) -> dict:
    """Summary over episode records (each episode weighs the same).

    ``reward``: mean with its 95% Student-t interval (:func:`~alpmbd.experiments.common.t_interval`,
    non-finite episodes left out; with several seeds per track, over the tracks' means);
    ``worst_reward`` and ``tail_mean_reward`` (the mean of the worst 10% of episodes,
    :mod:`~alpmbd.experiments.risk`); ``collision_rate``: fraction of episodes with at
    least one collision step; ``mean_collision_steps``, ``goal_rate``, ``mean_T``,
    ``mean_sigma_max``, ``mean_ms_per_step``, ``guard_fire_rate``, ``fallback_rate``: means over
    episodes (``mean_T`` and ``mean_ms_per_step`` include a guard's fallback solves);
    ``nonfinite_episodes``: a count.
    """
    n = len(records)

    def mean(name: str) -> float | None:
        vals = [r[name] for r in records if r.get(name) is not None]  # records before a field existed lack it
        return float(np.mean(vals)) if vals else None

    rewards = {(r["track_index"], r["seed"]): r["reward"] for r in records if r["reward"] is not None}
    samples, unit = risk.units(rewards)
    tail = risk.episode_risk(records)
    return {
        "episodes": n,
        "reward": common.t_interval(samples),
        "reward_unit": unit,
        "worst_reward": tail["worst"],
        "worst_episode": tail["worst_episode"],
        "tail_mean_reward": tail["tail_mean"],
        "collision_rate": float(np.mean([r["collision_steps"] > 0 for r in records])),
        "mean_collision_steps": mean("collision_steps"),
        "goal_rate": float(np.mean([r["reached_goal"] for r in records])),
        "mean_T": mean("mean_T"),
        "mean_sigma_max": mean("mean_sigma_max"),
        "mean_ms_per_step": mean("ms_per_step"),
        "nonfinite_episodes": int(sum(r["nonfinite"] for r in records)),
        "guard_fire_rate": mean("guard_fire_rate"),
        "fallback_rate": mean("fallback_rate"),
    }


def summary_payload(scheduler: Scheduler, result: dict) -> dict:
    """``summary.json``: the scheduler, its summary (and per group if several), latency table, wall time,
    and ``sealed`` (:func:`~alpmbd.experiments.track_sets.sealed_notice`: None unless a sealed set ran)."""
    records = result["episodes"]
    groups = list(dict.fromkeys(r["group"] for r in records))
    per_group = {g: summarize([r for r in records if r["group"] == g]) for g in groups} if len(groups) > 1 else {}
    return {
        "sealed": track_sets.sealed_notice(groups),
        "method": scheduler.label,
        "scheduler": scheduler.describe(),
        "summary": summarize(records),
        "groups": per_group,
        "latency_ms": result["latency_ms"],
        "wall_s": result["wall_s"],
        "num_steps": result["num_steps"],
        "batch": result["batch"],
        "backend": result["backend"],
        "track_groups": groups,
    }


def describe_point(payload: dict) -> str:
    """``LP-MBD (T=17, sigma_max=1.8)``-style name of a summary payload's scheduler."""
    s = payload["scheduler"]
    if s["kind"] in ("fixed", "best_of"):
        params = "".join(f", {k}={v:g}" for k, v in s["params"].items())
        return f"{payload['method']} (T={s['T']}{params})"
    if s["kind"] == "oracle":
        how = "" if s.get("outcome") is None else f", {s['outcome']} every {s['segment']} steps"
        return f"{payload['method']} (T in {s['Ts']}, sigma_max in {s['sigmas']}, tolerance {s['tolerance']:g}{how})"
    seed = "" if s.get("seed") is None else f", seed {s['seed']}"
    return f"{payload['method']} ({Path(s['path']).name}{seed})"


def _num(x: float | None, fmt: str) -> str:
    return "n/a" if x is None else format(x, fmt)


def format_summary(payload: dict) -> str:
    """One line: method, episodes, reward with its 95% interval, collision and goal rates, mean T, ms per step."""
    s = payload["summary"]
    r = s["reward"]
    reward = common.format_interval(r, prefix="95% CI ")
    return (
        f"{describe_point(payload)} on {','.join(payload['track_groups'])}: {s['episodes']} episodes, "
        f"reward {reward}, worst episode {_num(s.get('worst_reward'), '.2f')}, "
        f"worst 10% {_num(s.get('tail_mean_reward'), '.2f')}, collision rate {s['collision_rate']:.2f} "
        f"({_num(s['mean_collision_steps'], '.2f')} "
        f"steps/episode), goal rate {s['goal_rate']:.2f}, mean T {_num(s['mean_T'], '.2f')}, "
        f"{_num(s['mean_ms_per_step'], '.2f')} ms/step (measured), {payload['wall_s']['total']:.1f} s wall"
    )


ORACLE_OUTCOMES = ("plan", "lookahead")
"""What ``--oracle`` judges a choice by (:class:`EvaluateConfig`)."""

EPISODE_SETTINGS = ("tracks", "seeds", "seed", "num_samples", "horizon", "temperature")
"""Settings two evaluations must share to be on the same episodes."""


def read_evaluation(path: str | Path, ours: dict, who: str = "this run") -> dict:
    """The ``summary.json`` payload of an ``alpmbd evaluate`` folder, with its ``episodes`` added.

    Args:
      path: the folder.
      ours: the settings it must share (:data:`EPISODE_SETTINGS` of a config as a dict).
      who: how errors name the run asking, e.g. ``"the sweep"``.

    Raises:
      InputError: unreadable files, other episode settings, or another number of episodes
        than ``ours`` implies.
    """
    path = Path(path)
    try:
        summary, their = io.read_json(path / "summary.json"), io.read_json(path / "config.json")
    except (OSError, ValueError):
        raise validation.InputError(f"{path} holds an unreadable summary.json or config.json.") from None
    for key in EPISODE_SETTINGS:
        if their.get(key) != ours[key]:
            raise validation.InputError(
                f"the evaluation in {path} has {key}={their.get(key)!r}, {who} {key}={ours[key]!r}; "
                f"evaluate it on {who}'s episodes."
            )
    expected = len(resolve_tracks(ours["tracks"])[0]) * ours["seeds"]
    if summary.get("summary", {}).get("episodes") != expected:
        raise validation.InputError(
            f"the evaluation in {path} has {summary.get('summary', {}).get('episodes')} episodes, {who} "
            f"{expected}; evaluate it on {who}'s episodes."
        )
    try:
        summary["episodes"] = io.read_json(path / "episodes.json")["episodes"]
    except (OSError, ValueError, KeyError, TypeError):
        raise validation.InputError(f"{path} holds no readable episodes.json (alpmbd evaluate writes one).") from None
    return summary


# -- the experiment -------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class EvaluateConfig:
    """One evaluation.

    Attributes:
      policy: a policy folder (``policy.npz`` + ``policy.json``); exactly one of ``policy``,
        ``method`` and ``oracle``.
      method: a registered method (``vp``, ``lp``, ``mppi``, ``cem``).
      T: the method's noise levels, >= 2 (None: 17); ``method`` only.
      sigma_max: LP's top std > 0 (None: 1.8); ``lp`` only.
      beta0, beta1: VP's betas in (0, 1) (None: 1e-4, 1e-2); ``vp`` only.
      tracks: comma-separated track groups: ``val`` (default), ``dev``, ``test``, ``ood``
        (:mod:`~alpmbd.experiments.track_sets`; ``test`` and ``ood`` are sealed), ``s``,
        ``oval``, ``eight``, ``gen-<seed>`` or ``*.json``.
      seeds: episodes per track, >= 1.
      seed: base seed, >= 0 (episode ``(i, j)``: ``fold_in(key(seed + j), i)``).
      observation: the task's observation kind (None: the policy's, ``paper`` for a method);
        with a policy it must equal the policy's.
      num_samples, horizon, temperature: the sampler (``N``, ``H``, ``lambda``).
      batch: episodes per compiled batch, >= 1.
      latency_calls: timed calls per ``T``, >= 20.
      guard: ``policy`` only: the :class:`~alpmbd.mpc.Guard`: when the policy's plan has a
        planning reward below ``guard_threshold``, re-solve with LP-MBD at ``guard_T`` and
        ``guard_sigma_max`` and apply the better plan.
      guard_threshold, guard_T, guard_sigma_max: the guard's settings (defaults: the ones
        chosen on ``val``, :data:`~alpmbd.experiments.batched_episodes.GUARD_THRESHOLD`).
      best_of: ``method`` only: ``k >= 2`` solves per step, the best plan applied
        (:class:`~alpmbd.experiments.oracle.BestOfScheduler`; compute ``k T``); None: one.
      oracle: an oracle scheduler at ``oracle_tolerance`` with ``oracle_probes`` probes per grid point.
      oracle_outcome: what the oracle judges a choice by: ``plan`` (one solve's planning reward,
        :mod:`alpmbd.experiments.oracle`) or ``lookahead`` (the task reward of ``oracle_window``
        closed-loop steps, a choice per ``oracle_segment`` steps,
        :mod:`alpmbd.experiments.lookahead_oracle`).
      oracle_segment, oracle_window: the look-ahead oracle's segment and window (steps).
      against: ``alpmbd evaluate`` folders on the same episodes, each a comparator: the summary
        gets the risk of this controller against it (:func:`alpmbd.experiments.risk.compare`).
      task: a registered schedulable task (:mod:`alpmbd.tasks.registry`); ``vehicle`` (default) runs on
        ``tracks``; another task on ``episodes`` starts of its own ``random_start``
        (:mod:`alpmbd.experiments.task_evaluation`), where ``tracks``, ``seeds``, ``observation``,
        the guard, the oracle, best-of-K and ``against`` do not apply.
      task_options: ``(KEY, value)`` options of a non-vehicle task (over a policy's recorded ones).
      imports: modules or ``.py`` files imported first (where outside tasks register themselves).
      episodes: a non-vehicle task's episodes, >= 1.
    """

    policy: str | None = None
    method: str | None = None
    T: int | None = None
    sigma_max: float | None = None
    beta0: float | None = None
    beta1: float | None = None
    tracks: str = VALIDATION_GROUP
    seeds: int = 1
    seed: int = 0
    observation: str | None = None
    num_samples: int = 100
    horizon: int = 50
    temperature: float = vehicle.TEMPERATURE
    batch: int = DEFAULT_BATCH
    latency_calls: int = MIN_LATENCY_CALLS
    guard: bool = False
    guard_threshold: float = GUARD_THRESHOLD
    guard_T: int = GUARD_T
    guard_sigma_max: float = GUARD_SIGMA_MAX
    best_of: int | None = None
    oracle: bool = False
    oracle_tolerance: float = 0.1
    oracle_probes: int = 1
    oracle_outcome: str = "plan"
    oracle_segment: int = 20
    oracle_window: int = 40
    against: tuple[str, ...] = ()
    task: str = "vehicle"
    task_options: tuple[tuple[str, Any], ...] = ()
    imports: tuple[str, ...] = ()
    episodes: int = 32

    def __post_init__(self) -> None:
        object.__setattr__(self, "against", tuple(str(p) for p in self.against))
        object.__setattr__(self, "task_options", tuple((str(k), v) for k, v in dict(self.task_options).items()))
        object.__setattr__(self, "imports", tuple(str(m) for m in self.imports))
        for target in self.imports:
            registry.import_plugin(target)
        registry.get_task(self.task)
        validation.check_int_at_least("episodes", self.episodes, 1)
        if self.task != registry.VEHICLE:
            vehicle_only = {
                "--guard": self.guard,
                "--oracle": self.oracle,
                "--best-of": self.best_of is not None,
                "--against": bool(self.against),
                "--observation": self.observation is not None,
                "--seeds": self.seeds != 1,
            }
            used = [flag for flag, on in vehicle_only.items() if on]
            if used:
                raise validation.InputError(f"{used[0]} applies to the vehicle task, not to task {self.task!r}.")
        elif self.task_options:
            raise validation.InputError(
                f"--task-option applies to a non-vehicle --task; the vehicle runs on --tracks, got "
                f"{[k for k, _ in self.task_options]}."
            )
        given = [self.policy is not None, self.method is not None, bool(self.oracle)]
        if sum(given) != 1:
            names = "neither" if not any(given) else "more than one"
            raise validation.InputError(
                f"give exactly one of --policy DIR, --method {'|'.join(methods.method_names())} and --oracle, "
                f"got {names}."
            )
        if self.best_of is not None:
            if self.method is None:
                raise validation.InputError("--best-of applies to --method, not to --policy or --oracle.")
            validation.check_int_at_least("best-of k", self.best_of, 2)
        validation.check_choice("oracle outcome", self.oracle_outcome, ORACLE_OUTCOMES)
        if self.oracle:
            self.oracle_grid()  # checks the tolerance and probes
        schedule_options = (self.T, self.sigma_max, self.beta0, self.beta1)
        if self.policy is not None and any(v is not None for v in schedule_options):
            raise validation.InputError(
                "--T, --sigma-max, --beta0 and --beta1 apply to --method, not --policy (the policy picks its schedule)."
            )
        if self.method is not None:
            validation.check_choice("method", self.method, methods.method_names())
            if self.sigma_max is not None and self.method != "lp":
                raise validation.InputError(f"--sigma-max applies to --method lp, not {self.method}.")
            if (self.beta0 is not None or self.beta1 is not None) and self.method != "vp":
                raise validation.InputError(f"--beta0/--beta1 apply to --method vp, not {self.method}.")
            if self.T is not None:
                validation.check_int_at_least("T", self.T, 2)
        parse_tracks(self.tracks)
        validation.check_int_at_least("seeds", self.seeds, 1)
        validation.check_int_at_least("seed", self.seed, 0)
        if self.observation is not None:
            validation.check_choice("observation", self.observation, vehicle.OBSERVATIONS)
        validation.check_int_at_least("samples (N)", self.num_samples, 1)
        validation.check_int_at_least("H (horizon)", self.horizon, 1)
        validation.check_positive("temperature", self.temperature)
        validation.check_int_at_least("batch", self.batch, 1)
        validation.check_int_at_least("latency_calls", self.latency_calls, MIN_LATENCY_CALLS)
        if self.guard and self.policy is None:
            raise validation.InputError("--guard applies to --policy, not to --method or --oracle.")
        self.policy_guard()  # checks the guard's settings
        if self.method is not None:
            self.scheduler()  # checks the schedule parameters

    def oracle_grid(self) -> oracle_lib.OracleGrid | lookahead_lib.LookaheadGrid:
        """The oracle's grid (default choices) at this config's outcome, tolerance, probes (and segment, window)."""
        if self.oracle_outcome == "lookahead":
            return lookahead_lib.LookaheadGrid(
                probes=self.oracle_probes,
                segment=self.oracle_segment,
                window=self.oracle_window,
                tolerance=self.oracle_tolerance,
            )
        return oracle_lib.OracleGrid(probes=self.oracle_probes, tolerance=self.oracle_tolerance)

    def policy_guard(self) -> mpc.Guard | None:
        """The policy's guard this config names, or None."""
        if not self.guard:
            return None
        validation.check_positive("guard sigma_max", self.guard_sigma_max)
        return mpc.Guard(float(self.guard_threshold), self.guard_T, schedules.LPSchedule(float(self.guard_sigma_max)))

    def scheduler(self) -> Scheduler:
        """The scheduler this config names (a policy is loaded: InputError for a bad folder or observation)."""
        if self.task != registry.VEHICLE and self.policy is not None:
            return task_evaluation.load_task_policy(self.policy, self.task, self.num_samples, self.temperature)
        if self.policy is not None:
            return policy_scheduler(
                self.policy, self.num_samples, self.temperature, self.observation, self.policy_guard()
            )
        if self.oracle:
            config = sampler_lib.SamplerConfig(num_samples=self.num_samples, temperature=self.temperature)
            if self.oracle_outcome == "lookahead":
                return lookahead_lib.LookaheadOracleScheduler(self.oracle_grid(), config)
            return oracle_lib.OracleScheduler(self.oracle_grid(), config)
        params = {"sigma_max": self.sigma_max, "beta0": self.beta0, "beta1": self.beta1}
        T = DEFAULT_T if self.T is None else self.T
        if self.best_of is not None:
            return oracle_lib.best_of_scheduler(
                self.method, T, self.best_of, params, self.num_samples, self.temperature
            )
        return fixed_scheduler(self.method, T, params, self.num_samples, self.temperature)


Config = EvaluateConfig


def run(config: EvaluateConfig, out: Path, progress: bool = True) -> dict:
    """Evaluate and write ``episodes.json``, ``summary.json`` and ``config.json`` into ``out``.

    Everything is checked (tracks read, policy loaded) before ``out`` is written. Returns
    the ``summary.json`` payload.
    """
    scheduler = config.scheduler()
    if config.task != registry.VEHICLE:
        return _run_task(config, scheduler, Path(out), progress)
    track_list, groups = resolve_tracks(config.tracks)
    ours = dataclasses.asdict(config)
    comparators = {Path(p).name: read_evaluation(p, ours, "this evaluation") for p in config.against}
    out = Path(out)
    common.write_config(out, dataclasses.asdict(config))
    result = evaluate_episodes(
        track_list,
        scheduler,
        groups=groups,
        seeds=config.seeds,
        seed=config.seed,
        horizon=config.horizon,
        batch=config.batch,
        latency_calls=config.latency_calls,
        progress=progress,
    )
    payload = summary_payload(scheduler, result)
    payload["against"] = {
        name: {"scheduler": other["scheduler"], **risk.compare(result["episodes"], other["episodes"])}
        for name, other in comparators.items()
    }
    io.write_json(out / "episodes.json", {"method": scheduler.label, "episodes": result["episodes"]})
    io.write_json(out / "summary.json", payload)
    return payload


def _run_task(config: EvaluateConfig, scheduler, out: Path, progress: bool) -> dict:
    """``run`` for a non-vehicle task (:mod:`alpmbd.experiments.task_evaluation`)."""
    policy = scheduler if isinstance(scheduler, task_evaluation.TaskPolicy) else None
    task = task_evaluation.build_task(config.task, dict(config.task_options), policy)
    common.write_config(out, dataclasses.asdict(config))
    result = task_evaluation.evaluate_task(
        task, scheduler, config.episodes, config.seed, config.horizon, config.batch, progress
    )
    payload = {
        "sealed": None,
        "method": scheduler.label,
        "scheduler": scheduler.describe(),
        "task": config.task,
        "summary": task_evaluation.summarize(result["episodes"]),
        "wall_s": result["wall_s"],
        "num_steps": result["num_steps"],
        "batch": result["batch"],
        "backend": result["backend"],
        "against": {},
    }
    io.write_json(out / "episodes.json", {"method": scheduler.label, "episodes": result["episodes"]})
    io.write_json(out / "summary.json", payload)
    return payload


def _cmd(args: argparse.Namespace) -> int:
    for target in args.imports or ():
        registry.import_plugin(target)
    config = EvaluateConfig(
        policy=args.policy,
        method=args.method,
        T=args.T,
        sigma_max=args.sigma_max,
        beta0=args.beta0,
        beta1=args.beta1,
        tracks=args.tracks,
        seeds=args.seeds,
        seed=args.seed,
        observation=args.observation,
        num_samples=args.samples,
        horizon=args.horizon,
        temperature=args.temperature,
        batch=args.batch,
        guard=args.guard,
        guard_threshold=args.guard_threshold,
        guard_T=args.guard_T,
        guard_sigma_max=args.guard_sigma_max,
        best_of=args.best_of,
        oracle=args.oracle,
        oracle_tolerance=args.oracle_tolerance,
        oracle_probes=args.oracle_probes,
        oracle_outcome=args.oracle_outcome,
        oracle_segment=args.oracle_segment,
        oracle_window=args.oracle_window,
        against=tuple(p for p in (args.against or "").split(",") if p),
        task=args.task or registry.VEHICLE,
        task_options=tuple(registry.parse_option(o) for o in args.task_options or ()),
        imports=tuple(args.imports or ()),
        episodes=args.episodes,
    )
    out = common.out_dir(args, "evaluate")
    payload = run(config, out, progress=not args.quiet)
    if config.task != registry.VEHICLE:
        print(task_evaluation.format_summary(payload))
        print(f"results: {out / 'summary.json'}, {out / 'episodes.json'}")
        return 0
    print(format_summary(payload))
    for name, c in payload["against"].items():
        d, worst = c["difference"], c["worst"]
        print(
            f"against {name}: paired difference {common.format_interval(d, prefix='95% CI ')} over {d['n']} "
            f"{c['unit']}s, worst episode {'n/a' if worst is None else format(worst['difference'], '+.2f')}, "
            f"worst 10% {_num(c['tail_mean'], '+.2f')}, episodes only this collides {c['a_collides_only']}, "
            f"only {name} collides {c['b_collides_only']}"
        )
    if payload["sealed"]:
        print(f"note: {payload['sealed']}")
    print(f"results: {out / 'summary.json'}, {out / 'episodes.json'}")
    return 0


def add_guard_args(p: argparse.ArgumentParser) -> None:
    """``--guard``, ``--guard-threshold``, ``--guard-T``, ``--guard-sigma-max`` (``args.guard``, ...)."""
    p.add_argument(
        "--guard",
        action="store_true",
        help="a policy's guard: re-solve with LP-MBD (--guard-T, --guard-sigma-max) when the plan's planning "
        "reward is below --guard-threshold, and apply the better plan [off]",
    )
    p.add_argument(
        "--guard-threshold",
        type=float,
        default=GUARD_THRESHOLD,
        help=f"the guard's planning-reward threshold [{GUARD_THRESHOLD}, chosen on val]",
    )
    p.add_argument("--guard-T", type=int, default=GUARD_T, help=f"the guard's fallback T >= 2 [{GUARD_T}]")
    p.add_argument(
        "--guard-sigma-max",
        type=float,
        default=GUARD_SIGMA_MAX,
        help=f"the guard's fallback sigma_max > 0 [{GUARD_SIGMA_MAX}]",
    )


def add_sampler_args(p: argparse.ArgumentParser) -> None:
    """The sampler and batching options ``evaluate`` and ``sweep`` share: ``--samples``, ``--horizon``,
    ``--temperature``, ``--batch`` (read back as ``args.samples``, ``args.horizon``, ...)."""
    p.add_argument("--samples", type=int, default=100, help="samples per level N >= 1 [100]")
    p.add_argument("--horizon", type=int, default=50, help="planning horizon H >= 1 [50]")
    p.add_argument(
        "--temperature",
        type=float,
        default=vehicle.TEMPERATURE,
        help=f"softmax weighting temperature lambda > 0 of every method and policy [{vehicle.TEMPERATURE}, the "
        "vehicle task's]",
    )
    p.add_argument("--batch", type=int, default=DEFAULT_BATCH, help=f"episodes per compiled batch [{DEFAULT_BATCH}]")


def add_subcommand(subparsers) -> None:
    """Register ``alpmbd evaluate`` (``--policy DIR | --method M [--T --sigma-max --beta0 --beta1]``, tracks, seeds)."""
    p = subparsers.add_parser(
        "evaluate",
        help="one method or policy on a track set (the 50 validation tracks by default), episodes batched",
        description="Evaluate one trained policy or fixed-schedule method on a track set (the 50 validation tracks "
        "by default), episodes batched; writes episodes.json, summary.json and config.json to --out.",
    )
    p.add_argument("--policy", default=None, metavar="DIR", help="a trained policy folder (or give --method)")
    p.add_argument(
        "--method", default=None, choices=methods.method_names(), help="a fixed-schedule method (or give --policy)"
    )
    p.add_argument("--T", type=int, default=None, help=f"the method's noise levels, >= 2 [{DEFAULT_T}]")
    p.add_argument("--sigma-max", type=float, default=None, help=f"LP top std > 0 [{schedules.DEFAULT_SIGMA_MAX}]")
    p.add_argument("--beta0", type=float, default=None, help=f"VP first beta [{schedules.DEFAULT_BETA0}]")
    p.add_argument("--beta1", type=float, default=None, help=f"VP last beta [{schedules.DEFAULT_BETA1}]")
    p.add_argument(
        "--tracks",
        default=VALIDATION_GROUP,
        help="val, dev, test, ood (test and ood are sealed), s, oval, eight, gen-<seed> or FILE.json, "
        "comma-separated groups [val]",
    )
    p.add_argument("--seeds", type=int, default=1, help="episodes per track, >= 1 [1]")
    p.add_argument("--seed", type=int, default=0, help="base seed, >= 0 [0]")
    p.add_argument(
        "--observation", default=None, choices=vehicle.OBSERVATIONS, help="what the policy reads [the policy's; paper]"
    )
    p.add_argument(
        "--best-of",
        type=int,
        default=None,
        metavar="K",
        help="--method only: K >= 2 solves per step, the best plan applied (compute K T) [one]",
    )
    p.add_argument(
        "--oracle",
        action="store_true",
        help="the oracle scheduler (probe every (T, sigma_max) of a grid, "
        "apply the cheapest sufficient choice to a fresh solve) instead of --policy or --method",
    )
    p.add_argument(
        "--oracle-tolerance", type=float, default=0.1, help="the oracle's relative tolerance in [0, 1) [0.1]"
    )
    p.add_argument(
        "--oracle-outcome",
        default="plan",
        help="what the oracle judges a choice by: plan (one solve's planning reward) or lookahead "
        "(the task reward of closed-loop probes) [plan]",
    )
    p.add_argument("--oracle-probes", type=int, default=1, help="the oracle's probes per grid point, >= 1 [1]")
    p.add_argument(
        "--oracle-segment", type=int, default=20, help="lookahead: steps each choice is applied for, >= 1 [20]"
    )
    p.add_argument(
        "--oracle-window", type=int, default=40, help="lookahead: closed-loop steps a probe runs, >= segment [40]"
    )
    p.add_argument(
        "--against",
        default=None,
        metavar="DIR,...",
        help="alpmbd evaluate folders on the same episodes: the risk of this controller against each",
    )
    p.add_argument(
        "--task",
        default=None,
        help=f"a registered schedulable task ({', '.join(registry.task_names())}, or one --import registers); "
        "a non-vehicle task runs --episodes starts of its own random_start [vehicle]",
    )
    p.add_argument(
        "--task-option",
        dest="task_options",
        action="append",
        default=None,
        metavar="KEY=VALUE",
        help="an option of a non-vehicle --task (repeatable; over a policy's recorded options)",
    )
    p.add_argument(
        "--import",
        dest="imports",
        action="append",
        default=None,
        metavar="MODULE_OR_FILE",
        help="import a module or .py file first, where outside tasks call register_task (repeatable)",
    )
    p.add_argument("--episodes", type=int, default=32, help="a non-vehicle task's episodes >= 1 [32]")
    add_guard_args(p)
    add_sampler_args(p)
    common.add_run_args(p, "evaluate")
    p.set_defaults(func=_cmd)

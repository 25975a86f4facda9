"""Evaluate one controller on a set of tracks, all episodes batched (``alpmbd evaluate``).

The controller is a fixed-schedule method (``--method vp|lp|mppi|cem`` with its ``T`` and
schedule parameters) or a trained scheduler policy (``--policy DIR``: its most likely
``(T, schedule)`` from the task's observation at every step). The episodes are every
``(track, seed j)`` pair of ``--tracks`` (``val``, the 50 validation tracks, by default;
``dev``, ``test``, ``ood`` (:mod:`alpmbd.evaluation.track_sets`), ``s``, ``oval``,
``eight``, a ``.json`` track file, or a comma-separated list of those, each one *group*)
and ``j = 0 .. seeds-1``; the episode key is ``fold_in(key(seed + j), track_index)``.
All episodes run as whole episodes (:func:`alpmbd.mpc.run_episode`, or
:func:`alpmbd.mpc.run_scheduled_episode` for a policy) under one ``jit`` of a ``vmap``
over batches of ``batch`` episodes, every track padded to one shape
(:func:`alpmbd.tasks.vehicle.track_files.stack_tracks`) and every episode scanned for the largest
step limit of the set, so the whole set compiles once.

Runtime is measured, not assumed: the latency of one compiled per-step controller call
(:class:`alpmbd.mpc.Controller` for a fixed method, :class:`~alpmbd.adaptive.AdaptiveController`
for a policy, its policy forward pass included) is the median over ``latency_calls`` calls
after compile, for every ``T`` the episodes used (a policy: at a recorded state where it
chose that ``T``); an episode's ``ms_per_step`` is the mean of ``latency(T_t)`` over its steps.

Writes ``episodes.json`` (one record per episode), ``summary.json`` (the method's
summary, per track group when there are several, the latency table and the wall time of
the batched evaluation) and ``config.json``. The Python API is
:func:`alpmbd.evaluation.batched_episodes.evaluate_episodes`, re-exported here (``alpmbd
sweep`` calls it for every grid point); the ``--tracks`` groups are
:mod:`alpmbd.evaluation.track_sets`.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
from pathlib import Path

from alpmbd import io, methods, provenance, records, validation
from alpmbd.evaluation import batch_store, risk, task_evaluation
from alpmbd.evaluation.batched_episodes import (  # noqa: F401  (the Python API, re-exported)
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
from alpmbd.evaluation.evaluation_summary import (  # noqa: F401  (re-exported)
    EPISODE_SETTINGS,
    ORACLE_OUTCOMES,
    _num,
    describe_point,
    format_summary,
    read_evaluation,
    summarize,
    summary_payload,
)
from alpmbd.evaluation.track_sets import (  # noqa: F401  (re-exported)
    DEV_GROUP,
    OOD_GROUP,
    TEST_GROUP,
    TRACK_GROUPS,
    VALIDATION_GROUP,
    parse_tracks,
    resolve_tracks,
)
from alpmbd.experiments import common, method_args
from alpmbd.experiments import executor as executor_lib
from alpmbd.experiments.evaluate_config import PARAM_FIELDS, EvaluateConfig
from alpmbd.tasks import registry, vehicle

COMMAND = "evaluate"
"""The ``alpmbd`` subcommand this module registers."""
Config = EvaluateConfig


def run(
    config: EvaluateConfig,
    out: Path,
    progress: bool = True,
    executor: executor_lib.ExecutorConfig = executor_lib.LOCAL,
) -> dict:
    """Evaluate and write ``episodes.json``, ``summary.json`` and ``config.json`` into ``out``.

    Everything is checked (tracks read, policy loaded, the executor) before ``out`` is written.
    On a non-vehicle task the episodes' batches are the units of ``executor`` (here, in order, by
    default; or on a Ray cluster, :func:`batch_unit`), and each finished batch is kept in
    ``out/batches`` until the records are written, so an interrupted run given the same ``out``
    resumes at the first unfinished batch. Returns the ``summary.json`` payload.
    """
    executor_lib.check_available(executor)
    if config.task == registry.VEHICLE and executor.kind != "local":
        raise validation.InputError(
            f"--executor {executor.kind} runs the batches of a non-vehicle --task; the vehicle's evaluation runs "
            "here (give --executor local)."
        )
    scheduler = config.scheduler()
    if config.task != registry.VEHICLE:
        return _run_task(config, scheduler, Path(out), progress, executor)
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


BATCHES = "batches"
"""The folder of a non-vehicle evaluation's finished batches inside its ``--out`` (removed at the end)."""


def _run_task(
    config: EvaluateConfig, scheduler, out: Path, progress: bool, executor: executor_lib.ExecutorConfig
) -> dict:
    """``run`` for a non-vehicle task (:mod:`alpmbd.evaluation.task_evaluation`)."""
    policy = scheduler if isinstance(scheduler, task_evaluation.TaskPolicy) else None
    task = task_evaluation.build_task(config.task, dict(config.task_options), policy)
    settings = provenance.portable_paths(dataclasses.asdict(config))
    store = batch_store.BatchStore(out / BATCHES, batch_store.fingerprint(settings))
    store.check()  # before config.json is replaced: batches of other settings are refused
    common.write_config(out, dataclasses.asdict(config))
    result = task_evaluation.evaluate_task(
        task,
        scheduler,
        config.episodes,
        config.seed,
        config.horizon,
        config.batch,
        progress,
        store=store,
        run_batches=functools.partial(_run_batches, executor, _for_workers(config)),
    )
    payload = {**task_evaluation.summary_payload(config.task, scheduler, result), "against": {}}
    io.write_json(out / "episodes.json", {"method": scheduler.label, "episodes": result["episodes"]})
    io.write_json(out / "summary.json", payload)
    store.clear()
    return payload


def _run_batches(
    executor: executor_lib.ExecutorConfig,
    worker_config: EvaluateConfig,
    batches: task_evaluation.EpisodeBatches,
    todo: list[int],
    done,
) -> None:
    """Every batch of ``todo`` as a unit of ``executor``: here, the prepared ``batches``; on Ray, :func:`batch_unit`
    of ``worker_config``. ``done(b, outputs)`` runs here as each finishes."""
    if executor.kind == "local":
        units = [executor_lib.Unit(f"batch {b}", task_evaluation.run_batch, (batches, b)) for b in todo]
    else:
        units = [executor_lib.Unit(f"batch {b}", batch_unit, (worker_config, b)) for b in todo]
    executor_lib.run_units(units, executor, lambda unit, out: done(unit.args[-1], out))


def _absolute(path: str) -> str:
    """A policy reference (a folder or ``BOOK.jsonl#NAME``) or an imported ``.py`` file, made absolute (a worker's
    working directory is not this one's); a module name is kept."""
    book, name = records.split_ref(path)
    if name is not None:
        return f"{book.resolve()}{records.REF_SEPARATOR}{name}"
    return str(book.resolve()) if book.exists() else path


def _for_workers(config: EvaluateConfig) -> EvaluateConfig:
    """``config`` with its policy and imported files as absolute paths, for :func:`batch_unit` in a worker."""
    policy = None if config.policy is None else _absolute(config.policy)
    return dataclasses.replace(config, policy=policy, imports=tuple(_absolute(m) for m in config.imports))


@functools.lru_cache(maxsize=2)
def _worker_batches(config: EvaluateConfig) -> task_evaluation.EpisodeBatches:
    """The batches of ``config``'s evaluation, built (and compiled at the first batch) once per worker process."""
    config = dataclasses.replace(config)  # re-runs the checks, and imports config.imports in this process
    scheduler = config.scheduler()
    policy = scheduler if isinstance(scheduler, task_evaluation.TaskPolicy) else None
    task = task_evaluation.build_task(config.task, dict(config.task_options), policy)
    return task_evaluation.prepare_batches(task, scheduler, config.episodes, config.seed, config.horizon, config.batch)


def batch_unit(config: EvaluateConfig, b: int) -> dict:
    """Batch ``b`` of ``config``'s evaluation on a non-vehicle task, as a unit of an executor
    (:mod:`alpmbd.experiments.executor`): built in this (worker) process from the config alone, the outputs
    :func:`~alpmbd.evaluation.task_evaluation.run_batch` returns."""
    return task_evaluation.run_batch(_worker_batches(config), b)


def _number_list(text: str | None, flag: str, cast: type, what: str) -> tuple | None:
    """``--flag 3,9`` as a tuple of ``cast`` values (their range and order are checked by the oracle's grid)."""
    if text is None:
        return None
    try:
        return tuple(cast(x) for x in text.split(","))
    except ValueError:
        raise validation.InputError(f"{flag} must be comma-separated {what}, got {text!r}.") from None


def _cmd(args: argparse.Namespace) -> int:
    fields, params = method_args.split_params(method_args.given_params(args), PARAM_FIELDS)
    config = EvaluateConfig(
        policy=args.policy,
        method=args.method,
        T=args.T,
        **fields,
        params=params,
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
        oracle_sigmas=_number_list(args.oracle_sigmas, "--oracle-sigmas", float, "numbers"),
        oracle_Ts=_number_list(args.oracle_Ts, "--oracle-Ts", int, "whole numbers"),
        oracle_method=args.oracle_method,
        against=tuple(p for p in (args.against or "").split(",") if p),
        task=args.task or registry.VEHICLE,
        task_options=tuple(registry.parse_option(o) for o in args.task_options or ()),
        imports=tuple(args.imports or ()),
        episodes=args.episodes,
    )
    executor = executor_lib.executor_from_args(args)
    out = common.out_dir(args, COMMAND)
    payload = run(config, out, progress=not args.quiet, executor=executor)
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
        help="a guard on a policy (on a non-vehicle --task, also on a --method): re-solve with LP-MBD (--guard-T, "
        "--guard-sigma-max) when the plan's planning reward is below --guard-threshold, and apply the better plan "
        "[off]",
    )
    p.add_argument(
        "--guard-threshold",
        type=float,
        default=GUARD_THRESHOLD,
        help=f"the guard's planning-reward threshold [{GUARD_THRESHOLD}, chosen on the vehicle's val]",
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
    """Register ``alpmbd evaluate`` (``--policy DIR | --method M [--T] [--<param> ...]``, tracks, seeds); the method
    parameters' flags come from the registered methods (:func:`alpmbd.experiments.method_args.add_method_args`)."""
    p = subparsers.add_parser(
        COMMAND,
        help="one method or policy on a track set (the 50 validation tracks by default), episodes batched",
        description="Evaluate one trained policy or fixed-schedule method on a track set (the 50 validation tracks "
        "by default), episodes batched; writes episodes.json, summary.json and config.json to --out.",
    )
    p.add_argument("--policy", default=None, metavar="DIR", help="a trained policy folder (or give --method)")
    p.add_argument(
        "--method", default=None, choices=methods.method_names(), help="a fixed-schedule method (or give --policy)"
    )
    p.add_argument("--T", type=int, default=None, help=f"the method's noise levels, >= 2 [{DEFAULT_T}]")
    method_args.add_method_args(p)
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
        "--oracle-sigmas",
        default=None,
        metavar="S,...",
        help="the LP sigma_max values the oracle chooses among, each > 0 [0.3,0.8, chosen on the vehicle's val]",
    )
    p.add_argument(
        "--oracle-Ts",
        default=None,
        metavar="T,...",
        help="the T values the oracle chooses among, each >= 2, increasing [3,5,9,13,17,25]",
    )
    p.add_argument(
        "--oracle-method",
        default="lp",
        help="lookahead: the oracle's solver, lp (--oracle-sigmas are sigma_max) or cem (CEM's sampler, "
        "--oracle-sigmas its initial std [0.3]); with --guard on a non-vehicle task, guarded [lp]",
    )
    p.add_argument(
        "--against",
        default=None,
        metavar="DIR,...",
        help="alpmbd evaluate folders on the same episodes: the risk of this controller against each",
    )
    common.add_task_args(
        p,
        "a non-vehicle task runs --episodes starts of its own random_start [vehicle]",
        "repeatable; over a policy's recorded options",
    )
    p.add_argument("--episodes", type=int, default=32, help="a non-vehicle task's episodes >= 1 [32]")
    add_guard_args(p)
    add_sampler_args(p)
    executor_lib.add_executor_args(p)
    common.add_run_args(p, COMMAND)
    p.set_defaults(func=_cmd)

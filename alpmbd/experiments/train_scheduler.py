"""``alpmbd train``: PPO training of the ALP/AVP scheduler (paper Alg. 1) on any registered schedulable task.

The task is the vehicle by default, or any task of :mod:`alpmbd.tasks.registry` (``--task NAME``,
its options by ``--task-option KEY=VALUE``; outside code registers its own and is named by
``--import MODULE_OR_FILE``).

A run folder holds::

    config.json       the full TrainConfig (what ``--resume`` rebuilds everything from)
    provenance.json   code revision and library versions of every start/resume of the run
    checkpoint.npz    the whole TrainState (params, optimizer, environments, key, iteration)
    curve.csv/.png    the learning curve, one row per iteration
    policy.npz/.json  the latest policy alone (what ``table2``/the demo load)

Checkpoints are written atomically every ``checkpoint_every`` iterations, at the end and
when interrupted (Ctrl-C), so ``--resume DIR`` continues exactly where the run stopped:
a resumed run produces the same parameters, bit for bit, as an uninterrupted one.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import time
from pathlib import Path
from typing import Any

import numpy as np

from alpmbd import provenance, validation
from alpmbd.adaptive import checkpoint, policy_io, ppo
from alpmbd.adaptive.policy import SchedulerPolicy
from alpmbd.adaptive.spaces import SPACE_LABELS, space_kinds
from alpmbd.experiments import common
from alpmbd.experiments import executor as executor_lib
from alpmbd.experiments.train_config import (  # noqa: F401  (re-exported)
    RANDOM_TRACKS,
    VEHICLE_FIELDS,
    TrainConfig,
    with_total_steps,
)
from alpmbd.experiments.training_curve import (  # noqa: F401  (re-exported)
    CURVE_FIELDS,
    INTEGER_COLUMNS,
    METRIC_COLUMNS,
    _curve_row,
    _write_curve,
    plot_curve,
    read_curve,
)
from alpmbd.tasks import registry, vehicle


def _save(
    out: Path, config: TrainConfig, policy: SchedulerPolicy, state: ppo.TrainState, rows: list[dict], origin: dict
) -> None:
    """Curve, policy and checkpoint, each atomic; the checkpoint last (resume trusts it).

    ``origin``: the code revision and library versions of the process training now
    (:func:`_origin`), recorded in ``policy.json``.
    """
    iteration = int(state.iteration)
    _write_curve(out / "curve.csv", rows[:iteration])
    meta = {
        "train_config": config.to_dict(),
        "seed": config.ppo.seed,
        "iteration": iteration,
        "env_steps": iteration * config.ppo.steps_per_iteration,
        "observation": config.observation if config.task == registry.VEHICLE else None,
        **config.task_record(),
        **origin,
    }
    policy_io.save_policy(out, policy, state.params, meta)
    checkpoint.save_pytree(out / "checkpoint.npz", state)


def _origin(out: Path, iteration: int) -> dict:
    """The code revision and library versions of this process, read once when it starts (or resumes) training.

    Each start appends ``{"from_iteration", "code_revision", "library_versions"}`` to
    ``out/provenance.json``, so a run resumed under other code says so.
    """
    origin = {"code_revision": provenance.code_revision(), "library_versions": provenance.library_versions()}
    path = out / "provenance.json"
    segments = checkpoint.load_json(path) if path.is_file() else []
    segments = [seg for seg in segments if seg["from_iteration"] < iteration] + [
        {"from_iteration": iteration, **origin}
    ]
    checkpoint.save_json(path, segments)
    return origin


def train(
    config: TrainConfig,
    out: Path,
    *,
    resume: bool = False,
    progress: bool = True,
    stop_after: int | None = None,
    extend_steps: int | None = None,
) -> tuple[ppo.TrainState, list[dict]]:
    """Train (or continue training) into ``out``; returns the final state and the curve rows.

    Args:
      config: the run's config (with ``resume``, the one in ``out/config.json`` is used).
      out: run folder.
      resume: continue from ``out/checkpoint.npz``.
      progress: show a progress bar.
      stop_after: stop (with a checkpoint) after this many iterations in total, as if
        interrupted; for tests and for splitting long runs.
      extend_steps: with ``resume``, raise the run's total to this many environment steps
        (``config.json`` is updated; a run extended this way equals one started with the
        larger total, because every iteration depends only on the state before it).
    """
    out = Path(out)
    if resume:
        config = TrainConfig.from_dict(checkpoint.load_json(out / "config.json"))
        if extend_steps is not None:
            extended = with_total_steps(config, extend_steps)
            if extended.ppo.iterations < config.ppo.iterations:
                raise validation.InputError(
                    f"--steps {extend_steps} is below the run's total of "
                    f"{config.ppo.iterations * config.ppo.steps_per_iteration} steps; it can only be raised."
                )
            config = extended
    env, policy = config.build()
    state = ppo.init_state(env, policy, config.ppo)
    rows: list[dict] = []
    if resume:
        state = checkpoint.load_pytree(out / "checkpoint.npz", state)
        rows = read_curve(out / "curve.csv")[: int(state.iteration)]
        if len(rows) != int(state.iteration):
            raise validation.InputError(
                f"{out / 'curve.csv'} has {len(rows)} rows but the checkpoint is at iteration {int(state.iteration)}."
            )
        if extend_steps is not None:
            checkpoint.save_json(out / "config.json", config.to_dict())
    else:
        if (out / "checkpoint.npz").exists():
            raise validation.InputError(f"{out} already holds a training run; use --resume {out} or another --out.")
        out.mkdir(parents=True, exist_ok=True)
        checkpoint.save_json(out / "config.json", config.to_dict())
    origin = _origin(out, int(state.iteration))
    start_wall = time.perf_counter() - (rows[-1]["wall_s"] if rows else 0.0)

    def record(state: ppo.TrainState, metrics: ppo.IterationMetrics) -> None:
        it = int(state.iteration)
        rows.append(_curve_row(it, it * config.ppo.steps_per_iteration, time.perf_counter() - start_wall, metrics))

    state = ppo.train(
        env,
        policy,
        config.ppo,
        state=state,
        until=stop_after,
        save=lambda state: _save(out, config, policy, state, rows, origin),
        save_every=config.checkpoint_every,
        on_iteration=record,
        progress=progress,
        desc=f"train {config.scheduler}",
    )
    if not (out / "checkpoint.npz").exists():
        _save(out, config, policy, state, rows, origin)
    if config.task != registry.VEHICLE:
        where = f"task '{config.task}'"
    elif config.track == RANDOM_TRACKS:
        where = f"{config.train_tracks} generated tracks ({config.observation})"
    else:
        where = f"track '{config.track}' ({config.observation})"
    plot_curve(rows, out / "curve.png", f"{SPACE_LABELS[config.scheduler]} PPO on {where}")
    return state, rows


def summary(rows: list[dict], last: int = 5) -> dict[str, Any]:
    """Mean of the first and last ``last`` iterations' metrics (for the CLI)."""

    def mean(sel, key):
        vals = [r[key] for r in sel if r[key] is not None]
        return float(np.mean(vals)) if vals else None

    first, final = rows[:last], rows[-last:]
    keys = ("reward", "task_reward", "T", "sigma_max", "episode_task_return")
    return {"first": {k: mean(first, k) for k in keys}, "last": {k: mean(final, k) for k in keys}}


COMMAND = "train"
"""The ``alpmbd`` subcommand this module registers."""
Config = TrainConfig


def run(
    config: TrainConfig,
    out: Path,
    progress: bool = True,
    *,
    resume: bool = False,
    stop_after: int | None = None,
    extend_steps: int | None = None,
) -> dict:
    """Train (or, with ``resume``, continue) into ``out`` (:func:`train`); returns the run's summary.

    Returns:
      ``{"out", "iteration", "env_steps", "config", "summary"}``: the folder, the
      iterations trained in all, their environment steps, the run's config and the
      first/last-iterations :func:`summary` of its curve.
    """
    state, rows = train(
        config, Path(out), resume=resume, progress=progress, stop_after=stop_after, extend_steps=extend_steps
    )
    if resume:
        config = TrainConfig.from_dict(checkpoint.load_json(Path(out) / "config.json"))
    iteration = int(state.iteration)
    return {
        "out": str(out),
        "iteration": iteration,
        "env_steps": iteration * config.ppo.steps_per_iteration,
        "config": config.to_dict(),
        "summary": summary(rows),
    }


def train_unit(config: dict, out: str, resume: bool, extend_steps: int | None) -> dict:
    """One training run as a unit of an executor (:mod:`alpmbd.experiments.executor`): :func:`run` with no
    progress bar, from the config's dict (``TrainConfig.to_dict``). The run folder ``out`` is written by the
    worker itself as it trains (checkpoints, curve, policy), so on a multi-node cluster it must be on a
    filesystem every node shares."""
    return run(TrainConfig.from_dict(config), Path(out), progress=False, resume=resume, extend_steps=extend_steps)


SEED_FOLDER = "seed{seed}"
"""The run folder of one seed of ``train --seeds`` under ``--out``."""


def seed_runs(parent: Path) -> dict[int, Path]:
    """``{seed: run folder}`` of a ``train --seeds`` folder (``seed<k>/`` holding a ``config.json``), by seed."""
    found = {}
    for folder in Path(parent).glob("seed*"):
        tail = folder.name[len("seed") :]
        if tail.isdigit() and (folder / "config.json").is_file():
            found[int(tail)] = folder
    return dict(sorted(found.items()))


def run_seeds(
    config: TrainConfig,
    parent: Path,
    seeds: tuple[int, ...],
    progress: bool = True,
    executor: executor_lib.ExecutorConfig = executor_lib.LOCAL,
    extend_steps: int | None = None,
) -> list[dict]:
    """Train ``config`` once per seed (``config.ppo.seed`` replaced) into ``parent/seed<k>``; each seed is a unit.

    A seed folder that already holds a run is resumed, when its config is this one's for its seed (else one
    sentence, before anything runs); a finished one returns at once. The runs are the ones ``train --seed K
    --out parent/seed<K>`` makes, bit for bit, whichever executor runs them. Returns each seed's :func:`run`
    payload, in the order of ``seeds``.
    """
    executor_lib.check_available(executor)
    validation.check_int_at_least("seeds (count)", len(seeds), 1)
    if len(set(seeds)) != len(seeds):
        raise validation.InputError(f"--seeds lists a seed more than once: {list(seeds)}; give each seed once.")
    plans = []
    for seed in seeds:
        validation.check_int_at_least("seed", seed, 0)
        folder = Path(parent) / SEED_FOLDER.format(seed=seed)
        wanted = dataclasses.replace(config, ppo=dataclasses.replace(config.ppo, seed=seed))
        resume = (folder / "checkpoint.npz").exists()
        if resume:
            held = TrainConfig.from_dict(checkpoint.load_json(folder / "config.json"))
            if extend_steps is not None:
                held = dataclasses.replace(held, ppo=dataclasses.replace(held.ppo, iterations=wanted.ppo.iterations))
            if held.to_dict() != wanted.to_dict():
                raise validation.InputError(
                    f"{folder} holds a training run with another config than this one for seed {seed}; "
                    "use the same settings to resume or another --out."
                )
        plans.append((seed, folder, wanted, resume))
    local = executor.kind == "local"
    units = [
        executor_lib.Unit(
            SEED_FOLDER.format(seed=seed),
            functools.partial(run, progress=progress, resume=resume, extend_steps=extend_steps)
            if local
            else train_unit,
            (wanted, folder) if local else (wanted.to_dict(), str(folder), resume, extend_steps),
        )
        for seed, folder, wanted, resume in plans
    ]
    results: dict[str, dict] = {}
    executor_lib.run_units(units, executor, lambda unit, payload: results.__setitem__(unit.name, payload))
    return [results[unit.name] for unit in units]


def format_summary(payload: dict) -> str:
    """What ``alpmbd train`` prints: iterations, the first and last iterations' means, the files."""
    out = Path(payload["out"])

    def fmt(d: dict) -> str:
        return ", ".join(f"{k}={'n/a' if v is None else f'{v:.3f}'}" for k, v in d.items())

    s = payload["summary"]
    return (
        f"trained {payload['iteration']} iterations into {out}\n  first 5 iterations: {fmt(s['first'])}\n"
        f"  last 5 iterations:  {fmt(s['last'])}\npolicy: {out / 'policy.npz'} (+ policy.json)\n"
        f"curve:  {out / 'curve.csv'}, {out / 'curve.png'}"
    )


def _resume_conflicts(args: argparse.Namespace, config: TrainConfig) -> None:
    """Refuse, in one sentence, a ``train --resume`` flag whose value differs from the run's config."""
    # (flag, its argparse attribute, the run's value)
    table = (
        ("--task", "task", config.task),
        ("--scheduler", "scheduler", config.scheduler),
        ("--track", "track", config.track),
        ("--observation", "observation", config.observation),
        ("--train-tracks", "train_tracks", config.train_tracks),
        ("--w-T", "w_T", config.w_T),
        ("--sigma-init", "sigma_init", config.sigma_init),
        ("--sigma-range", "sigma_range", (config.sigma_low, config.sigma_high)),
        ("--temperature", "temperature", config.temperature),
        ("--envs", "envs", config.ppo.num_envs),
        ("--rollout", "rollout", config.ppo.num_steps),
        ("--seed", "seed", config.ppo.seed),
        ("--lr", "lr", config.ppo.learning_rate),
        ("--ent-coef", "ent_coef", config.ppo.ent_coef),
        ("--gamma", "gamma", config.ppo.gamma),
        ("--reward-scale", "reward_scale", config.ppo.reward_scale),
        ("--guard", "guard", config.guard),
        ("--guard-threshold", "guard_threshold", config.guard_threshold),
        ("--guard-T", "guard_T", config.guard_T),
        ("--guard-sigma-max", "guard_sigma_max", config.guard_sigma_max),
    )
    for flag, attr, run_value in table:
        value = getattr(args, attr)
        if value is not None and value != run_value:
            raise validation.InputError(
                f"{flag} {value} conflicts with the run in {args.resume}, which has {run_value}; "
                "a resumed run keeps its config (only --steps may raise its total)."
            )
    if args.out is not None and Path(args.out).resolve() != Path(args.resume).resolve():
        raise validation.InputError(
            f"--out {args.out} conflicts with --resume {args.resume}: a resumed run continues in its own folder."
        )


def _sigma_range(text: str) -> tuple[float, float]:
    """``--sigma-range LOW,HIGH`` as two floats (their order and sign are checked by the config)."""
    parts = text.split(",")
    try:
        low, high = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--sigma-range must be two numbers LOW,HIGH, got {text!r}.") from None
    return low, high


def _seed_list(text: str) -> tuple[int, ...]:
    """``--seeds 0,1,2`` as a tuple of ints (their range and repeats are checked by :func:`run_seeds`)."""
    try:
        return tuple(int(p) for p in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--seeds must be comma-separated integers, e.g. 0,1,2, got {text!r}."
        ) from None


def _print_runs(payloads: list[dict]) -> None:
    print("\n".join(format_summary(p) for p in payloads))


def _cmd(args: argparse.Namespace) -> int:
    executor = executor_lib.executor_from_args(args)
    if args.seeds is not None and args.seed is not None:
        raise validation.InputError(
            f"--seeds {','.join(map(str, args.seeds))} and --seed {args.seed} exclude each "
            "other: give the seeds of every run in --seeds."
        )
    if args.resume:
        parent = Path(args.resume)
        found = seed_runs(parent) if not (parent / "config.json").exists() else {}
        if found:  # a train --seeds folder: resume every seed
            if args.seeds is not None and tuple(args.seeds) != tuple(found):
                raise validation.InputError(
                    f"--seeds {','.join(map(str, args.seeds))} conflicts with the runs in {parent}, which are "
                    f"seeds {','.join(map(str, found))}."
                )
            config = TrainConfig.from_dict(checkpoint.load_json(next(iter(found.values())) / "config.json"))
            _resume_conflicts(args, config)
            if args.steps is not None:
                config = with_total_steps(config, args.steps)
            _print_runs(run_seeds(config, parent, tuple(found), not args.quiet, executor, args.steps))
            return 0
        if args.seeds is not None:
            raise validation.InputError(f"--seeds needs a train --seeds folder to resume; {parent} is one run.")
        _resume_conflicts(args, TrainConfig.from_dict(checkpoint.load_json(parent / "config.json")))
        payload = run(TrainConfig(), parent, progress=not args.quiet, resume=True, extend_steps=args.steps)
        print(format_summary(payload))
        return 0
    given = (
        ("num_envs", args.envs),
        ("num_steps", args.rollout),
        ("seed", args.seed),
        ("learning_rate", args.lr),
        ("ent_coef", args.ent_coef),
        ("gamma", args.gamma),
        ("reward_scale", args.reward_scale),
    )
    ppo_fields = {k: v for k, v in given if v is not None}
    base = TrainConfig()
    options = dict(registry.parse_option(o) for o in args.task_options or ())
    config = TrainConfig(
        task=args.task or base.task,
        task_options=tuple(options.items()),
        imports=tuple(args.imports or ()),
        scheduler=args.scheduler or base.scheduler,
        track=args.track or base.track,
        observation=args.observation or base.observation,
        train_tracks=base.train_tracks if args.train_tracks is None else args.train_tracks,
        w_T=base.w_T if args.w_T is None else args.w_T,
        sigma_init=base.sigma_init if args.sigma_init is None else args.sigma_init,
        sigma_low=base.sigma_low if args.sigma_range is None else args.sigma_range[0],
        sigma_high=base.sigma_high if args.sigma_range is None else args.sigma_range[1],
        guard=bool(args.guard),
        guard_threshold=base.guard_threshold if args.guard_threshold is None else args.guard_threshold,
        guard_T=base.guard_T if args.guard_T is None else args.guard_T,
        guard_sigma_max=base.guard_sigma_max if args.guard_sigma_max is None else args.guard_sigma_max,
        temperature=base.temperature if args.temperature is None else args.temperature,
        ppo=dataclasses.replace(base.ppo, **ppo_fields),
    )
    if args.steps is not None:
        config = with_total_steps(config, args.steps)
    out = common.out_dir(args, f"train-{config.scheduler}")
    if args.seeds is not None:
        _print_runs(run_seeds(config, out, tuple(args.seeds), not args.quiet, executor))
    else:
        if executor.kind != "local":
            raise validation.InputError(
                "--executor ray runs the seeds of --seeds as units; one run (--seed) runs here."
            )
        print(format_summary(run(config, out, progress=not args.quiet)))
    return 0


def add_subcommand(subparsers) -> None:
    """Register ``alpmbd train`` (scheduler, track, steps, ``w_T``, PPO sizes, seed, ``--resume``, ``--out``)."""
    p = subparsers.add_parser(
        COMMAND,
        help="train the ALP/AVP scheduler with PPO on the vehicle task or any registered task",
        description="Train an ALP or AVP noise scheduler with PPO on a schedulable task (the vehicle by default); "
        "writes the policy, checkpoints, curve.csv, config.json and provenance.json to the run folder "
        "(--resume continues one).",
    )
    common.add_task_args(p, "[vehicle]", "repeatable; e.g. max_steps=30 for point-gate")
    p.add_argument("--scheduler", default=None, choices=space_kinds(), help="the scheduler's action space [alp]")
    p.add_argument(
        "--track",
        default=None,
        help="random (a new generated track per episode), s, oval, eight or FILE.json [random]",
    )
    p.add_argument(
        "--train-tracks", dest="train_tracks", type=int, default=None, help="generated tracks in the bank [2048]"
    )
    p.add_argument("--observation", default=None, choices=vehicle.OBSERVATIONS, help="what the policy reads [paper]")
    steps_help = "total environment steps (sets the iterations; with --resume, raises them)"
    p.add_argument("--steps", type=int, default=None, help=steps_help)
    p.add_argument("--w-T", dest="w_T", type=float, default=None, help="compute-penalty weight >= 0 [0.02]")
    p.add_argument(
        "--sigma-init",
        dest="sigma_init",
        type=float,
        default=None,
        help="ALP's initial sigma_max, inside (0.05, 3.0) [1.8, the paper's fixed LP-MBD value]",
    )
    p.add_argument(
        "--sigma-range",
        dest="sigma_range",
        type=_sigma_range,
        default=None,
        metavar="LOW,HIGH",
        help="the sigma_max ALP may apply, 0 < LOW < HIGH [0.05,3.0]; a floor keeps it off colliding values",
    )
    p.add_argument(
        "--temperature",
        type=float,
        default=None,
        help=f"the sampler's softmax weighting temperature > 0 [{vehicle.TEMPERATURE}]",
    )
    p.add_argument("--envs", type=int, default=None, help="parallel environments >= 1 [8]")
    p.add_argument("--rollout", type=int, default=None, help="steps per environment per iteration >= 1 [64]")
    p.add_argument("--seed", type=int, default=None, help="seed [0]")
    p.add_argument(
        "--seeds",
        type=_seed_list,
        default=None,
        metavar="K,...",
        help="one run per seed, into --out/seed<K> (each a unit of --executor; rerun or --resume --out to resume)",
    )
    p.add_argument("--lr", type=float, default=None, help="Adam learning rate > 0 [3e-3]")
    p.add_argument("--ent-coef", dest="ent_coef", type=float, default=None, help="entropy bonus weight >= 0 [0.003]")
    p.add_argument("--gamma", type=float, default=None, help="discount in (0, 1] [0.9]")
    p.add_argument(
        "--reward-scale",
        dest="reward_scale",
        type=float,
        default=None,
        help="rewards times this before GAE, > 0: the critic's scale (the actor's advantages are normalized) [1.0]",
    )
    p.add_argument(
        "--guard",
        action="store_const",
        const=True,
        default=None,
        help="train with evaluate's guard after every solve (a fallback LP-MBD solve when the plan's planning "
        "reward is below --guard-threshold; its levels count in the compute penalty) [off]",
    )
    base = TrainConfig()
    p.add_argument(
        "--guard-threshold",
        type=float,
        default=None,
        help=f"the guard's planning-reward threshold [{base.guard_threshold}]",
    )
    p.add_argument(
        "--guard-T", dest="guard_T", type=int, default=None, help=f"the guard's fallback T >= 2 [{base.guard_T}]"
    )
    p.add_argument(
        "--guard-sigma-max",
        dest="guard_sigma_max",
        type=float,
        default=None,
        help=f"the guard's fallback sigma_max > 0 [{base.guard_sigma_max}]",
    )
    p.add_argument("--resume", default=None, metavar="DIR", help="continue an interrupted run in DIR")
    executor_lib.add_executor_args(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", default=None, metavar="DIR", help="run folder [runs/train-<scheduler>-<time>]")
    p.set_defaults(func=_cmd)

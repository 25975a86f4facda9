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
import csv
import dataclasses
import io as _stdlib_io
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from alpmbd import io, mpc, provenance, sampler, validation
from alpmbd.adaptive import checkpoint, policy_io, ppo
from alpmbd.adaptive.env import SchedulerEnv
from alpmbd.adaptive.policy import PolicyConfig, SchedulerPolicy
from alpmbd.adaptive.spaces import SPACE_LABELS, Space, make_space, space_kinds
from alpmbd.experiments import common
from alpmbd.tasks import registry, track_io, vehicle

METRIC_COLUMNS = tuple("collisions" if f == "task_metrics_sum" else f for f in ppo.IterationMetrics._fields)
"""Curve columns of :class:`~alpmbd.adaptive.ppo.IterationMetrics`; the task's metrics enter as the
vehicle's collision count (``task_metrics_sum.collision``)."""
CURVE_FIELDS = ("iteration", "env_steps", "wall_s") + METRIC_COLUMNS
RANDOM_TRACKS = registry.RANDOM_TRACKS
"""The ``track`` value that trains on the distribution of generated tracks."""
VEHICLE_FIELDS = tuple(f.name for f in dataclasses.fields(registry.VehicleOptions))
"""The vehicle's options, kept as fields of :class:`TrainConfig` (``--track``, ``--observation``, ...)."""


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """One scheduler-training run.

    Attributes:
      task: a registered schedulable task (:func:`alpmbd.tasks.registry.task_names`), ``vehicle`` by default;
        the fields from ``track`` to ``start_speed_min`` are the vehicle's options (left at their
        defaults for another task), ``task_options`` those of another task.
      task_options: ``(KEY, value)`` pairs of a non-vehicle task's options (text values are converted
        by the option's type).
      imports: modules or ``.py`` files imported before the task is looked up (where outside tasks
        register themselves; a resumed run imports them again).
      scheduler: a registered scheduler space (:func:`alpmbd.adaptive.spaces.space_kinds`):
        ``alp`` (learns ``T, sigma_max``) or ``avp`` (learns ``T, beta0, beta1``).
      track: ``random`` (default): every episode drives a track drawn from a bank of
        ``train_tracks`` generated training tracks (:func:`alpmbd.tasks.track_gen.training_bank`,
        seeds disjoint from every evaluation set); or one fixed track, a registered name
        (``s``, ``oval``, ``eight``) or a ``.json`` track file.
      train_tracks: size of the bank of generated tracks (with ``track = random``), >= 1.
      sigma_param: ALP's ``sigma_max`` parameterization, ``squash`` (a bijection onto its range,
        no clipping) or ``clip`` (the clipped Gaussian of runs made before it existed).
      sigma_init: ALP's initial ``sigma_max`` (the centre of the policy's first distribution
        over it), strictly inside the space's range ``(0.05, 3.0)`` with ``squash``; the
        default 1.8 is the paper's fixed LP-MBD value. Ignored by ``avp``.
      observation: what the scheduler sees, ``paper`` (the paper's 5 inputs) or ``preview``
        (:meth:`alpmbd.tasks.vehicle.VehicleTask.observation`).
      w_T: compute-penalty weight of ``r - w_T T / T_max``, >= 0.
      T_min, T_max: range of ``T``.
      start_lateral: training starts shifted sideways by up to this many metres.
      start_heading: and rotated by up to this many radians.
      start_span: episodes start anywhere in the first ``start_span`` fraction of the track.
      start_speed_min: at a speed between ``start_speed_min * v_ref`` and ``v_ref``
        (the four make the task's :class:`~alpmbd.tasks.vehicle.StartDistribution`).
      num_samples: ``N`` of every MPC solve.
      horizon: ``H`` of every MPC solve.
      temperature: the sampler's weighting temperature.
      hidden: hidden widths of the actor and critic MLPs.
      checkpoint_every: iterations between checkpoints, >= 1.
      ppo: the PPO hyperparameters (``ppo.seed`` is the run's seed).
    """

    task: str = registry.VEHICLE
    task_options: tuple[tuple[str, Any], ...] = ()
    imports: tuple[str, ...] = ()
    scheduler: str = "alp"
    track: str = "random"
    train_tracks: int = 2048
    observation: str = "paper"
    sigma_param: str = "squash"
    sigma_init: float = 1.8
    w_T: float = 0.02
    T_min: int = 2
    T_max: int = 30
    start_lateral: float = 0.3
    start_heading: float = 0.1
    start_span: float = 0.7
    start_speed_min: float = 0.2
    num_samples: int = 100
    horizon: int = 50
    temperature: float = vehicle.TEMPERATURE
    hidden: tuple[int, ...] = (64, 64)
    checkpoint_every: int = 5
    ppo: ppo.PPOConfig = ppo.PPOConfig()

    def __post_init__(self) -> None:
        object.__setattr__(self, "task_options", tuple((str(k), v) for k, v in dict(self.task_options).items()))
        object.__setattr__(self, "imports", tuple(str(m) for m in self.imports))
        for target in self.imports:
            registry.import_plugin(target)
        registry.get_task(self.task)
        if self.task == registry.VEHICLE:
            if self.task_options:
                raise validation.InputError(
                    "the vehicle's options are --track, --train-tracks, --observation (fields of the config), "
                    f"not --task-option; got {[k for k, _ in self.task_options]}."
                )
        else:
            base = registry.VehicleOptions()
            for name in VEHICLE_FIELDS:
                if getattr(self, name) != getattr(base, name):
                    raise validation.InputError(
                        f"{name} is an option of the vehicle task, not of task {self.task!r} "
                        f"(its options: {', '.join(registry.option_names(self.task)) or 'none'})."
                    )
            typed = registry.task_options(self.task, dict(self.task_options))  # text values by the option's type
            object.__setattr__(self, "task_options", tuple((k, getattr(typed, k)) for k, _ in self.task_options))
        validation.check_choice("scheduler", self.scheduler, space_kinds())
        if self.track != RANDOM_TRACKS:
            track_io.resolve_track(self.track)  # one sentence for an unknown name or a malformed file
        validation.check_int_at_least("train_tracks", self.train_tracks, 1)
        validation.check_choice("observation", self.observation, vehicle.OBSERVATIONS)
        validation.check_int_at_least("num_samples", self.num_samples, 1)
        validation.check_positive("temperature", self.temperature)
        validation.check_int_at_least("checkpoint_every", self.checkpoint_every, 1)
        if not self.w_T >= 0:
            raise validation.InputError(f"w_T must be >= 0, got {self.w_T}.")
        self.space()  # range checks of T_min/T_max
        self.start_distribution()
        PolicyConfig(hidden=tuple(self.hidden), obs_scale=vehicle.PAPER_SCALE)  # checks the widths

    def space(self) -> Space:
        """The action space this run learns over."""
        extra = {"sigma_param": self.sigma_param, "sigma_init": self.sigma_init} if self.scheduler == "alp" else {}
        return make_space(self.scheduler, T_min=self.T_min, T_max=self.T_max, **extra)

    def start_distribution(self) -> vehicle.StartDistribution:
        """Where training episodes start."""
        return vehicle.StartDistribution(
            lateral=self.start_lateral, heading=self.start_heading, span=self.start_span, speed_min=self.start_speed_min
        )

    def make_task(self):
        """The training task: the vehicle on :attr:`track` (or the bank) starting from :meth:`start_distribution`,
        or the registered :attr:`task` with :attr:`task_options`."""
        if self.task == registry.VEHICLE:
            return registry.make_task(registry.VEHICLE, {name: getattr(self, name) for name in VEHICLE_FIELDS})
        return registry.make_task(self.task, dict(self.task_options))

    def policy_config(self) -> PolicyConfig:
        """The networks' config (the task's observation scale and critic features)."""
        return PolicyConfig.for_task(self.make_task(), hidden=tuple(self.hidden))

    def build(self) -> tuple[SchedulerEnv, SchedulerPolicy]:
        """The training environment and the policy."""
        mpc_config = mpc.MPCConfig(
            horizon=self.horizon,
            sampler=sampler.SamplerConfig(num_samples=self.num_samples, temperature=self.temperature),
        )
        env = SchedulerEnv(self.make_task(), mpc_config, self.space(), self.w_T)
        return env, SchedulerPolicy(self.space(), self.policy_config())

    def to_dict(self) -> dict:
        """JSON-ready dict (``task_options`` as a dict)."""
        out = dataclasses.asdict(self)
        out["task_options"] = dict(self.task_options)
        return out

    def task_record(self) -> dict:
        """What a policy records of its task: ``{"task", "task_options", "imports"}``."""
        options = {n: getattr(self, n) for n in VEHICLE_FIELDS} if self.task == registry.VEHICLE else {}
        return {"task": self.task, "task_options": options or dict(self.task_options), "imports": list(self.imports)}

    @classmethod
    def from_dict(cls, payload: dict) -> TrainConfig:
        """Inverse of :meth:`to_dict` (unknown keys are an error)."""
        payload = dict(payload)
        payload.setdefault("sigma_param", "clip")  # configs written before the squash existed clipped
        try:
            ppo_cfg = ppo.PPOConfig(**payload.pop("ppo", {}))
            if "hidden" in payload:
                payload["hidden"] = tuple(payload["hidden"])
            payload["task_options"] = tuple(dict(payload.get("task_options", {})).items())
            payload["imports"] = tuple(payload.get("imports", ()))
            return cls(ppo=ppo_cfg, **payload)
        except TypeError as err:
            raise validation.InputError(f"config.json is not a training config of this version ({err}).") from None


def with_total_steps(config: TrainConfig, steps: int) -> TrainConfig:
    """The config with ``iterations`` = enough iterations for ``steps`` environment steps."""
    validation.check_int_at_least("--steps", steps, 1)
    iterations = math.ceil(steps / config.ppo.steps_per_iteration)
    return dataclasses.replace(config, ppo=dataclasses.replace(config.ppo, iterations=iterations))


def _curve_row(iteration: int, env_steps: int, wall_s: float, metrics: ppo.IterationMetrics) -> dict:
    """One curve row; ``collisions`` is the task's ``collision`` metric summed (empty for a task without one)."""
    row = {"iteration": iteration, "env_steps": env_steps, "wall_s": round(wall_s, 3)}
    values = metrics._replace(task_metrics_sum=getattr(metrics.task_metrics_sum, "collision", float("nan")))
    for name, value in zip(METRIC_COLUMNS, values, strict=True):
        v = float(value)
        row[name] = None if not math.isfinite(v) else v
    return row


INTEGER_COLUMNS = ("iteration", "env_steps")


def _cell(name: str, value: Any) -> str:
    """One number format throughout: integers for the counters, ``repr`` of the float otherwise, empty for None."""
    if value is None:
        return ""
    return str(int(value)) if name in INTEGER_COLUMNS else repr(float(value))


def _write_curve(path: Path, rows: list[dict]) -> None:
    """``curve.csv``; rows read back by :func:`read_curve` are written byte for byte as they were."""
    buf = _stdlib_io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CURVE_FIELDS)
    writer.writerows([[_cell(name, row[name]) for name in CURVE_FIELDS] for row in rows])
    io.write_text(path, buf.getvalue())


def read_curve(path: Path) -> list[dict]:
    """Rows of a ``curve.csv`` (numbers as floats, empty cells as ``None``)."""
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return [{k: (float(v) if v not in ("", None) else None) for k, v in r.items()} for r in rows]


def plot_curve(rows: list[dict], path: Path, title: str) -> None:
    """Learning curve: episode task/augmented return, mean T and sigma_max per iteration."""
    plt = common.pyplot()
    it = np.array([r["iteration"] for r in rows])
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.3))
    for key, label in (("episode_task_return", "task return"), ("episode_return", "augmented return")):
        vals = np.array([np.nan if r[key] is None else r[key] for r in rows])
        ok = np.isfinite(vals)
        axes[0].plot(it[ok], vals[ok], ".-", label=label)
    axes[0].set_ylabel("episode return")
    axes[0].legend(fontsize=8)
    axes[1].plot(it, [r["reward"] for r in rows], label="augmented")
    axes[1].plot(it, [r["task_reward"] for r in rows], label="task")
    axes[1].set_ylabel("mean reward per step")
    axes[1].legend(fontsize=8)
    axes[2].plot(it, [r["T"] for r in rows], color="tab:purple", label="mean T")
    axes[2].set_ylabel("mean T")
    twin = axes[2].twinx()
    twin.plot(it, [r["sigma_max"] for r in rows], color="tab:orange", label="mean sigma_max")
    twin.set_ylabel("mean top std")
    for ax in axes:
        ax.set_xlabel("iteration")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    common.save_figure(fig, path)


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
        ("--temperature", "temperature", config.temperature),
        ("--envs", "envs", config.ppo.num_envs),
        ("--rollout", "rollout", config.ppo.num_steps),
        ("--seed", "seed", config.ppo.seed),
        ("--lr", "lr", config.ppo.learning_rate),
        ("--ent-coef", "ent_coef", config.ppo.ent_coef),
        ("--gamma", "gamma", config.ppo.gamma),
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


def _cmd(args: argparse.Namespace) -> int:
    for target in args.imports or ():
        registry.import_plugin(target)
    if args.resume:
        _resume_conflicts(args, TrainConfig.from_dict(checkpoint.load_json(Path(args.resume) / "config.json")))
        payload = run(TrainConfig(), Path(args.resume), progress=not args.quiet, resume=True, extend_steps=args.steps)
    else:
        given = (
            ("num_envs", args.envs),
            ("num_steps", args.rollout),
            ("seed", args.seed),
            ("learning_rate", args.lr),
            ("ent_coef", args.ent_coef),
            ("gamma", args.gamma),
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
            temperature=base.temperature if args.temperature is None else args.temperature,
            ppo=dataclasses.replace(base.ppo, **ppo_fields),
        )
        if args.steps is not None:
            config = with_total_steps(config, args.steps)
        payload = run(config, common.out_dir(args, f"train-{config.scheduler}"), progress=not args.quiet)
    print(format_summary(payload))
    return 0


def add_subcommand(subparsers) -> None:
    """Register ``alpmbd train`` (scheduler, track, steps, ``w_T``, PPO sizes, seed, ``--resume``, ``--out``)."""
    p = subparsers.add_parser(
        "train",
        help="train the ALP/AVP scheduler with PPO on the vehicle task or any registered task",
        description="Train an ALP or AVP noise scheduler with PPO on a schedulable task (the vehicle by default); "
        "writes the policy, checkpoints, curve.csv, config.json and provenance.json to the run folder "
        "(--resume continues one).",
    )
    p.add_argument(
        "--task",
        default=None,
        help=f"a registered schedulable task ({', '.join(registry.task_names())}, or one --import registers) [vehicle]",
    )
    p.add_argument(
        "--task-option",
        dest="task_options",
        action="append",
        default=None,
        metavar="KEY=VALUE",
        help="an option of a non-vehicle --task (repeatable; e.g. max_steps=30 for point-gate)",
    )
    p.add_argument(
        "--import",
        dest="imports",
        action="append",
        default=None,
        metavar="MODULE_OR_FILE",
        help="import a module or .py file first, where outside tasks call register_task (repeatable)",
    )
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
        "--temperature",
        type=float,
        default=None,
        help=f"the sampler's softmax weighting temperature > 0 [{vehicle.TEMPERATURE}]",
    )
    p.add_argument("--envs", type=int, default=None, help="parallel environments >= 1 [8]")
    p.add_argument("--rollout", type=int, default=None, help="steps per environment per iteration >= 1 [64]")
    p.add_argument("--seed", type=int, default=None, help="seed [0]")
    p.add_argument("--lr", type=float, default=None, help="Adam learning rate > 0 [3e-3]")
    p.add_argument("--ent-coef", dest="ent_coef", type=float, default=None, help="entropy bonus weight >= 0 [0.003]")
    p.add_argument("--gamma", type=float, default=None, help="discount in (0, 1] [0.9]")
    p.add_argument("--resume", default=None, metavar="DIR", help="continue an interrupted run in DIR")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", default=None, metavar="DIR", help="run folder [runs/train-<scheduler>-<time>]")
    p.set_defaults(func=_cmd)

"""The fixed-schedule grid on a track set (``val`` by default) and its reward / compute Pareto front (``alpmbd sweep``).

Every grid point is one fixed schedule evaluated by
:func:`alpmbd.experiments.evaluate.evaluate_episodes` on the same episodes (same tracks,
seeds and keys): LP-MBD at every ``sigma_max`` of :data:`LP_SIGMAS` and ``T`` of
:data:`LP_TS`, VP-MBD (default betas) at every ``T`` of :data:`VP_TS`, MPPI and CEM at
``T = 17`` (``--quick``: the tiny :data:`QUICK_GRID`, for tests). ``--policies`` adds ALP
points: ``alpmbd evaluate`` output folders (read, they must be on the same episodes) or
policy folders (evaluated here). ``--task NAME`` (with ``--task-option``, ``--import``) runs the
same grid on a registered non-vehicle task instead, every point on the same ``--episodes``
random starts and keys (:mod:`alpmbd.evaluation.task_evaluation`, as ``alpmbd evaluate --task``);
there no latency is measured, so its points are on the ``T`` front only.

Each point's result goes to the book ``points.jsonl`` (:mod:`alpmbd.records`, one record
per point) as soon as it is done; running again with the same ``--out`` skips the points
already there (resume; a folder written before the book, with ``points/<name>.json``,
resumes too), and a different setting than the folder's ``config.json`` is an error
(``--policies`` may change between runs). A ``--policies`` entry may be a packed evaluate
folder, ``BOOK.jsonl#NAME``.
Writes ``sweep.json`` (every point's summary), ``pareto.png`` (mean episode reward with
its 95% interval against mean ``T`` per step and against the measured ms per step; hollow
markers: no collision, else filled by the collision rate) and ``pareto.md`` (every point
sorted by mean ``T``, then both Pareto fronts, then the target check of
:mod:`alpmbd.evaluation.sweep_target`: each ALP point against every fixed schedule with
as much compute, paired by episode; also in ``sweep.json["target"]``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path
from typing import Any

from alpmbd import io, provenance, validation
from alpmbd.evaluation import pareto_plot, sweep_target, task_evaluation, track_sets
from alpmbd.evaluation.sweep_report import _params_text, pareto_front, to_markdown  # noqa: F401
from alpmbd.experiments import command, common, evaluate, sweep_points
from alpmbd.experiments import executor as executor_lib
from alpmbd.experiments.config_args import config_kwargs, option
from alpmbd.experiments.sweep_points import POINTS_BOOK, point_row  # noqa: F401  (re-exported)
from alpmbd.tasks import registry, vehicle

LP_SIGMAS: tuple[float, ...] = (0.1, 0.2, 0.3, 0.5, 0.8, 1.2, 1.8)
"""LP-MBD's ``sigma_max`` values of the grid."""
LP_TS: tuple[int, ...] = (5, 9, 17, 25)
"""LP-MBD's ``T`` values of the grid."""
VP_TS: tuple[int, ...] = (5, 9, 17, 25, 50)
"""VP-MBD's ``T`` values of the grid (default betas)."""
BASELINE_T = 17
"""``T`` of the MPPI and CEM points."""


@dataclasses.dataclass(frozen=True)
class Grid:
    """A sweep grid: LP ``sigma_max x T``, VP ``T``, and the ``baselines`` (MPPI and CEM) at ``baseline_T``."""

    lp_sigmas: tuple[float, ...] = LP_SIGMAS
    lp_Ts: tuple[int, ...] = LP_TS
    vp_Ts: tuple[int, ...] = VP_TS
    baseline_T: int = BASELINE_T
    baselines: tuple[str, ...] = ("mppi", "cem")


FULL_GRID = Grid()
QUICK_GRID = Grid(lp_sigmas=(0.5, 1.8), lp_Ts=(3, 5), vp_Ts=(3, 5), baseline_T=3)
"""``--quick``: 8 points, for tests."""


@dataclasses.dataclass(frozen=True)
class GridPoint:
    """One fixed schedule of the grid.

    Attributes:
      name: file name stem, e.g. ``lp-sigma1.8-T17``.
      method: registered method.
      T: noise levels.
      params: the method's own parameters (``sigma_max`` for LP; the rest at their defaults).
    """

    name: str
    method: str
    T: int
    params: tuple[tuple[str, float], ...] = ()


def grid_points(grid: Grid) -> tuple[GridPoint, ...]:
    """Every point of ``grid``: LP by ``sigma_max`` then ``T``, VP by ``T``, then MPPI and CEM."""
    points = [
        GridPoint(f"lp-sigma{s:g}-T{T}", "lp", T, (("sigma_max", float(s)),))
        for s in grid.lp_sigmas
        for T in grid.lp_Ts
    ]
    points += [GridPoint(f"vp-T{T}", "vp", T) for T in grid.vp_Ts]
    points += [GridPoint(f"{m}-T{grid.baseline_T}", m, grid.baseline_T) for m in grid.baselines]
    return tuple(points)


COMPARED = (
    "tracks",
    "seeds",
    "seed",
    "quick",
    "num_samples",
    "horizon",
    "temperature",
    "batch",
    "latency_calls",
    "task",
    "task_options",
    "episodes",
)
"""Settings a resumed folder must share with the run (every one but ``policies``, ``retime`` and ``imports``)."""
ADDED = {"task": registry.VEHICLE, "task_options": [], "episodes": 32}
"""Settings a sweep's ``config.json`` holds since ``--task``: a folder written before holds the vehicle's."""

EPISODE_SETTINGS = evaluate.EPISODE_SETTINGS
"""Settings an ``alpmbd evaluate`` folder given to ``--policies`` must share with the sweep."""


@dataclasses.dataclass(frozen=True)
class SweepConfig:
    """The sweep (the fields declared with :func:`~alpmbd.experiments.config_args.option` are ``alpmbd sweep``'s
    options of the same name).

    Attributes:
      tracks: track groups, as ``alpmbd evaluate --tracks`` (default the 50 validation tracks).
      seeds: episodes per track, >= 1.
      seed: base seed, >= 0.
      policies: ``alpmbd evaluate`` output folders or policy folders, placed as ALP points.
      quick: the tiny :data:`QUICK_GRID` instead of :data:`FULL_GRID`.
      num_samples, horizon, temperature: the sampler of every point (``N``, ``H``, ``lambda``).
      batch: episodes per compiled batch, >= 1.
      latency_calls: timed controller calls per ``T``, >= 20.
      retime: re-measure the latency of every finished grid point (and nothing else) before
        writing the outputs: run it with nothing else on the machine, after a sweep that
        shared it (its per-point timings are then not measurements).
      task: a registered schedulable task (:mod:`alpmbd.tasks.registry`): ``vehicle`` (default) runs on
        ``tracks``; another task on ``episodes`` starts of its own ``random_start``, as ``alpmbd evaluate
        --task`` (:mod:`alpmbd.evaluation.task_evaluation`), where ``tracks``, ``seeds`` and ``retime`` do
        not apply, ``policies`` are policy folders trained on that task, and no latency is measured (its
        points are on the ``T`` front only).
      task_options: ``(KEY, value)`` options of a non-vehicle task.
      imports: modules or ``.py`` files imported first (where outside tasks register themselves).
      episodes: a non-vehicle task's episodes, >= 1.
    """

    tracks: str = option(evaluate.VALIDATION_GROUP, "track groups as for evaluate")
    seeds: int = option(1, "episodes per track, >= 1")
    seed: int = option(0, "base seed, >= 0")
    policies: tuple[str, ...] = ()
    quick: bool = option(False, "a tiny grid (8 points), for tests")
    num_samples: int = 100
    horizon: int = 50
    temperature: float = vehicle.TEMPERATURE
    batch: int = evaluate.DEFAULT_BATCH
    latency_calls: int = evaluate.MIN_LATENCY_CALLS
    retime: bool = option(
        False, "re-measure the latency of every finished grid point (run it with nothing else on the machine)"
    )
    task: str = registry.VEHICLE
    task_options: tuple[tuple[str, Any], ...] = ()
    imports: tuple[str, ...] = ()
    episodes: int = option(32, "a non-vehicle task's episodes per point >= 1")

    def __post_init__(self) -> None:
        object.__setattr__(self, "policies", tuple(str(p) for p in self.policies))
        object.__setattr__(self, "task_options", tuple((str(k), v) for k, v in dict(self.task_options).items()))
        object.__setattr__(self, "imports", tuple(str(m) for m in self.imports))
        for target in self.imports:
            registry.import_plugin(target)
        registry.get_task(self.task)
        validation.check_int_at_least("episodes", self.episodes, 1)
        if self.task != registry.VEHICLE:
            vehicle_only = {
                "--tracks": self.tracks != evaluate.VALIDATION_GROUP,
                "--seeds": self.seeds != 1,
                "--retime": self.retime,
            }
            used = [flag for flag, on in vehicle_only.items() if on]
            if used:
                raise validation.InputError(f"{used[0]} applies to the vehicle task, not to task {self.task!r}.")
            registry.task_options(self.task, dict(self.task_options))  # checks the options
        elif self.task_options:
            raise validation.InputError(
                f"--task-option applies to a non-vehicle --task; the vehicle runs on --tracks, got "
                f"{[k for k, _ in self.task_options]}."
            )
        evaluate.parse_tracks(self.tracks)
        validation.check_int_at_least("seeds", self.seeds, 1)
        validation.check_int_at_least("seed", self.seed, 0)
        validation.check_int_at_least("samples (N)", self.num_samples, 1)
        validation.check_int_at_least("H (horizon)", self.horizon, 1)
        validation.check_positive("temperature", self.temperature)
        validation.check_int_at_least("batch", self.batch, 1)
        validation.check_int_at_least("latency_calls", self.latency_calls, evaluate.MIN_LATENCY_CALLS)
        doubled = [p for i, p in enumerate(self.policies) if p in self.policies[:i]]
        if doubled:
            raise validation.InputError(f"--policies lists {doubled[0]!r} more than once; give each folder once.")

    @property
    def grid(self) -> Grid:
        """:data:`QUICK_GRID` or :data:`FULL_GRID`."""
        return QUICK_GRID if self.quick else FULL_GRID


COMMAND = "sweep"
"""The ``alpmbd`` subcommand this module registers."""
Config = SweepConfig


# -- checks before anything is written --------------------------------------------------------------
def _check_resume(config: SweepConfig, out: Path) -> None:
    """A folder run before must have the same settings (``policies`` aside)."""
    path = out / "config.json"
    if not path.exists():
        return
    try:
        old = io.read_json(path)
    except (OSError, ValueError):
        raise validation.InputError(f"{path} exists but is not readable JSON; use another --out.") from None
    new = json.loads(json.dumps(dataclasses.asdict(config)))  # as config.json holds it (tuples as lists)
    for key in COMPARED:
        if not isinstance(old, dict) or old.get(key, ADDED.get(key)) != new[key]:
            there = old.get(key, ADDED.get(key)) if isinstance(old, dict) else None
            raise validation.InputError(
                f"{out} holds a sweep with {key}={there!r}, this run has {key}={new[key]!r}; "
                "use the same settings to resume or another --out."
            )


# -- the sweep ------------------------------------------------------------------------------------------
def _point_evaluator(config: SweepConfig):
    """``(evaluate(name, scheduler, revision) -> payload, sealed notice)`` of the sweep's task."""
    if config.task == registry.VEHICLE:
        track_list, groups = evaluate.resolve_tracks(config.tracks)

        def evaluate_point(name, scheduler, revision):
            return sweep_points.evaluate_point(config, name, scheduler, track_list, groups, revision)

        return evaluate_point, track_sets.sealed_notice(groups), track_list
    task = task_evaluation.build_task(config.task, dict(config.task_options), None)

    def evaluate_task_point(name, scheduler, revision):
        return sweep_points.evaluate_task_point(config, task, name, scheduler, revision)

    return evaluate_task_point, task_evaluation.sealed_notice(task), None


def _grid_schedulers(config: SweepConfig) -> dict[str, Any]:
    """``{point name: fixed scheduler}`` of the grid, in its order."""
    return {
        p.name: evaluate.fixed_scheduler(p.method, p.T, dict(p.params), config.num_samples, config.temperature)
        for p in grid_points(config.grid)
    }


def _policy_entries(config: SweepConfig) -> list[dict]:
    """:func:`~alpmbd.experiments.sweep_points.policy_entry` of every ``--policies`` folder, in order."""
    return [sweep_points.policy_entry(config, p, i) for i, p in enumerate(config.policies)]


def point_unit(config: SweepConfig, name: str, revision: dict) -> dict:
    """One point as a unit of an executor (:mod:`alpmbd.experiments.executor`): the point's payload, built in
    this (worker) process from the config alone, as :func:`run` builds it (the policy folders are read only
    for a point that is not on the grid)."""
    evaluate_point, _, _ = _point_evaluator(config)
    schedulers = _grid_schedulers(config)
    if name not in schedulers:
        schedulers = {e["name"]: e["scheduler"] for e in _policy_entries(config) if e["kind"] == "policy"}
    return evaluate_point(name, schedulers[name], revision)


def run(
    config: SweepConfig, out: Path, progress: bool = True, executor: executor_lib.ExecutorConfig = executor_lib.LOCAL
) -> dict:
    """Evaluate every grid point not already in ``out``'s book of points and the ALP points; write the sweep's files.

    Everything (tracks, policy folders, a resumed folder's settings, the executor) is checked
    before anything is written. ``executor`` runs the points to evaluate here, one after another
    (the default), or each as a unit on a Ray cluster (:func:`point_unit`); either way each point
    is put into the book here as it finishes. Returns the ``sweep.json`` payload.
    """
    from tqdm import tqdm

    out = Path(out)
    executor_lib.check_available(executor)
    evaluate_point, sealed, track_list = _point_evaluator(config)
    _check_resume(config, out)
    entries = _policy_entries(config)
    points = grid_points(config.grid)
    schedulers = list(_grid_schedulers(config).values())
    common.write_config(out, dataclasses.asdict(config))
    revision = provenance.code_revision()  # the code this process loaded, read once

    todo = [(p.name, s) for p, s in zip(points, schedulers, strict=True)]
    todo += [(e["name"], e["scheduler"]) for e in entries if e["kind"] == "policy"]
    if config.retime:
        sweep_points.retime(config, out, points, schedulers, track_list, progress)
    done: dict[str, dict] = {}
    for name, _ in todo:
        payload = sweep_points.read_point(out, name)
        if payload is not None:
            done[name] = payload
    skipped = len(done)
    local = executor.kind == "local"
    units = [
        executor_lib.Unit(name, evaluate_point, (name, scheduler, revision))
        if local
        else executor_lib.Unit(name, point_unit, (config, name, revision))
        for name, scheduler in todo
        if name not in done
    ]
    with tqdm(total=len(todo), initial=skipped, desc="sweep", disable=not progress, unit="point") as bar:
        if not local and units and config.task == registry.VEHICLE:
            bar.write("sweep: points run side by side time their steps on a busy node; --retime re-measures them.")

        def write(unit: executor_lib.Unit, payload: dict) -> None:
            sweep_points.write_point(out, payload)
            done[unit.name] = payload
            bar.set_postfix_str(unit.name)
            bar.update(1)

        executor_lib.run_units(units, executor, write)

    rows = [point_row(done[p.name], "grid") for p in points]
    alp_payloads = []
    for e in entries:
        alp_payloads.append(done[e["name"]] if e["kind"] == "policy" else {**e["payload"], "name": e["name"]})
        rows.append(point_row(alp_payloads[-1], "alp"))
    target = sweep_target.target_check([done[p.name] for p in points], alp_payloads)
    payload = {
        "config": provenance.portable_paths(dataclasses.asdict(config)),
        "grid": dataclasses.asdict(config.grid),
        "points": rows,
        "pareto": {"T": pareto_front(rows, "mean_T"), "ms": pareto_front(rows, "mean_ms_per_step")},
        "resumed_points": skipped,
        "target": target,
        "sealed": sealed,
    }
    io.write_json(out / "sweep.json", payload)
    io.write_text(out / "pareto.md", to_markdown(payload) + "\n" + sweep_target.to_markdown(target))
    pareto_plot.plot_pareto(rows, out / "pareto.png", target)
    return payload


def format_summary(payload: dict) -> str:
    """The point count and the Pareto fronts."""
    by_name = {r["name"]: r for r in payload["points"]}

    def front(names: list[str], cost: str) -> str:
        return ", ".join(f"{n} ({by_name[n]['summary'][cost]:.2f})" for n in names) or "-"

    return "\n".join(
        [
            f"sweep: {len(payload['points'])} points ({payload['resumed_points']} resumed from earlier runs)",
            f"Pareto front over mean T: {front(payload['pareto']['T'], 'mean_T')}",
            f"Pareto front over ms/step: {front(payload['pareto']['ms'], 'mean_ms_per_step')}",
            *([f"note: {payload['sealed']}"] if payload.get("sealed") else []),
        ]
    )


def _config(args: argparse.Namespace) -> SweepConfig:
    """The config of the options, ``--policies``, the task's and the sampler's arguments."""
    policies = tuple(p.strip() for p in args.policies.split(",") if p.strip()) if args.policies else ()
    return SweepConfig(
        **config_kwargs(SweepConfig, args),
        policies=policies,
        num_samples=args.samples,
        horizon=args.horizon,
        temperature=args.temperature,
        batch=args.batch,
        task=args.task or registry.VEHICLE,
        task_options=tuple(registry.parse_option(o) for o in args.task_options or ()),
        imports=tuple(args.imports or ()),
    )


def _arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--policies", default=None, metavar="DIR,...", help="evaluate output or policy folders (ALP points)")
    common.add_task_args(
        p,
        "a non-vehicle task runs every point on --episodes starts of its own random_start [vehicle]",
        "repeatable",
    )
    evaluate.add_sampler_args(p)


def add_subcommand(subparsers) -> None:
    """Register ``alpmbd sweep`` (tracks, seeds, ``--policies``, ``--quick``, ``--task``, sizes, ``--quiet``,
    ``--out``) through :func:`alpmbd.experiments.command.add_command`."""
    command.add_command(
        subparsers,
        __name__,
        help="the LP/VP/MPPI/CEM schedule grid on a track set (val by default) and its Pareto front",
        description="Evaluate a grid of LP/VP/MPPI/CEM schedules (and any given ALP policies) on a track set "
        "(val by default) or on a registered task's random starts (--task); writes each grid point as it "
        "finishes, the Pareto front and config.json to --out (rerun to resume).",
        outputs=(("results", ("sweep.json", "pareto.md")), ("figure", ("pareto.png",))),
        arguments=_arguments,
        make_config=_config,
        executor=True,
    )

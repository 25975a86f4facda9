"""Paper Table I: open-loop Brax trajectory optimization with the registered sampler methods.

Every ``(task, method, seed)`` *cell* optimizes ``H`` actions from the seed's reset state
with the same budget ``(N, T, H)`` for every method, and is written to its own JSON file
(atomically: temporary file, then rename). A sweep skips the cells already on disk, so an
interrupted sweep resumes where it stopped and cells can run in separate processes
(``--tasks``/``--methods``/``--seeds`` into one ``--out``), or as the units of a Ray cluster
(``--executor ray``, :mod:`alpmbd.experiments.executor`: each cell solved by a worker, written
here as it finishes); a corrupt or stale cell file is run again. The table is then assembled from the cell files:

* ``table1.md`` / ``table1.json``: mean +- std (over seeds) of the per-step reward of the
  final action sequence, best method per row in bold, solve and compile seconds per cell,
  and the paper's own Table I in a separate block;
* ``render/<task>-<method>.gif``: the final trajectory (first seed) drawn by MuJoCo's offscreen
  renderer (EGL or OSMesa; views offline), and/or ``.html``, Brax's viewer (loads its script
  from a CDN): ``--render gif|html|both``; without an OpenGL backend the GIFs are skipped
  with one sentence (the sweep goes on);
* ``convergence.png``: best and mean sample reward per level, every method, first seed;
* ``config.json``: the budget, methods' parameters, tasks' backends and temperatures.

Layout of the output folder: ``cells/<task>/<method>-seed<k>.json``.

The rows are the tasks of :data:`alpmbd.tasks.brax_tasks.TASK_SPECS` (the paper's order),
the columns the methods of :data:`alpmbd.methods.METHOD_SPECS` (registry order: CEM, MPPI,
VP-MBD, LP-MBD, then any method registered later). The modules, one job each:

* :mod:`~alpmbd.experiments.table1.config`: budgets, :class:`Table1Config`, a column's method;
* :mod:`~alpmbd.experiments.table1.paper`: the paper's own numbers, labelled as the paper's;
* :mod:`~alpmbd.experiments.table1.cells`: cell paths, keys, reading and writing cell files;
* :mod:`~alpmbd.experiments.table1.runner`: the compiled :class:`Runner` that solves a cell;
* :mod:`~alpmbd.experiments.table1.report`: the table, ``table1.md`` and the terminal summary;
* :mod:`~alpmbd.experiments.table1.figures`: the convergence plot and the renders;
* :mod:`~alpmbd.experiments.table1.sweep`: :func:`run`, the sweep itself.

Importing this package does not import Brax (the CLI lists every subcommand at start-up).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from alpmbd import methods as methods_lib
from alpmbd import validation
from alpmbd.devices import host_device_flags, prepare_devices
from alpmbd.experiments import common, method_args
from alpmbd.experiments import executor as executor_lib
from alpmbd.experiments.table1.cells import RESULT_FORMAT, cell_key, cell_path, read_cell, scan_cells, write_cell
from alpmbd.experiments.table1.config import (
    BUDGETS,
    PAPER,
    PARAM_OVERRIDES,
    PROTOCOL_METHODS,
    PROTOCOLS,
    QUICK,
    REFERENCE_DEFAULT_TEMPERATURE,
    REFERENCE_TEMPERATURES,
    RENDER_FORMATS,
    SCALES,
    Budget,
    Table1Config,
    make_method,
)
from alpmbd.experiments.table1.figures import plot_convergence, render_cells
from alpmbd.experiments.table1.paper import PAPER_SOURCE, PAPER_TABLE
from alpmbd.experiments.table1.report import _fmt as _fmt  # the cell format, for the tests
from alpmbd.experiments.table1.report import assemble, format_markdown, format_summary
from alpmbd.experiments.table1.runner import Runner
from alpmbd.experiments.table1.sweep import run
from alpmbd.tasks import brax_tasks

COMMAND = "table1"
"""The ``alpmbd`` subcommand this module registers."""
Config = Table1Config
"""The experiment contract's name for :class:`Table1Config`."""

__all__ = [
    "BUDGETS",
    "PAPER",
    "PAPER_SOURCE",
    "PAPER_TABLE",
    "PARAM_OVERRIDES",
    "PROTOCOLS",
    "PROTOCOL_METHODS",
    "QUICK",
    "REFERENCE_TEMPERATURES",
    "RENDER_FORMATS",
    "RESULT_FORMAT",
    "SCALES",
    "Budget",
    "Config",
    "Runner",
    "Table1Config",
    "add_subcommand",
    "assemble",
    "cell_key",
    "cell_path",
    "format_markdown",
    "format_summary",
    "host_device_flags",
    "make_method",
    "parse_seeds",
    "parse_temperature",
    "plot_convergence",
    "prepare_devices",
    "read_cell",
    "render_cells",
    "run",
    "scan_cells",
    "write_cell",
]


def _split(value: str | None, name: str) -> tuple[str, ...] | None:
    if value is None:
        return None
    items = tuple(v.strip() for v in value.split(",") if v.strip())
    if not items:
        raise validation.InputError(f"--{name} must name at least one item, got {value!r}.")
    return items


def parse_seeds(value: str) -> tuple[int, int]:
    """``(first_seed, count)`` of ``--seeds``: ``K`` (seeds 0 .. K-1) or ``A:B`` (seeds A .. B-1, as a slice)."""
    text = str(value).strip()
    message = f"--seeds must be an integer K >= 1 or A:B with integers 0 <= A < B, got {value!r}."
    try:
        a, b = (int(v) for v in text.split(":")) if ":" in text else (0, int(text))
    except ValueError:
        raise validation.InputError(message) from None
    if ":" not in text:
        validation.check_int_at_least("--seeds", b, 1)
    elif a < 0 or b <= a:
        raise validation.InputError(message)
    return a, b - a


def parse_temperature(value: str | None) -> tuple[float | None, tuple[tuple[str, float], ...]]:
    """``(temperature, temperatures)`` of ``--temperature``: ``X`` (every task) or ``TASK=X,TASK=X`` (those tasks)."""
    if value is None:
        return None, ()
    text = str(value).strip()
    message = f"--temperature must be a number > 0 or TASK=X pairs separated by commas, got {value!r}."
    try:
        if "=" not in text:
            return float(text), ()
        pairs = [item.split("=") for item in text.split(",") if item.strip()]
        if not pairs or any(len(pair) != 2 for pair in pairs):
            raise ValueError
        return None, tuple((task.strip(), float(v)) for task, v in pairs)
    except ValueError:
        raise validation.InputError(message) from None


def _cmd(args: argparse.Namespace) -> int:
    if args.devices is not None:
        validation.check_int_at_least("--devices", args.devices, 1)
    if args.threads is not None:
        from alpmbd.tasks import mujoco_rollout

        mujoco_rollout.check_threads(args.threads)
    # the mujoco backend's C threads use the cores: one JAX device for the sampler, unless asked
    devices = 1 if args.devices is None and args.backend == "mujoco" else args.devices
    first_seed, seeds = parse_seeds(args.seeds)
    defaults = Table1Config()
    fields, params = method_args.split_params(method_args.given_params(args), PARAM_OVERRIDES)
    temperature, temperatures = parse_temperature(args.temperature)
    config = Table1Config(
        scale=args.scale,
        protocol=args.protocol,
        tasks=_split(args.tasks, "tasks") or defaults.tasks,
        methods=_split(args.methods, "methods"),
        seeds=seeds,
        first_seed=first_seed,
        devices=devices,
        backend=args.backend,
        threads=args.threads,
        temperature=temperature,
        temperatures=temperatures,
        num_samples=args.samples,
        T=args.T,
        horizon=args.horizon,
        render=not args.no_render,
        render_format=args.render,
        **fields,
        params=params,
        imports=tuple(args.imports or ()),
    )
    executor = executor_lib.executor_from_args(args)
    out = common.out_dir(args, COMMAND)  # an --out that is an existing file: one sentence, nothing done
    prepare_devices(devices)  # after the checks, so bad input leaves XLA_FLAGS alone
    records = None if args.records is None else Path(args.records)
    payload = run(
        config, out, progress=not args.quiet, records=records, report_only=args.report_only, executor=executor
    )
    print(format_summary(payload))
    if payload.get("cells_rerun_stale_format"):
        print(f"stale:   {len(payload['cells_rerun_stale_format'])} cells of another result format run again")
    print(f"table:   {out / 'table1.md'}\nresults: {out / 'table1.json'}\ncells:   {out / 'cells'}")
    if "convergence" in payload["files"]:
        print(f"figure:  {payload['files']['convergence']}")
    render = payload.get("render")
    if render is not None:
        if payload["files"].get("renders"):
            gl = f", OpenGL: {render['gl_backend']}" if render["gl_backend"] else ""
            print(f"renders: {out / 'render'} ({render['format']}{gl})")
        for note in render["notes"]:
            print(note)
    return 0


def add_subcommand(subparsers) -> None:
    """Register ``alpmbd table1`` (see the module docstring; ``--help`` lists the options).

    The task and method lists in the help come from the registries, as of this call.
    """
    b = {name: BUDGETS[name] for name in SCALES}
    scales = " or ".join(f"{name} (N={v.num_samples}, T={v.T}, H={v.horizon})" for name, v in b.items())
    temperatures = ", ".join(f"{s.name} {s.temperature}" for s in map(brax_tasks.get_task_spec, brax_tasks.TASKS))
    reference = ", ".join(f"{t} {v}" for t, v in REFERENCE_TEMPERATURES.items())
    p = subparsers.add_parser(
        COMMAND,
        help="the paper's Table I: open-loop Brax trajectory optimization",
        description="Run the paper's Table I: open-loop trajectory optimization of each method on each Brax task "
        "and seed; writes every cell as it finishes (rerun to resume), the table, figures and config.json to --out.",
    )
    p.add_argument("--scale", default="quick", choices=SCALES, help=f"{scales} [quick]")
    p.add_argument(
        "--protocol",
        default="ours",
        choices=PROTOCOLS,
        help="ours: this library's baselines (cem, mppi), the paper's VP std and the tasks' own temperatures; paper: "
        f"the MBD reference code's baselines and VP std ({','.join(PROTOCOL_METHODS['paper'])}) and its "
        f"temperatures ({reference}, else {REFERENCE_DEFAULT_TEMPERATURE}); recorded in every cell's key [ours]",
    )
    p.add_argument("--tasks", default=None, help=f"comma-separated: {','.join(brax_tasks.TASKS)} [all]")
    p.add_argument(
        "--methods",
        default=None,
        help=f"comma-separated: {','.join(methods_lib.method_names())} [the protocol's; ours: "
        f"{','.join(methods_lib.default_methods())}, every registered method but the MBD reference baselines]",
    )
    p.add_argument(
        "--seeds",
        default="5",
        help="K: seeds 0..K-1 per task and method; A:B: seeds A..B-1 only (one job of a sweep split into "
        "jobs that share --out; a final run over all seeds assembles the table) [5]",
    )
    p.add_argument(
        "--devices",
        type=int,
        default=None,
        help="devices to shard samples over; on a CPU, host devices (one per core by default) [all]",
    )
    p.add_argument(
        "--backend",
        default=None,
        choices=brax_tasks.BACKENDS,
        help="backend for every task (mujoco: MuJoCo's C engine on CPU threads, one JAX device) [each task's default]",
    )
    p.add_argument(
        "--threads",
        type=int,
        default=None,
        help="threads of the mujoco backend's rollout pool, 1 to the usable cores [all usable cores]",
    )
    p.add_argument(
        "--temperature",
        default=None,
        help="weighting temperature: X for every task, or TASK=X,TASK=X for those tasks [the protocol's; ours: "
        f"each task's own, {temperatures}]",
    )
    p.add_argument("--samples", type=int, default=None, help="override N, samples per level")
    p.add_argument("--T", type=int, default=None, help="override T, noise levels (T-1 iterations), >= 2")
    p.add_argument("--horizon", type=int, default=None, help="override H, actions per sequence")
    method_args.add_method_args(p)  # overrides of each selected method's parameter of that name
    p.add_argument(
        "--render",
        default="gif",
        choices=RENDER_FORMATS,
        help="format of the final trajectories' renders: gif (MuJoCo's offscreen renderer, EGL or OSMesa, views "
        "offline; MUJOCO_GL picks the backend), html (Brax's viewer, loads its script from a CDN) or both [gif]",
    )
    p.add_argument("--no-render", action="store_true", help="skip the renders and the convergence plot")
    p.add_argument(
        "--report-only",
        dest="report_only",
        action="store_true",
        help="run no cell: write the table of the cells already in --out and --records (missing ones shown as such)",
    )
    p.add_argument(
        "--records",
        default=None,
        help="folder of compact cell records (key, scores, timings; small enough to commit, e.g. under results/): "
        "written as cells finish, and cells found there are not run again [none]",
    )
    common.add_import_arg(p, "outside methods call register_method")
    executor_lib.add_executor_args(p)
    common.add_run_args(p, COMMAND)
    p.set_defaults(func=_cmd)

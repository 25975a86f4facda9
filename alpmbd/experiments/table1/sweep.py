"""One Table I sweep: check the budget, reuse or run every cell, write the table, figures and ``config.json``.

Everything is checked before anything is written: the configuration (when it is made),
every task's memory, and that ``out`` does not hold a sweep with another budget or other
method parameters (``config.json``). Each cell is written as soon as it is solved
(:mod:`alpmbd.experiments.table1.cells`), so an interrupted sweep resumes where it stopped.
"""

from __future__ import annotations

import dataclasses
import platform
import time
from pathlib import Path

from alpmbd import io, provenance, validation
from alpmbd.experiments import common
from alpmbd.experiments import executor as executor_lib
from alpmbd.experiments.table1 import cells as cells_lib
from alpmbd.experiments.table1.config import Table1Config
from alpmbd.experiments.table1.figures import plot_convergence, render_cells
from alpmbd.experiments.table1.paper import ordering_check, paper_record
from alpmbd.experiments.table1.report import (
    assemble,
    cell_machines,
    cells_seconds,
    code_revisions,
    format_markdown,
    method_labels,
    method_order,
    task_labels,
)
from alpmbd.experiments.table1.runner import Runner, run_cell_unit


def run(
    config: Table1Config,
    out: Path,
    progress: bool = True,
    runner: Runner | None = None,
    records: Path | None = None,
    report_only: bool = False,
    executor: executor_lib.ExecutorConfig = executor_lib.LOCAL,
) -> dict:
    """Run (or resume) the sweep into ``out`` and write the table; returns the ``table1.json`` payload.

    Args:
      config: the sweep.
      out: output folder (created); see :mod:`alpmbd.experiments.table1` for its layout.
      progress: show a progress bar (one step per cell).
      runner: compiled solvers to reuse (default: a new :class:`Runner` on ``config.devices``).
      records: a folder holding the book of compact cell records (``cells.jsonl``; a folder in
        the older per-cell layout of ``out`` is read too): each
        finished cell's compact record (key, scores, timings; no actions or history) is
        written there too, and a cell found there is not run again, so a sweep resumes on a
        fresh machine from committed records (:func:`~alpmbd.experiments.table1.cells.scan_cells`).
      report_only: run no cell: write the table of the cells already in ``out`` and
        ``records``; a cell not there is shown as missing (``n/a``, or ``k/K seeds``), never
        estimated. The payload's ``cells_missing`` lists them either way.
      executor: where the cells run (:mod:`alpmbd.experiments.executor`): in this process on
        ``runner`` (the default), or each cell a unit on a Ray cluster, solved by the worker's own
        runner (:func:`~alpmbd.experiments.table1.runner.run_cell_unit`). Either way every cell is
        written here as it finishes, through the same atomic writes.

    With ``config.render``, the payload's ``render`` holds the renders' ``format``, their
    OpenGL backend ``gl_backend`` (``egl``, ``osmesa``, ...; None when no GIF was asked for
    or none renders) and ``notes``, one sentence per render skipped (a render never stops
    the sweep; :func:`~alpmbd.experiments.table1.figures.render_cells`); nothing is printed.

    Raises:
      InputError: bad configuration, too few devices, a budget that does not fit in
        memory, or an ``out`` folder holding a sweep with a different budget.
    """
    from tqdm import tqdm

    from alpmbd.tasks import brax_tasks

    executor_lib.check_available(executor)
    out = Path(out)
    start = time.perf_counter()
    if runner is None:
        runner = Runner(brax_tasks.sample_mesh(config.devices), config.fast_compile, threads=config.threads)
    budget = config.budget
    tasks = {name: runner.task(name, config.backend) for name in config.tasks}
    for task in tasks.values():  # every task's memory before any work
        brax_tasks.check_memory(task, budget.num_samples, budget.horizon, budget.T - 1, runner.mesh)
    out.mkdir(parents=True, exist_ok=True)
    record = config_record(config, runner)
    check_same_sweep(out / "config.json", record)
    common.write_config(out, record)  # with "provenance", which check_same_sweep ignores

    cells, todo, unreadable, stale = cells_lib.scan_cells(config, tasks, out, records)
    total = len(config.tasks) * len(config.methods) * config.seeds
    with tqdm(total=total, initial=total - len(todo), desc="table1", unit="cell", disable=not progress) as bar:
        for path in unreadable:
            bar.write(f"table1: {path} is corrupt or from another budget; running that cell again.")
        if stale:
            bar.write(
                f"table1: {len(stale)} cell(s) in {out / 'cells'} have another result format than "
                f"{cells_lib.RESULT_FORMAT} (older code); running them again."
            )

        def write(unit: executor_lib.Unit, rec: dict) -> None:
            cells_lib.write_cell(out, rec)
            if records is not None:
                cells_lib.write_compact(records, rec)
            key = rec["key"]
            cells[(key["task"], key["method"], key["seed"])] = rec
            score = "non-finite" if rec["score"] is None else f"{rec['score']:.3f}"
            bar.set_postfix_str(f"{unit.name}: score {score}, {rec['solve_s']:.1f} s")
            bar.update(1)

        local = executor.kind == "local"
        units = [
            executor_lib.Unit(
                cells_lib.cell_name(task_name, m, s, config.protocol),
                runner.run_cell if local else run_cell_unit,
                (config, task_name, m, s),
            )
            for task_name, m, s in ([] if report_only else todo)
        ]
        executor_lib.run_units(units, executor, write)

    files = {
        "table_md": str(out / "table1.md"),
        "table_json": str(out / "table1.json"),
        "config": str(out / "config.json"),
    }
    renders: dict = {}
    if config.render:
        if plot_convergence(config, cells, config.first_seed, out / "convergence.png"):
            files["convergence"] = str(out / "convergence.png")
        renders = render_cells(config, runner, cells, config.first_seed, out)
        files["renders"] = renders.pop("files")
    rows = assemble(config, cells)
    missing = [list(cell) for cell in todo if cell not in cells]
    meta = {
        "devices": runner.num_devices,
        "platform": runner.platform,
        "machine": provenance.machine(),
        "cells_run": 0 if report_only else len(todo),
        "cells_reused": total - len(todo),
        "cells_missing": missing,
        "cells_wall_s": cells_seconds(cells),
        "cells_code_revisions": code_revisions(cells),
        "cells_machines": cell_machines(cells),
        "cells_rerun_unreadable": unreadable,
        "cells_rerun_stale_format": stale,
        "result_format": cells_lib.RESULT_FORMAT,
        "temperatures": {t: config.temperature_of(tasks[t]) for t in config.tasks},
        "executor": executor.describe(),
        "sweep_wall_s": time.perf_counter() - start,
    }
    payload = {
        "experiment": "table1",
        "protocol": config.protocol,
        "scale": config.scale,
        "budget": dataclasses.asdict(budget),
        "tasks": list(config.tasks),
        "methods": list(config.methods),
        "labels": {"tasks": task_labels(config.tasks), "methods": method_labels(config.methods)},
        "seeds": config.seeds,
        "seed_range": [config.first_seed, config.first_seed + config.seeds],
        "rows": rows,
        "paper": paper_record(),
        "ordering_against_paper": ordering_check(rows, method_order(config.methods)),
        "files": files,
    } | meta
    if config.render:
        payload["render"] = renders  # format, OpenGL backend, notes (render_cells)
    io.write_json(out / "table1.json", payload)
    io.write_text(out / "table1.md", format_markdown(config, rows, meta))
    return payload


def config_record(config: Table1Config, runner: Runner) -> dict:
    """``config.json``: the configuration, budget, each method's parameters, tasks, devices, versions."""
    import jax

    from alpmbd.tasks import brax_tasks

    tasks = {}
    for name in config.tasks:
        task = runner.task(name, config.backend)
        tasks[name] = {
            "backend": task.backend,
            "temperature": config.temperature_of(task),
            "nu": task.nu,
            "dt": task.dt,
        }
    return {
        "experiment": "table1",
        "config": dataclasses.asdict(config),
        "budget": dataclasses.asdict(config.budget) | {"env_steps_per_cell": config.budget.env_steps},
        "methods": {m: config.method_params(m) for m in config.methods},
        "tasks": tasks,
        "reward": "mean per-step reward of the final action sequence over the horizon",
        "seeds": "seed k: reset state from split(key(k))[0], sampler noise from split(key(k))[1]",
        "devices": runner.num_devices,
        "platform": runner.platform,
        "compiler_options": runner.compiler_options(),
        "versions": {
            "jax": jax.__version__,
            "python": platform.python_version(),
            "brax": _version("brax"),
            "alpmbd": _version("alpmbd"),
        },
        "mesh_axis": brax_tasks.SAMPLE_AXIS,
    }


def _version(package: str) -> str | None:
    from importlib import metadata

    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def _sweep_identity(record: dict) -> dict:
    """What two sweeps into one folder must share (cell files are named by task, method and seed only): the
    protocol, budget, backend, temperature override, each task's temperature and each method's parameters."""
    cfg = record["config"]
    identity = {"protocol": cfg.get("protocol", cells_lib.LEGACY_PROTOCOL)}
    identity |= {"budget": {k: record["budget"][k] for k in ("num_samples", "T", "horizon")}}
    identity |= {k: cfg[k] for k in ("backend", "temperature")}
    return identity | {
        "methods": record["methods"],
        "tasks": {t: v["temperature"] for t, v in record.get("tasks", {}).items()},
    }


def check_same_sweep(path: Path, record: dict) -> None:
    """Refuse (one sentence) when ``path`` holds a ``config.json`` of another sweep than ``record``.

    Another sweep: another protocol, budget, backend or temperature override, another temperature for a
    task both sweeps run, or other parameters for a method both run. An unreadable or missing file is no sweep.
    """
    try:
        old_identity = _sweep_identity(io.read_json(path))
        old_methods, old_tasks = dict(old_identity.pop("methods")), dict(old_identity.pop("tasks"))
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return  # no (readable) earlier config: nothing to protect
    new_identity = _sweep_identity(record)
    new_methods, new_tasks = new_identity.pop("methods"), new_identity.pop("tasks")
    diffs = [f"{k}: {old_identity[k]} -> {new_identity[k]}" for k in new_identity if old_identity[k] != new_identity[k]]
    diffs += [f"{m}: {old_methods[m]} -> {p}" for m, p in new_methods.items() if old_methods.get(m, p) != p]
    diffs += [f"{t} temperature: {old_tasks[t]} -> {v}" for t, v in new_tasks.items() if old_tasks.get(t, v) != v]
    if diffs:
        raise validation.InputError(
            f"{path.parent} holds a table1 sweep with another protocol, budget, temperature or method parameters "
            f"({', '.join(diffs)}); use another --out."
        )

"""The cell store: one JSON file per ``(task, method, seed)`` cell under ``out/cells/``.

A cell file is written atomically (:mod:`alpmbd.io`) as soon as its solve ends, and is
reused by a later sweep when it parses, holds every field of a finished cell and its
``key`` (:func:`cell_key`: task, backend, method, seed, ``N``, ``T``, ``H``, temperature,
method parameters) equals the sweep's; anything else (missing, corrupt, stale) is run again.
The key's fields and format are those of every earlier version, so older cell files are reused.

Layout: ``out/cells/<task>/<method>-seed<k>.json``.
"""

from __future__ import annotations

from pathlib import Path

from alpmbd import io
from alpmbd.experiments.table1.config import Table1Config

REQUIRED_FIELDS = ("score", "actions", "history", "solve_s", "compile_s", "zero_action_score")
"""Fields every finished cell record has (a file without one of them is run again)."""


def cell_path(out: Path, task: str, method: str, seed: int) -> Path:
    """Where the cell ``(task, method, seed)`` lives under ``out``."""
    return Path(out) / "cells" / task / f"{method}-seed{seed}.json"


def cell_key(config: Table1Config, task, method: str, seed: int) -> dict:
    """What a cell's result depends on (its file's ``key``): task, backend, method, seed, budget, parameters.

    ``task`` is the :class:`~alpmbd.tasks.brax_tasks.BraxTask` (name and backend as built).
    """
    b = config.budget
    return {
        "task": task.name,
        "backend": task.backend,
        "method": method,
        "seed": int(seed),
        "N": b.num_samples,
        "T": b.T,
        "H": b.horizon,
        "temperature": config.temperature_of(task),
        "params": config.method_params(method),
    }


def read_cell(path: Path, key: dict) -> dict | None:
    """The cell at ``path`` if it is complete and belongs to ``key``; None if missing, corrupt or stale."""
    try:
        cell = io.read_json(path)
    except (OSError, ValueError):
        return None
    if not isinstance(cell, dict) or cell.get("key") != key:
        return None
    return cell if all(k in cell for k in REQUIRED_FIELDS) else None


def write_cell(out: Path, record: dict) -> Path:
    """Write a finished cell record (atomically, strict JSON) where its key says; returns the path."""
    key = record["key"]
    path = cell_path(out, key["task"], key["method"], key["seed"])
    io.write_json(path, record, indent=1)
    return path


def scan_cells(config: Table1Config, tasks: dict, out: Path) -> tuple[dict, list, list[str]]:
    """Read every cell of the selection: ``(done, todo, unreadable)``.

    Args:
      tasks: ``{task name: BraxTask}`` of the selected tasks (for their backends).

    Returns:
      ``done``: ``{(task, method, seed): record}`` of the reusable cells; ``todo``: the
      ``(task, method, seed)`` cells to run, in sweep order (tasks, then methods, then
      seeds, as selected); ``unreadable``: paths of existing files that are corrupt or stale.
    """
    done, todo, unreadable = {}, [], []
    for task_name in config.tasks:
        for method in config.methods:
            for seed in range(config.seeds):
                path = cell_path(out, task_name, method, seed)
                record = read_cell(path, cell_key(config, tasks[task_name], method, seed))
                if record is None:
                    todo.append((task_name, method, seed))
                    if path.exists():
                        unreadable.append(str(path))
                else:
                    done[(task_name, method, seed)] = record
    return done, todo, unreadable

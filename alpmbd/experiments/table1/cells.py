"""The cell store: one JSON file per ``(task, method, seed)`` cell under ``out/cells/``.

A cell file is written atomically (:mod:`alpmbd.io`) as soon as its solve ends, and is
reused by a later sweep when it parses, holds every field of a finished cell and its
``key`` (:func:`cell_key`: protocol, task, backend, method, seed, ``N``, ``T``, ``H``, temperature,
method parameters) equals the sweep's (a key written before keys held the protocol is ``ours``);
anything else (missing, corrupt, stale) is run again.
A sweep also re-runs a cell whose ``result_format`` is not :data:`RESULT_FORMAT` (or that
has none): it was solved by code that may give other results (see :func:`scan_cells`).

Layout: ``out/cells/<task>/<method>-seed<k>.json``. Compact records (to commit, see
:func:`compact_record`) go into one book (:mod:`alpmbd.records`), ``records/cells.jsonl``,
one record per cell named ``<task>/<method>-seed<k>`` (``<protocol>/<task>/<method>-seed<k>`` under a
protocol other than ``ours``, so one book holds both protocols' cells); a records folder written before the
book (the per-cell layout of ``out``) is read too.
"""

from __future__ import annotations

from pathlib import Path

from alpmbd import io
from alpmbd import records as books
from alpmbd.experiments.table1.config import Table1Config

LEGACY_PROTOCOL = "ours"
"""The protocol of a cell whose key has none (written before keys held it): today's ``ours``."""


RESULT_FORMAT = 1
"""Version of what a cell's result is, stored as ``result_format`` in every cell record.

Bump it in any change that would change a cell's result for the same key (the sampler,
the noise, a task's dynamics or reward, the scoring, the record's fields), so that a sweep
resumed into an older ``--out`` re-runs the cells solved by the old code instead of mixing
them with new ones.
"""

REQUIRED_FIELDS = ("score", "actions", "history", "solve_s", "compile_s", "zero_action_score")
"""Fields every finished cell record has (a file without one of them is run again)."""


def cell_path(out: Path, task: str, method: str, seed: int) -> Path:
    """Where the cell ``(task, method, seed)`` lives under ``out``."""
    return Path(out) / "cells" / task / f"{method}-seed{seed}.json"


def cell_key(config: Table1Config, task, method: str, seed: int) -> dict:
    """What a cell's result depends on (its file's ``key``): protocol, task, backend, method, seed, budget,
    temperature, parameters.

    ``task`` is the :class:`~alpmbd.tasks.brax_tasks.BraxTask` (name and backend as built). The protocol
    (:data:`~alpmbd.experiments.table1.config.PROTOCOLS`) keeps the cells of two protocols apart even where
    their method and temperature agree: a protocol's table reuses nothing of another's.
    """
    b = config.budget
    return {
        "protocol": config.protocol,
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


def read_cell(path: Path, key: dict, required: tuple[str, ...] = REQUIRED_FIELDS) -> dict | None:
    """The cell at ``path`` if it has every ``required`` field and belongs to ``key``; None if missing,
    corrupt or stale."""
    try:
        cell = io.read_json(path)
    except (OSError, ValueError):
        return None
    return _usable(cell, key, required)


COMPACT_DROPPED = ("actions", "history")
"""The bulky fields a compact record (:func:`compact_record`) leaves out."""


def compact_record(record: dict) -> dict:
    """A finished cell without its action sequence and per-level history: key, scores, timings (to commit)."""
    return {k: v for k, v in record.items() if k not in COMPACT_DROPPED}


COMPACT_BOOK = "cells.jsonl"
"""The book of compact cell records under a records folder."""


def cell_name(task: str, method: str, seed: int, protocol: str = "ours") -> str:
    """A cell's record name in the book of compact records: ``<task>/<method>-seed<k>`` under the protocol
    ``ours`` (the names of books written before the protocol), ``<protocol>/<task>/<method>-seed<k>`` under
    another, so that one book holds both protocols' cells of a budget and backend."""
    name = f"{task}/{method}-seed{seed}"
    return name if protocol == LEGACY_PROTOCOL else f"{protocol}/{name}"


def key_name(key: dict) -> str:
    """:func:`cell_name` of a cell's key (a key without ``protocol`` is :data:`LEGACY_PROTOCOL`'s)."""
    return cell_name(key["task"], key["method"], key["seed"], key.get("protocol", LEGACY_PROTOCOL))


def read_compact_book(records: Path) -> dict:
    """``{cell name: compact record}`` of the book under ``records`` (``{}`` without one)."""
    return books.read_book(Path(records) / COMPACT_BOOK)


def stored_key(cell: dict) -> object:
    """A cell record's key as this code writes it: a key without ``protocol`` is :data:`LEGACY_PROTOCOL`'s."""
    key = cell.get("key")
    if isinstance(key, dict) and "protocol" not in key:
        return {"protocol": LEGACY_PROTOCOL} | key
    return key


def _usable(cell: object, key: dict, required: tuple[str, ...]) -> dict | None:
    if not isinstance(cell, dict) or stored_key(cell) != key:
        return None
    return cell if all(k in cell for k in required) else None


def read_compact(records: Path, key: dict, book: dict | None = None) -> dict | None:
    """The compact record of ``key`` under ``records`` if complete and current, else None.

    Looked up in the book (``book``: :func:`read_compact_book` of ``records``, read here
    when not given), else in a per-cell file of a records folder written before the book.
    """
    required = tuple(k for k in REQUIRED_FIELDS if k not in COMPACT_DROPPED)
    book = read_compact_book(records) if book is None else book
    cell = _usable(book.get(key_name(key)), key, required)
    if cell is None:
        cell = read_cell(cell_path(records, key["task"], key["method"], key["seed"]), key, required)
    return cell if cell is not None and is_current(cell) else None


def write_compact(records: Path, record: dict) -> None:
    """Put a finished cell's compact record (:func:`compact_record`) into the book under ``records``."""
    key = record["key"]
    books.put_record(Path(records) / COMPACT_BOOK, key_name(key), compact_record(record))


def write_cell(out: Path, record: dict) -> Path:
    """Write a finished cell record (atomically, strict JSON) where its key says; returns the path."""
    key = record["key"]
    path = cell_path(out, key["task"], key["method"], key["seed"])
    io.write_json(path, record, indent=1)
    return path


def is_current(record: dict) -> bool:
    """Whether a cell record was written with this code's :data:`RESULT_FORMAT` (False when it has none)."""
    fmt = record.get("result_format")
    return type(fmt) is int and fmt == RESULT_FORMAT


def scan_cells(
    config: Table1Config, tasks: dict, out: Path, records: Path | None = None
) -> tuple[dict, list, list[str], list[str]]:
    """Read every cell of the selection: ``(done, todo, unreadable, stale)``.

    Args:
      tasks: ``{task name: BraxTask}`` of the selected tasks (for their backends).
      records: a folder of compact records (:func:`compact_record`, e.g. committed under
        ``results/``): a cell missing from ``out`` whose compact record there has the same
        key and the current result format counts as done (without actions and history).

    Returns:
      ``done``: ``{(task, method, seed): record}`` of the reusable cells; ``todo``: the
      ``(task, method, seed)`` cells to run, in sweep order (tasks, then methods, then
      seeds, as selected); ``unreadable``: paths of existing files that are corrupt or stale;
      ``stale``: paths of complete cells of the same key but another (or no) ``result_format``
      (:data:`RESULT_FORMAT`), which are in ``todo`` too.
    """
    done, todo, unreadable, stale = {}, [], [], []
    book = read_compact_book(records) if records is not None else {}
    for task_name in config.tasks:
        for method in config.methods:
            for seed in config.seed_range:
                path = cell_path(out, task_name, method, seed)
                key = cell_key(config, tasks[task_name], method, seed)
                record = read_cell(path, key)
                if record is None and records is not None and (compact := read_compact(records, key, book)) is not None:
                    done[(task_name, method, seed)] = compact
                    continue
                if record is None:
                    todo.append((task_name, method, seed))
                    if path.exists():
                        unreadable.append(str(path))
                elif not is_current(record):
                    todo.append((task_name, method, seed))
                    stale.append(str(path))
                else:
                    done[(task_name, method, seed)] = record
    return done, todo, unreadable, stale

"""Record books: the many small JSON records of one run in one JSON-lines file, keyed by name.

A sweep's finished points, Table I's compact cells and a study's evaluations are each a
*book*: one line ``{"name": NAME, "record": RECORD}`` per record, in the order they were
first written. A book is what a run commits so that it can resume on a fresh machine
(one file instead of one per record).

Writing a record rewrites the whole book atomically (:mod:`alpmbd.io`), under an
exclusive lock on the book's folder, so an interrupted write leaves the old book intact
and processes that write to one book at once (the parallel cells of a Table I sweep)
lose nothing. A book is small (tens to a few hundred records), so the rewrite costs little.

Folders of run outputs (``alpmbd evaluate --out``: ``config.json``, ``summary.json``,
``episodes.json``) go into a book with :func:`pack_folders` and come back with
:func:`unpack_book`: a record is then ``{file stem: parsed JSON}`` of one folder. A small
binary file (a policy's ``policy.npz``) rides along under its whole file name as
``{"base64": ...}`` (:func:`binary_entry`), and comes back byte for byte.
"""

from __future__ import annotations

import base64
import contextlib
import fcntl
import json
import os
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

from alpmbd import io, validation

BOOK_SUFFIX = ".jsonl"
"""The file name ending of a book."""


def _check_name(name: object) -> str:
    if not isinstance(name, str) or not name or name != name.strip() or "\n" in name:
        raise validation.InputError(f"a record name must be a non-empty one-line string, got {name!r}.")
    return name


def read_book(path: str | Path) -> dict[str, Any]:
    """``{name: record}`` of the book at ``path``, in its order; ``{}`` when there is no such file.

    Raises :class:`~alpmbd.validation.InputError` (one sentence naming the file and line)
    when a line is not a record, and ``OSError`` when the file cannot be read.
    """
    path = Path(path)
    if not path.is_file():
        return {}
    book: dict[str, Any] = {}
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if not line.strip():
            continue
        try:
            entry = json.loads(line)
        except ValueError:
            entry = None
        if not isinstance(entry, dict) or set(entry) != {"name", "record"} or not isinstance(entry["name"], str):
            raise validation.InputError(
                f'{path} line {number} is not a record line of a book ({{"name": ..., "record": ...}}).'
            )
        book[entry["name"]] = entry["record"]
    return book


def _encode(book: Mapping[str, Any]) -> str:
    return "".join(
        json.dumps({"name": name, "record": record}, allow_nan=False, separators=(",", ":")) + "\n"
        for name, record in book.items()
    )


@contextlib.contextmanager
def _locked(path: Path) -> Iterator[None]:
    """An exclusive lock on the folder of ``path`` (created if missing) for the ``with`` block."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path.parent, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


def write_book(path: str | Path, book: Mapping[str, Any]) -> None:
    """Write ``book`` (``{name: record}``, records JSON-able without NaN) to ``path`` atomically, replacing it."""
    path = Path(path)
    for name in book:
        _check_name(name)
    text = _encode(book)
    with _locked(path):
        io.write_text(path, text)


def put_records(path: str | Path, records: Iterable[tuple[str, Any]]) -> None:
    """Add (or replace, in place) the ``(name, record)`` pairs in the book at ``path``, atomically and locked."""
    path = Path(path)
    records = [(_check_name(name), record) for name, record in records]
    with _locked(path):
        book = read_book(path)
        book.update(records)
        io.write_text(path, _encode(book))


def put_record(path: str | Path, name: str, record: Any) -> None:
    """Add (or replace, in place) one record of the book at ``path``."""
    put_records(path, [(name, record)])


BINARY_SUFFIXES = (".npz",)
"""Binary files :func:`pack_folders` takes along (base64, under their whole file name)."""


def binary_entry(data: bytes) -> dict[str, str]:
    """A binary file's bytes as a record entry: ``{"base64": ...}``."""
    return {"base64": base64.b64encode(data).decode("ascii")}


def binary_bytes(entry: Any) -> bytes:
    """Inverse of :func:`binary_entry` (ValueError for anything else)."""
    if not isinstance(entry, dict) or set(entry) != {"base64"} or not isinstance(entry["base64"], str):
        raise ValueError("a packed binary file must be {'base64': text}")
    return base64.b64decode(entry["base64"].encode("ascii"), validate=True)


def folder_record(folder: str | Path) -> dict[str, Any]:
    """``{file stem: JSON}`` of every ``*.json`` directly in ``folder``, plus ``{file name: binary_entry}`` of
    every binary file (:data:`BINARY_SUFFIXES`); a folder without a ``.json`` file is refused in one sentence."""
    folder = Path(folder)
    files = sorted(folder.glob("*.json"))
    if not files:
        raise validation.InputError(f"folder {folder} has no .json file to pack.")
    record: dict[str, Any] = {f.stem: io.read_json(f) for f in files}
    for suffix in BINARY_SUFFIXES:
        for f in sorted(folder.glob(f"*{suffix}")):
            record[f.name] = binary_entry(f.read_bytes())
    return record


def pack_folders(folders: Mapping[str, str | Path], path: str | Path) -> dict[str, Any]:
    """Put run folders into the book at ``path``: record ``name`` is :func:`folder_record` of ``folders[name]``.

    Returns the records written.
    """
    records = {_check_name(name): folder_record(folder) for name, folder in folders.items()}
    put_records(path, records.items())
    return records


def unpack_book(path: str | Path, out: str | Path, names: Iterable[str] | None = None) -> list[Path]:
    """Write records of the book at ``path`` (all, or ``names``) back as folders ``out/<name>/<stem>.json``.

    A record must be ``{file stem: JSON}`` (what :func:`pack_folders` writes; a binary file's entry, named with
    its suffix, is written back as those bytes). Returns the folders written.
    """
    book = read_book(path)
    wanted = list(book) if names is None else list(names)
    missing = [n for n in wanted if n not in book]
    if missing:
        raise validation.InputError(f"book {path} has no record {missing[0]!r} (it has: {', '.join(book) or 'none'}).")
    folders = []
    for name in wanted:
        record = book[name]
        if not isinstance(record, dict) or not all(isinstance(k, str) and k and "/" not in k for k in record):
            raise validation.InputError(f"record {name!r} of {path} is not a packed folder ({{file stem: JSON}}).")
        folder = Path(out) / name
        for stem, payload in record.items():
            if stem.endswith(BINARY_SUFFIXES):
                try:
                    io.write_bytes(folder / stem, binary_bytes(payload))
                except ValueError:
                    bad = f"record {name!r} of {path} holds a bad binary file {stem!r}."
                    raise validation.InputError(bad) from None
            else:
                io.write_json(folder / f"{stem}.json", payload)
        folders.append(folder)
    return folders


REF_SEPARATOR = "#"
"""Joins a book and a record name into a reference to one packed run: ``evals.jsonl#lp-T13``."""


def split_ref(source: str | Path) -> tuple[Path, str | None]:
    """``(book, record name)`` of a reference ``BOOK.jsonl#NAME``; ``(folder, None)`` for anything else."""
    text = str(source)
    book, sep, name = text.partition(REF_SEPARATOR)
    if sep and book.endswith(BOOK_SUFFIX):
        return Path(book), _check_name(name)
    return Path(text), None


def run_name(source: str | Path) -> str:
    """The name of a run: its record's last path part (``guard/no-guard`` -> ``no-guard``) or its folder's name."""
    path, name = split_ref(source)
    return name.rsplit("/", 1)[-1] if name is not None else path.name


def has_run(source: str | Path, stems: Iterable[str]) -> bool:
    """Whether ``source`` (a folder, or ``BOOK.jsonl#NAME``) holds every file stem of ``stems``."""
    path, name = split_ref(source)
    if name is None:
        return all((path / f"{stem}.json").is_file() for stem in stems)
    try:
        record = read_book(path).get(name)
    except (OSError, validation.InputError):
        return False
    return isinstance(record, dict) and all(stem in record for stem in stems)


def read_run(source: str | Path, stems: Iterable[str]) -> dict[str, Any]:
    """``{stem: parsed JSON}`` of one run: ``<stem>.json`` files of a folder, or a packed record ``BOOK.jsonl#NAME``.

    Raises ``OSError``/``ValueError`` like :func:`alpmbd.io.read_json` when a file or the
    record's stem is missing or unreadable.
    """
    path, name = split_ref(source)
    if name is None:
        return {stem: io.read_json(path / f"{stem}.json") for stem in stems}
    record = read_book(path).get(name)
    if not isinstance(record, dict):
        raise ValueError(f"{path} has no packed run {name!r}")
    missing = [stem for stem in stems if stem not in record]
    if missing:
        raise ValueError(f"packed run {path}{REF_SEPARATOR}{name} has no {missing[0]}")
    return {stem: record[stem] for stem in stems}

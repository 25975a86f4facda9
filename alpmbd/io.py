"""Atomic file writes: every file the library writes goes through here.

A write goes to a temporary file beside the target, is flushed to disk, then renamed
over the target (``os.replace``), so an interrupted write (Ctrl-C, a crash, a full disk)
never leaves a truncated file in place of a good one, and readers see either the old
file or the new one. JSON is written without NaN/Infinity (``allow_nan=False``), so
every JSON file the library writes is valid JSON.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any


def atomic_write(path: str | Path, write: Callable[[IO[bytes]], Any]) -> None:
    """Write ``path`` through ``write(binary file)`` atomically: a temporary file, fsync, then rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    atomic_write(path, lambda f: f.write(data))


def write_text(path: str | Path, text: str) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    write_bytes(path, text.encode("utf-8"))


def write_json(path: str | Path, payload: Any, indent: int | None = 2) -> None:
    """Write ``payload`` as JSON (no NaN/Infinity: :class:`ValueError` if present) atomically."""
    write_text(path, json.dumps(payload, indent=indent, allow_nan=False))


def read_json(path: str | Path) -> Any:
    """Parse the JSON file at ``path`` (``OSError``/``ValueError`` propagate to the caller)."""
    return json.loads(Path(path).read_text(encoding="utf-8"))

"""An evaluation's finished batches on disk, so that an interrupted ``alpmbd evaluate`` resumes where it stopped.

Every batch of episodes (:func:`alpmbd.evaluation.task_evaluation.run_batch`) returns a tree of NumPy arrays
(nested dicts). :class:`BatchStore` writes it, as it finishes, to ``<folder>/batch-<b>.npz`` (atomically; NumPy's
own format, read back without pickle), next to the ``fingerprint`` of the settings that made it. A rerun of the
same settings reads the finished batches and runs only the others; a batch of other settings is refused in one
sentence instead of being mixed in. The folder is removed once the evaluation's records are written.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io as _io
import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from alpmbd import io, validation

SEPARATOR = "/"
"""Joins the keys of a nested dict into one array name (``tags/kind``)."""

FINGERPRINT = "__fingerprint__"
"""The array name of a batch file's settings fingerprint."""


def fingerprint(payload: Any) -> str:
    """A short hash of JSON-able ``payload`` (an evaluation's settings): equal settings, equal fingerprints."""
    text = json.dumps(payload, sort_keys=True, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def flatten(tree: dict, prefix: str = "") -> dict[str, np.ndarray]:
    """``{"a": {"b": x}}`` -> ``{"a/b": x}`` (arrays as NumPy arrays)."""
    flat: dict[str, np.ndarray] = {}
    for key, value in tree.items():
        if SEPARATOR in key:
            raise ValueError(f"a batch output key must not contain {SEPARATOR!r}, got {key!r}.")
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(flatten(value, f"{name}{SEPARATOR}"))
            if not value:
                flat[f"{name}{SEPARATOR}"] = np.zeros(0)  # keeps an empty dict (e.g. a task without tags)
        else:
            flat[name] = np.asarray(value)
    return flat


def unflatten(flat: dict[str, np.ndarray]) -> dict:
    """The inverse of :func:`flatten`."""
    tree: dict = {}
    for name, value in flat.items():
        *parents, leaf = name.split(SEPARATOR)
        node = tree
        for part in parents:
            node = node.setdefault(part, {})
        if leaf:
            node[leaf] = value
    return tree


@dataclasses.dataclass(frozen=True)
class BatchStore:
    """The finished batches of one evaluation in ``folder``, each tagged with the settings' ``fingerprint``."""

    folder: Path
    fingerprint: str

    def path(self, b: int) -> Path:
        """Batch ``b``'s file."""
        return Path(self.folder) / f"batch-{b:05d}.npz"

    def write(self, b: int, out: dict) -> None:
        """Write batch ``b``'s outputs (a tree of arrays) atomically."""
        buffer = _io.BytesIO()
        np.savez(buffer, **flatten(out), **{FINGERPRINT: np.asarray(self.fingerprint)})
        io.write_bytes(self.path(b), buffer.getvalue())

    def check(self) -> None:
        """Refuse (InputError, one sentence) a folder holding a batch of other settings, or one that cannot be read."""
        for path in sorted(Path(self.folder).glob("batch-*.npz")):
            self._load(path, arrays=False)

    def _load(self, path: Path, arrays: bool = True) -> dict:
        """The batch's arrays by flat name (none with ``arrays=False``: only its fingerprint is read and checked)."""
        try:
            with np.load(path, allow_pickle=False) as data:  # lazy: an array is read when it is indexed
                names = data.files if arrays else [n for n in data.files if n == FINGERPRINT]
                flat = {name: data[name] for name in names}
        except (OSError, ValueError) as error:
            raise validation.InputError(f"batch file {path} cannot be read ({error}); delete it to rerun it.") from None
        if str(flat.pop(FINGERPRINT, "")) != self.fingerprint:
            raise validation.InputError(
                f"{path} is a batch of an evaluation with other settings; give a new --out or delete {self.folder}."
            )
        return flat

    def read(self, num_batches: int) -> dict[int, dict]:
        """``{b: outputs}`` of every batch ``b < num_batches`` already written.

        Raises:
          InputError: a batch file was written by other settings, or cannot be read.
        """
        done = {}
        for b in range(num_batches):
            path = self.path(b)
            if path.is_file():
                done[b] = unflatten(self._load(path))
        return done

    def clear(self) -> None:
        """Remove the folder (once the records are written)."""
        shutil.rmtree(self.folder, ignore_errors=True)

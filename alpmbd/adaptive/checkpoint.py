"""Checkpoints without pickle: a pytree of arrays as ``.npz`` plus JSON beside it.

A pytree is flattened with its key paths (``"['actor']['Dense_0']['kernel']"`` ...) into
one ``.npz`` archive, read back with ``allow_pickle=False`` against a *template* pytree of
the same structure, so that a file from another config (different keys, shapes or dtypes)
fails with one clear sentence instead of loading garbage. Writes are atomic (temporary
file, then rename): an interrupted save never leaves a truncated file in place of a good
one. JSON (config, seed, curve) is written the same way.

PRNG keys must be stored as raw ``uint32`` key data (``jax.random.key_data``).
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import jax
import numpy as np

from alpmbd import io
from alpmbd.io import atomic_write
from alpmbd.validation import InputError


def _flatten(tree: Any) -> dict[str, np.ndarray]:
    leaves, _ = jax.tree_util.tree_flatten_with_path(tree)
    return {jax.tree_util.keystr(path): np.asarray(leaf) for path, leaf in leaves}


def save_pytree(path: str | Path, tree: Any) -> None:
    """Write every array leaf of ``tree`` to ``path`` (``.npz``), atomically."""
    arrays = _flatten(tree)
    atomic_write(Path(path), lambda f: np.savez(f, **arrays))


def load_pytree(path: str | Path, template: Any) -> Any:
    """Read ``path`` into the structure of ``template`` (same key paths, shapes, dtypes).

    Raises:
      InputError: the file is missing, unreadable/truncated, or from another config.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"checkpoint file {path} does not exist.")
    try:
        with np.load(path, allow_pickle=False) as data:
            stored = {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise InputError(f"checkpoint file {path} is unreadable or truncated ({type(err).__name__}).") from None
    leaves, treedef = jax.tree_util.tree_flatten_with_path(template)
    expected = {jax.tree_util.keystr(p): np.asarray(leaf) for p, leaf in leaves}
    missing = sorted(set(expected) - set(stored))
    extra = sorted(set(stored) - set(expected))
    if missing or extra:
        what = f"missing {missing[:3]}" if missing else f"unexpected {extra[:3]}"
        raise InputError(f"checkpoint file {path} is from another config: {what} arrays.")
    out = []
    for key, like in expected.items():
        value = stored[key]
        if value.shape != like.shape or value.dtype != like.dtype:
            raise InputError(
                f"checkpoint file {path} is from another config: {key} has shape {value.shape} {value.dtype}, "
                f"expected {like.shape} {like.dtype}."
            )
        out.append(value)
    return jax.tree_util.tree_unflatten(treedef, [jax.numpy.asarray(v) for v in out])


def save_json(path: str | Path, payload: Any) -> None:
    """Write ``payload`` as indented JSON (no NaN), atomically."""
    io.write_json(path, payload)


def load_json(path: str | Path) -> Any:
    """Read JSON, with one clear sentence when it is missing or corrupt."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"file {path} does not exist.")
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise InputError(f"file {path} is not valid JSON ({type(err).__name__}).") from None

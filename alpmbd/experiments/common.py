"""Helpers every experiment shares: summary statistics, the plotting setup, figure writes.

Figures are drawn with matplotlib's non-interactive ``Agg`` backend, selected here once
(:func:`pyplot`) rather than in every module, and written atomically through
:mod:`alpmbd.io` (:func:`save_figure`).
"""

from __future__ import annotations

import io as _stdlib_io
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from alpmbd import io


def mean_std(values: Iterable[Any]) -> dict:
    """``{"mean", "std", "n"}`` of the values that are not None (population std); None fields when empty."""
    vals = [float(v) for v in values if v is not None]
    if not vals:
        return {"mean": None, "std": None, "n": 0}
    return {"mean": float(np.mean(vals)), "std": float(np.std(vals)), "n": len(vals)}


def confidence_interval(values: Iterable[Any], z: float = 1.96) -> dict:
    """``{"mean", "low", "high", "n"}``: the mean and its normal-approximation ``z`` interval (95% by default).

    Uses the sample std (``ddof = 1``); with fewer than two values the interval is the mean itself.
    """
    vals = np.asarray([float(v) for v in values if v is not None], np.float64)
    if vals.size == 0:
        return {"mean": None, "low": None, "high": None, "n": 0}
    mean = float(vals.mean())
    half = float(z * vals.std(ddof=1) / math.sqrt(vals.size)) if vals.size > 1 else 0.0
    return {"mean": mean, "low": mean - half, "high": mean + half, "n": int(vals.size)}


def json_float(x: Any) -> float | None:
    """``float(x)``, or None when it is not finite (JSON has no NaN)."""
    x = float(x)
    return x if math.isfinite(x) else None


def pyplot():
    """``matplotlib.pyplot`` on the non-interactive ``Agg`` backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | Path, dpi: int = 110, close: bool = True) -> Path:
    """Render ``fig`` (format from the suffix, e.g. ``.png``) and write it atomically; returns ``path``."""
    path = Path(path)
    buffer = _stdlib_io.BytesIO()
    fig.savefig(buffer, dpi=dpi, format=path.suffix.lstrip(".") or "png")
    io.write_bytes(path, buffer.getvalue())
    if close:
        pyplot().close(fig)
    return path


# -- command line ------------------------------------------------------------------------
def new_run_dir(kind: str) -> Path:
    """A new run folder ``runs/<kind>-<YYYYmmdd-HHMMSS>`` (not created)."""
    import time

    return Path("runs") / f"{kind}-{time.strftime('%Y%m%d-%H%M%S')}"


def add_run_args(parser, kind: str) -> None:
    """The options every experiment subcommand has: ``--out DIR`` and ``--quiet``."""
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--out", default=None, metavar="DIR", help=f"output folder [runs/{kind}-<time>]")


def out_dir(args, kind: str) -> Path:
    """``--out`` as a path, or a new run folder for ``kind``."""
    return Path(args.out) if getattr(args, "out", None) else new_run_dir(kind)

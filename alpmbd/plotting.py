"""The plotting setup every figure shares: matplotlib on ``Agg``, figures written atomically.

matplotlib (the ``plots`` extra) is imported only when a figure is drawn, so the core
never needs it. :func:`pyplot` selects the non-interactive ``Agg`` backend once (no
display needed); :func:`save_figure` renders to memory and writes through
:mod:`alpmbd.io`, so an interrupted run never leaves a truncated image.
"""

from __future__ import annotations

import io as _stdlib_io
from pathlib import Path

from alpmbd import io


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

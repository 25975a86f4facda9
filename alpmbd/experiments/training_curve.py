"""The learning curve of ``alpmbd train``: one row per PPO iteration, ``curve.csv`` and ``curve.png``.

Rows read back by :func:`read_curve` are written byte for byte as they were (a resumed run's
curve equals an uninterrupted one's).
"""

from __future__ import annotations

import csv
import io as _stdlib_io
import math
from pathlib import Path
from typing import Any

import numpy as np

from alpmbd import io
from alpmbd.adaptive import ppo
from alpmbd.experiments import common

METRIC_COLUMNS = tuple("collisions" if f == "task_metrics_sum" else f for f in ppo.IterationMetrics._fields)
"""Curve columns of :class:`~alpmbd.adaptive.ppo.IterationMetrics`; the task's metrics enter as the
vehicle's collision count (``task_metrics_sum.collision``)."""
CURVE_FIELDS = ("iteration", "env_steps", "wall_s") + METRIC_COLUMNS


def _curve_row(iteration: int, env_steps: int, wall_s: float, metrics: ppo.IterationMetrics) -> dict:
    """One curve row; ``collisions`` is the task's ``collision`` metric summed (empty for a task without one)."""
    row = {"iteration": iteration, "env_steps": env_steps, "wall_s": round(wall_s, 3)}
    values = metrics._replace(task_metrics_sum=getattr(metrics.task_metrics_sum, "collision", float("nan")))
    for name, value in zip(METRIC_COLUMNS, values, strict=True):
        v = float(value)
        row[name] = None if not math.isfinite(v) else v
    return row


INTEGER_COLUMNS = ("iteration", "env_steps")


def _cell(name: str, value: Any) -> str:
    """One number format throughout: integers for the counters, ``repr`` of the float otherwise, empty for None."""
    if value is None:
        return ""
    return str(int(value)) if name in INTEGER_COLUMNS else repr(float(value))


def _write_curve(path: Path, rows: list[dict]) -> None:
    """``curve.csv``; rows read back by :func:`read_curve` are written byte for byte as they were."""
    buf = _stdlib_io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CURVE_FIELDS)
    writer.writerows([[_cell(name, row[name]) for name in CURVE_FIELDS] for row in rows])
    io.write_text(path, buf.getvalue())


def read_curve(path: Path) -> list[dict]:
    """Rows of a ``curve.csv`` (numbers as floats, empty cells as ``None``)."""
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return [{k: (float(v) if v not in ("", None) else None) for k, v in r.items()} for r in rows]


def plot_curve(rows: list[dict], path: Path, title: str) -> None:
    """Learning curve: episode task/augmented return, mean T and sigma_max per iteration."""
    plt = common.pyplot()
    it = np.array([r["iteration"] for r in rows])
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.3))
    for key, label in (("episode_task_return", "task return"), ("episode_return", "augmented return")):
        vals = np.array([np.nan if r[key] is None else r[key] for r in rows])
        ok = np.isfinite(vals)
        axes[0].plot(it[ok], vals[ok], ".-", label=label)
    axes[0].set_ylabel("episode return")
    axes[0].legend(fontsize=8)
    axes[1].plot(it, [r["reward"] for r in rows], label="augmented")
    axes[1].plot(it, [r["task_reward"] for r in rows], label="task")
    axes[1].set_ylabel("mean reward per step")
    axes[1].legend(fontsize=8)
    axes[2].plot(it, [r["T"] for r in rows], color="tab:purple", label="mean T")
    axes[2].set_ylabel("mean T")
    twin = axes[2].twinx()
    twin.plot(it, [r["sigma_max"] for r in rows], color="tab:orange", label="mean sigma_max")
    twin.set_ylabel("mean top std")
    for ax in axes:
        ax.set_xlabel("iteration")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    common.save_figure(fig, path)

"""Table I's figures: the convergence plot (``convergence.png``) and Brax's HTML renders (``render/``).

Colours and labels of the methods come from :data:`alpmbd.methods.METHOD_SPECS`, task
labels from :data:`alpmbd.tasks.brax_tasks.TASK_SPECS`; every file is written atomically.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from alpmbd import io
from alpmbd import methods as methods_lib
from alpmbd.experiments import common
from alpmbd.experiments.table1.config import Table1Config
from alpmbd.experiments.table1.report import method_labels, method_order, task_labels, task_order

FALLBACK_COLOUR = "black"
"""Colour of a method that is no longer registered."""


def plot_convergence(config: Table1Config, cells: dict, seed: int, path: Path) -> bool:
    """Best (solid) and mean (dashed) sample reward per level for every method on ``seed``; False if no data.

    ``cells`` maps ``(task, method, seed)`` to cell records; one panel per task with data.
    """
    methods = method_order(config.methods)
    cells = {k: r for k, r in cells.items() if "history" in r}  # compact records have none
    have = [t for t in task_order(config.tasks) if any((t, m, seed) in cells for m in methods)]
    if not have:
        return False
    plt = common.pyplot()
    labels, titles = method_labels(methods), task_labels(have)
    specs = methods_lib.METHOD_SPECS
    colours = {m: specs[m].colour if m in specs else FALLBACK_COLOUR for m in methods}
    cols = min(3, len(have))
    rows = math.ceil(len(have) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.4 * rows), squeeze=False)
    for ax, task in zip(axes.flat, have, strict=False):
        for m in methods:
            rec = cells.get((task, m, seed))
            if rec is None:
                continue
            h = rec["history"]
            it = np.arange(1, len(h["level"]) + 1)
            best = np.array([np.nan if v is None else v for v in h["best_sample_reward"]])
            mean = np.array([np.nan if v is None else v for v in h["mean_sample_reward"]])
            ax.plot(it, best, "-", color=colours[m], label=f"{labels[m]} best")
            ax.plot(it, mean, "--", color=colours[m], alpha=0.7, label=f"{labels[m]} mean")
        ax.set_title(f"{titles[task]} (seed {seed})")
        ax.set_xlabel("iteration (level T-1 down to 1)")
        ax.set_ylabel("per-step reward of the samples")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(have) :]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7, loc="best")
    b = config.budget
    fig.suptitle(f"Table I convergence: N={b.num_samples}, T={b.T}, H={b.horizon}")
    fig.tight_layout()
    common.save_figure(fig, path, dpi=100)
    return True


def render_cells(config: Table1Config, runner, cells: dict, seed: int, out: Path) -> list[str]:
    """Brax HTML renders of every method's final trajectory on ``seed``; returns the files written.

    ``runner`` is the sweep's :class:`~alpmbd.experiments.table1.runner.Runner` (its compiled
    reset and rollout are reused); files go to ``out/render/<task>-<method>.html``.
    """
    written = []
    for task_name in config.tasks:
        task = runner.task(task_name, config.backend)
        state0 = runner.reset_state(task, seed)
        for m in config.methods:
            rec = cells.get((task_name, m, seed))
            if rec is None or "actions" not in rec:  # a compact record has no actions to render
                continue
            _, _, states = runner.rollout(task, state0, np.asarray(rec["actions"], np.float32))
            path = Path(out) / "render" / f"{task_name}-{m}.html"
            io.write_text(path, task.render_html(state0, states))
            written.append(str(path))
    return written

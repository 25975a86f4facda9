"""Table I's figures: the convergence plot (``convergence.png``) and the final trajectories' renders (``render/``).

Colours and labels of the methods come from :data:`alpmbd.methods.METHOD_SPECS`, task
labels from :data:`alpmbd.tasks.brax_tasks.TASK_SPECS`; every file is written atomically.
A render is an animated GIF drawn by MuJoCo's offscreen renderer
(:mod:`alpmbd.tasks.mujoco_render`; views offline), Brax's HTML viewer (loads its script
from a CDN), or both (:attr:`~alpmbd.experiments.table1.config.Table1Config.render_format`).
Renders are no results: one that cannot be made is skipped with one sentence, never
stopping the sweep.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from alpmbd import io
from alpmbd import methods as methods_lib
from alpmbd.experiments import common
from alpmbd.experiments.table1.config import Table1Config
from alpmbd.experiments.table1.report import method_labels, method_order, task_labels, task_order
from alpmbd.tasks import mujoco_render

FALLBACK_COLOUR = "black"
"""Colour of a method that is no longer registered."""
_Camera = mujoco_render.Camera
RENDER_CAMERAS: Mapping[str, mujoco_render.Camera] = MappingProxyType(
    {
        "ant": _Camera(distance=4.0, elevation=-30.0),
        "hopper": _Camera(distance=2.5, elevation=-10.0),
        "halfcheetah": _Camera(distance=3.0, elevation=-10.0),
        "walker2d": _Camera(distance=3.0, elevation=-10.0),
        "reacher": _Camera(track_body=None, lookat=(0.0, 0.0, 0.0), distance=0.8, elevation=-89.0),
        "pusher": _Camera(track_body=None, lookat=(0.25, -0.3, -0.3), distance=1.6, azimuth=135.0, elevation=-50.0),
    }
)
"""The GIF view of each task: the walkers' camera follows the torso (body 1) from the side (+x to the
right), reacher's arena is seen from above, pusher's table from above its far corner; a task not
listed gets :class:`~alpmbd.tasks.mujoco_render.Camera`'s default (tracking body 1)."""
RENDER_HIGHLIGHTS: Mapping[str, tuple[str, ...]] = MappingProxyType({"reacher": ("target",)})
"""Geoms drawn red and 15 mm wide in a task's GIF (reacher's target is a 9 mm dot of the arm's colour)."""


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


def render_model(task) -> Any:
    """The ``mujoco.MjModel`` a GIF of ``task`` is drawn with (shared: do not modify it).

    On ``mujoco`` the engine's own model; on Brax's backends the MuJoCo model Brax built the
    task's system from (``sys.mj_model``: the same MJCF, fused bodies and joint order, so
    Brax's ``q`` are its ``qpos``).
    """
    return task.engine.model if task.backend == "mujoco" else task.env.sys.mj_model


def trajectory_qpos(task, state0, states) -> np.ndarray:
    """Positions ``(H + 1, nq)`` of ``state0`` and the ``H`` states after each action (``Runner.rollout``'s).

    ``state0`` is the reset state (a Brax env state, or a ``MujocoState``); ``states`` the
    stacked states, whose ``q`` is ``(H, nq)`` on every backend (Brax pipeline states, ``MujocoState``).
    """
    first = state0.q if task.backend == "mujoco" else state0.pipeline_state.q
    return np.concatenate([np.asarray(first, np.float64)[None], np.asarray(states.q, np.float64)])


def _gif_model(task_name: str, model):
    names = RENDER_HIGHLIGHTS.get(task_name, ())
    if not names:
        return model
    import mujoco

    model = copy.deepcopy(model)  # the task's model stays as it is
    for name in names:
        geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        if geom >= 0:
            model.geom_rgba[geom] = (0.9, 0.1, 0.1, 1.0)
            model.geom_size[geom, 0] = max(float(model.geom_size[geom, 0]), 0.015)
    return model


def _reason(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return text[0].rstrip(".") if text else type(err).__name__


def render_cells(config: Table1Config, runner, cells: dict, seed: int, out: Path) -> dict:
    """Renders of every method's final trajectory on ``seed``, in ``config.render_format``; never raises for one.

    ``runner`` is the sweep's :class:`~alpmbd.experiments.table1.runner.Runner` (its compiled
    reset and rollout are reused); files go to ``out/render/<task>-<method>.gif`` (MuJoCo's
    offscreen renderer, :func:`~alpmbd.tasks.mujoco_render.render_gif`, one frame per action
    at ``1 / dt`` frames per second, the reset state first) and/or ``.html`` (Brax's viewer).
    A cell without actions (a compact record) is not rendered.

    Returns:
      ``{"format", "gl_backend", "files", "notes"}``: the format, the OpenGL backend of the
      GIFs (None: no GIF asked for, or none found), the files written, and one sentence per
      render skipped (:data:`~alpmbd.tasks.mujoco_render.NO_GL_SENTENCE` once when no
      OpenGL backend renders; a failed render names its cell and the reason).
    """
    fmt = config.render_format
    want_gif, want_html = fmt in ("gif", "both"), fmt in ("html", "both")
    backend = mujoco_render.gl_backend() if want_gif else None
    notes: list[str] = []
    if want_gif and backend is None:
        notes.append(mujoco_render.NO_GL_SENTENCE)
        want_gif = False
    written: list[str] = []
    for task_name in config.tasks:
        for m in config.methods:
            rec = cells.get((task_name, m, seed))
            if rec is None or "actions" not in rec or not (want_gif or want_html):
                continue  # a compact record has no actions to render
            try:
                task = runner.task(task_name, config.backend)
                state0 = runner.reset_state(task, seed)
                _, _, states = runner.rollout(task, state0, np.asarray(rec["actions"], np.float32))
                if want_html:
                    path = Path(out) / "render" / f"{task_name}-{m}.html"
                    io.write_text(path, task.render_html(state0, states))
                    written.append(str(path))
                if want_gif:
                    model = _gif_model(task_name, render_model(task))
                    camera = RENDER_CAMERAS.get(task_name, mujoco_render.Camera())
                    qpos = trajectory_qpos(task, state0, states)
                    path = Path(out) / "render" / f"{task_name}-{m}.gif"
                    if mujoco_render.render_gif(model, qpos, path, fps=1.0 / task.dt, camera=camera) is not None:
                        written.append(str(path))
            except Exception as err:  # a render is no result: it must not stop the sweep
                notes.append(f"render of {task_name}/{m} skipped: {_reason(err)}.")
    return {"format": fmt, "gl_backend": backend, "files": written, "notes": notes}

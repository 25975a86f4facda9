"""Helpers every experiment command shares: the drive loop, run folders and their config, the
plotting setup (:func:`alpmbd.plotting.pyplot` and :func:`~alpmbd.plotting.save_figure`) and the
CLI's common options; the summary statistics (:mod:`alpmbd.evaluation.statistics`) are re-exported
here for the commands.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from alpmbd import validation
from alpmbd.evaluation.statistics import (  # noqa: F401  (re-exported for the commands)
    format_interval,
    json_float,
    mean_std,
    student_t_coverage,
    student_t_quantile,
    t_interval,
)
from alpmbd.plotting import pyplot, save_figure  # noqa: F401  (the experiments' plotting setup)
from alpmbd.tasks.base import MPCTask


def provenance_record() -> dict:
    """``{"alpmbd_version", "code_revision", "library_versions"}``: where a result came from.

    ``code_revision`` is :func:`alpmbd.provenance.code_revision` (the git commit and whether the
    checkout was dirty, None outside a git checkout); ``library_versions`` is
    :func:`alpmbd.provenance.library_versions`.
    """
    from alpmbd import __version__, provenance

    return {
        "alpmbd_version": __version__,
        "code_revision": provenance.code_revision(),
        "library_versions": provenance.library_versions(),
    }


def write_config(out: str | Path, payload: dict) -> Path:
    """Write ``out/config.json`` (atomically): ``payload`` plus a top-level ``"provenance"`` key.

    The ``"provenance"`` value is :func:`provenance_record`; a ``"provenance"`` key already in
    ``payload`` is replaced. Absolute paths are recorded relative to the checkout
    (:func:`alpmbd.provenance.portable_paths`). Returns the path written.
    """
    from alpmbd import io, provenance

    path = Path(out) / "config.json"
    io.write_json(path, {**provenance.portable_paths(payload), "provenance": provenance_record()})
    return path


# -- command line ------------------------------------------------------------------------
def new_run_dir(kind: str) -> Path:
    """A new run folder ``runs/<kind>-<YYYYmmdd-HHMMSS>`` (not created)."""
    import time

    return Path("runs") / f"{kind}-{time.strftime('%Y%m%d-%H%M%S')}"


def add_task_args(parser, task_help: str, option_help: str) -> None:
    """``--task NAME``, ``--task-option KEY=VALUE`` (repeatable, ``args.task_options``) and ``--import
    MODULE_OR_FILE`` (repeatable, ``args.imports``): a registered schedulable task and where outside ones live."""
    from alpmbd.tasks import registry

    parser.add_argument(
        "--task",
        default=None,
        help=f"a registered schedulable task ({', '.join(registry.task_names())}, or one --import registers); "
        f"{task_help}",
    )
    parser.add_argument(
        "--task-option",
        dest="task_options",
        action="append",
        default=None,
        metavar="KEY=VALUE",
        help=f"an option of a non-vehicle --task ({option_help})",
    )
    add_import_arg(parser, "outside tasks call register_task (and methods register_method)")


def add_import_arg(parser, what: str) -> None:
    """``--import MODULE_OR_FILE`` (repeatable, ``args.imports``): modules or ``.py`` files imported first, where
    ``what`` (e.g. ``"outside tasks call register_task"``); :func:`alpmbd.cli.main` imports them before it builds
    the parser, so that a method registered there has its ``--method`` choice and parameter flags."""
    parser.add_argument(
        "--import",
        dest="imports",
        action="append",
        default=None,
        metavar="MODULE_OR_FILE",
        help=f"import a module or .py file first, where {what} (repeatable)",
    )


def add_run_args(parser, kind: str) -> None:
    """The options every experiment subcommand has: ``--out DIR`` and ``--quiet``."""
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--out", default=None, metavar="DIR", help=f"output folder [runs/{kind}-<time>]")


def check_out_dir(path: str | Path, option: str = "--out") -> Path:
    """``path`` as a :class:`~pathlib.Path` if it can be an output folder (writes nothing).

    The folder itself may exist or not; what must not exist is a file at ``path`` or at
    one of its parents (a folder cannot be made there).

    Raises:
      InputError: ``path`` or one of its parents is an existing file (or not a folder).
    """
    path = Path(path)
    for candidate in (path, *path.parents):
        if candidate.exists() or candidate.is_symlink():
            if not candidate.is_dir():
                where = "" if candidate == path else f" (in {str(path)!r})"
                raise validation.InputError(
                    f"{option} must be a folder (existing or new), but {str(candidate)!r}{where} is an existing file."
                )
            break
    return path


def out_dir(args, kind: str) -> Path:
    """``--out`` as a path, or a new run folder for ``kind``; refuses an existing file (:func:`check_out_dir`)."""
    return check_out_dir(args.out if getattr(args, "out", None) else new_run_dir(kind))


# -- closed-loop episodes ------------------------------------------------------------------
def drive(
    task: MPCTask,
    control: Callable[[Any, Any, Any], tuple[Any, Any, Any]],
    key: Any,
    max_steps: int,
    record: Callable[[Any, Any, Any, Any], dict[str, Any]],
    state: Any = None,
    plan: Any = None,
    progress: Any = None,
) -> tuple[dict[str, np.ndarray], Any]:
    """One episode on the per-step (real-time) path, every control step timed after compile.

    At step ``t`` the key ``fold_in(key, t)`` is made before the clock starts (as a
    real-time loop would), ``u, plan, info = control(step_key, state, plan)`` is timed
    until ``u`` is ready, then the task steps (``jit`` of ``task.step``) and
    ``record(state_before, state_after, metrics, info)`` returns the step's values by
    name. The episode ends when ``state.done`` or after ``max_steps`` steps.

    Args:
      task: an :class:`~alpmbd.tasks.base.MPCTask`.
      control: one control step, e.g. an :class:`alpmbd.mpc.Controller` with its ``T``
        and schedule bound, or an :class:`alpmbd.adaptive.AdaptiveController`; returns
        the control ``(nu,)``, the next warm start ``(H, nu)`` and its step info.
      key: the episode's ``jax.random`` key.
      max_steps: step limit, >= 1.
      record: the values to keep of each step (plain Python numbers or arrays).
      state: the initial state (default ``task.reset()``).
      plan: the initial warm start (default ``control.initial_plan()``).
      progress: a ``tqdm`` bar advanced once per step, or None.

    Returns:
      ``(arrays, final_state)``: ``arrays[name]`` is ``np.asarray`` of the recorded
      values over the steps, plus ``latency_ms`` ``(steps,)``, milliseconds per control step.
    """
    import time

    import jax

    step = jax.jit(task.step)
    state = task.reset() if state is None else state
    plan = control.initial_plan() if plan is None else plan
    rows: dict[str, list] = {"latency_ms": []}
    for t in range(max_steps):
        step_key = jax.random.fold_in(key, t)  # made before the clock starts, as a real-time loop would
        start = time.perf_counter()
        u, plan, info = control(step_key, state, plan)
        jax.block_until_ready(u)
        rows["latency_ms"].append((time.perf_counter() - start) * 1e3)
        before = state
        state, metrics = step(state, u)
        for name, value in record(before, state, metrics, info).items():
            rows.setdefault(name, []).append(value)
        if progress is not None:
            progress.update(1)
        if bool(state.done):
            break
    return {name: np.asarray(values) for name, values in rows.items()}, state

"""Helpers every experiment shares: summary statistics, the drive loop, the plotting setup
(:func:`alpmbd.plotting.pyplot` and :func:`~alpmbd.plotting.save_figure`, re-exported here)
and the CLI's common options.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from alpmbd import validation
from alpmbd.plotting import pyplot, save_figure  # noqa: F401  (the experiments' plotting setup)
from alpmbd.tasks.base import MPCTask


def mean_std(values: Iterable[Any]) -> dict:
    """``{"mean", "std", "n"}`` of the values that are not None (population std); None fields when empty."""
    vals = [float(v) for v in values if v is not None]
    if not vals:
        return {"mean": None, "std": None, "n": 0}
    return {"mean": float(np.mean(vals)), "std": float(np.std(vals)), "n": len(vals)}


def student_t_coverage(t: float, df: int) -> float:
    """``P(|X| <= t)`` for ``X`` Student-t distributed with ``df >= 1`` (integer) degrees of freedom.

    The exact finite sums for integer ``df`` (Abramowitz and Stegun 26.7.3 and 26.7.4), with
    ``theta = atan(t / sqrt(df))``.
    """
    validation.check_int_at_least("df", df, 1)
    df = int(df)
    theta = math.atan(abs(float(t)) / math.sqrt(df))
    c2 = math.cos(theta) ** 2
    if df % 2:  # odd: (2 / pi) (theta + sin cos (1 + 2/3 cos^2 + 2*4/(3*5) cos^4 + ...)), no sum for df = 1
        term, total = 1.0, 0.0
        for k in range(1, (df - 1) // 2 + 1):
            total += term
            term *= c2 * (2 * k) / (2 * k + 1)
        return 2.0 / math.pi * (theta + math.sin(theta) * math.cos(theta) * total)
    term, total = 1.0, 0.0  # even: sin (1 + 1/2 cos^2 + 1*3/(2*4) cos^4 + ...)
    for k in range(1, df // 2 + 1):
        total += term
        term *= c2 * (2 * k - 1) / (2 * k)
    return math.sin(theta) * total


def student_t_quantile(level: float, df: int) -> float:
    """The half-width ``t`` of the two-sided ``level`` interval of Student's t: ``P(|X| <= t) = level``.

    E.g. 12.71 for ``df = 1``, 4.30 for ``df = 2`` at ``level = 0.95``; found by bisection to
    ``1e-12`` relative.

    Raises:
      InputError: for ``level`` outside ``(0, 1)`` or ``df < 1``.
    """
    level = float(level)
    if not 0.0 < level < 1.0:
        raise validation.InputError(f"level must be in (0, 1), got {level}.")
    validation.check_int_at_least("df", df, 1)
    lo, hi = 0.0, 1.0
    while student_t_coverage(hi, df) < level:
        hi *= 2.0
    while hi - lo > 1e-12 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if student_t_coverage(mid, df) < level else (lo, mid)
    return 0.5 * (lo + hi)


def t_interval(values: Iterable[Any], level: float = 0.95) -> dict:
    """``{"mean", "low", "high", "n"}``: the mean of the values that are not None and its Student-t interval.

    The ``level`` interval ``mean +- t sd / sqrt(n)`` with ``n - 1`` degrees of freedom and the
    sample std (``ddof = 1``): exact for normal values, and the right width for few of them
    (e.g. paired differences over 3 to 5 seeds, where the normal ``1.96`` is too narrow).
    With fewer than two values ``low`` and ``high`` are None.
    """
    vals = np.asarray([float(v) for v in values if v is not None], np.float64)
    if vals.size == 0:
        return {"mean": None, "low": None, "high": None, "n": 0}
    mean = float(vals.mean())
    if vals.size < 2:
        return {"mean": mean, "low": None, "high": None, "n": 1}
    half = student_t_quantile(level, vals.size - 1) * float(vals.std(ddof=1)) / math.sqrt(vals.size)
    return {"mean": mean, "low": mean - half, "high": mean + half, "n": int(vals.size)}


def format_interval(d: dict, fmt: str = ".2f", prefix: str = "") -> str:
    """``mean [low, high]`` of a :func:`t_interval` result (``prefix`` before the bounds, e.g. ``"95% CI "``);
    ``mean`` alone below two values, ``n/a`` without any."""
    if d["mean"] is None:
        return "n/a"
    if d["low"] is None:
        return format(d["mean"], fmt)
    return f"{d['mean']:{fmt}} [{prefix}{d['low']:{fmt}}, {d['high']:{fmt}}]"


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


def json_float(x: Any) -> float | None:
    """``float(x)``, or None when it is not finite (JSON has no NaN)."""
    x = float(x)
    return x if math.isfinite(x) else None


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

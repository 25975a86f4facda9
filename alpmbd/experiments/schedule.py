"""``alpmbd schedule``: a VP or LP schedule's proposal std at every level ``0 .. T-1``.

No run folder: :func:`run` only computes, the command prints :func:`format_summary` (or
the payload as one JSON line with ``--json``) to stdout, and ``--plot FILE`` also saves a
figure of the stds (:func:`plot`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from alpmbd import schedules, validation
from alpmbd.experiments import command, common
from alpmbd.experiments.config_args import option

KINDS = ("vp", "lp")
"""Schedules the command shows."""


@dataclasses.dataclass(frozen=True)
class ScheduleConfig:
    """Which schedule to show (the fields are ``alpmbd schedule``'s arguments, declared with
    :func:`~alpmbd.experiments.config_args.option`).

    Attributes:
      kind: ``"vp"`` or ``"lp"``.
      T: number of noise levels, clean level included, >= 2.
      beta0, beta1: VP's first and last beta in (0, 1); None = the defaults
        (``schedules.DEFAULT_BETA0``, ``DEFAULT_BETA1``); VP only.
      sigma_max: LP's top std > 0; None = ``schedules.DEFAULT_SIGMA_MAX``; LP only.
    """

    kind: str = option(dataclasses.MISSING, None, flag="kind", choices=KINDS)
    T: int = option(dataclasses.MISSING, "number of noise levels, clean level included (>= 2)")
    beta0: float | None = option(None, "VP first beta in (0, 1)", shown=str(schedules.DEFAULT_BETA0))
    beta1: float | None = option(None, "VP last beta in (0, 1)", shown=str(schedules.DEFAULT_BETA1))
    sigma_max: float | None = option(None, "LP max std > 0", shown=str(schedules.DEFAULT_SIGMA_MAX))

    def __post_init__(self) -> None:
        validation.check_choice("kind", self.kind, KINDS)
        if self.kind == "vp" and self.sigma_max is not None:
            raise validation.InputError("--sigma-max applies to the lp schedule, not vp.")
        if self.kind == "lp" and (self.beta0 is not None or self.beta1 is not None):
            raise validation.InputError("--beta0/--beta1 apply to the vp schedule, not lp.")
        self.schedule()  # checks the parameters
        validation.check_int_at_least("T", self.T, 2)
        schedules.check_float32(self.schedule(), self.T)  # every std finite in float32 (so valid JSON)

    def schedule(self) -> schedules.Schedule:
        """The schedule, defaults filled in (its parameters checked)."""
        if self.kind == "vp":
            return schedules.make_schedule(
                "vp",
                beta0=schedules.DEFAULT_BETA0 if self.beta0 is None else self.beta0,
                beta1=schedules.DEFAULT_BETA1 if self.beta1 is None else self.beta1,
            )
        sigma_max = schedules.DEFAULT_SIGMA_MAX if self.sigma_max is None else self.sigma_max
        return schedules.make_schedule("lp", sigma_max=sigma_max)


COMMAND = "schedule"
"""The ``alpmbd`` subcommand this module registers."""
Config = ScheduleConfig


def run(config: ScheduleConfig, out: str | Path | None = None, progress: bool = True) -> dict:
    """The payload ``{"kind", "T", "std": [level 0 .. T-1], then beta0, beta1 (VP) or sigma_max (LP)}``.

    ``std`` has length ``T``; level 0 (the clean level) is 0 and never sampled. With
    ``out``, :func:`plot` writes the stds there (a figure file, e.g. ``.png``; checked by
    :func:`plot_path` before anything is computed);
    ``progress`` is unused (the computation is instant).
    """
    if out is not None:
        plot_path(out)
    schedule = config.schedule()
    std = schedule.stds(config.T)
    payload: dict = {"kind": config.kind, "T": config.T, "std": [float(s) for s in std]}
    if config.kind == "vp":
        payload.update(beta0=float(schedule.beta0), beta1=float(schedule.beta1))
    else:
        payload.update(sigma_max=float(schedule.sigma_max))
    if out is not None:
        plot(payload, out)
    return payload


def format_summary(payload: dict) -> str:
    """A header with the parameters, then one line per level with its std."""
    params = ", ".join(f"{k}={v:g}" for k, v in payload.items() if k not in ("kind", "T", "std"))
    lines = [f"{payload['kind'].upper()} schedule, T={payload['T']} ({params}): proposal std per level"]
    for level, s in enumerate(payload["std"]):
        note = "  (clean level, never sampled)" if level == 0 else ""
        lines.append(f"  level {level:4d}: {s:.6g}{note}")
    return "\n".join(lines)


def plot_path(path: str | Path) -> Path:
    """The file :func:`plot` writes for ``path``: ``path`` itself, or ``path.png`` when it has no suffix.

    Writes nothing; checks the format (matplotlib's file types, e.g. ``.png``, ``.pdf``,
    ``.svg``) and that the file is not an existing folder.

    Raises:
      InputError: an unknown suffix, an existing folder, or matplotlib missing.
    """
    path = Path(path)
    if not path.suffix:
        path = path.with_name(path.name + ".png")
    try:
        from matplotlib.backend_bases import FigureCanvasBase
    except ImportError:
        raise validation.InputError(
            "--plot needs matplotlib, which is not installed (pip install 'alpmbd[plots]')."
        ) from None
    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    fmt = path.suffix[1:].lower()
    if fmt not in formats:
        raise validation.InputError(
            f"--plot must end in one of {', '.join('.' + f for f in formats)} (or have no suffix, for .png), "
            f"got {str(path)!r}."
        )
    if path.is_dir():
        raise validation.InputError(f"--plot must name a file, but {str(path)!r} is an existing folder.")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise validation.InputError(f"--plot must name a file in a folder, but {str(parent)!r} is a file.")
            break
    return path


def plot(payload: dict, path: str | Path) -> Path:
    """Save the std per level as a figure at ``path`` (``.png`` appended when it has no suffix, see
    :func:`plot_path`); returns the path written."""
    path = plot_path(path)
    plt = common.pyplot()
    std = np.asarray(payload["std"])
    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.plot(range(len(std)), std, "o-")
    ax.set_xlabel("level i")
    ax.set_ylabel("proposal std sigma_i")
    ax.set_title(f"{payload['kind'].upper()} schedule, T = {payload['T']}")
    fig.tight_layout()
    return common.save_figure(fig, path)


def _cmd(args: argparse.Namespace) -> int:
    config = command.config_from_args(__name__, args)
    target = plot_path(args.plot) if args.plot else None  # checked before anything is printed or written
    payload = run(config)
    print(json.dumps(payload, allow_nan=False) if args.json else format_summary(payload))
    if target is not None:
        written = plot(payload, target)
        if not args.json:
            print(f"plot: {written}")
    return 0


def _arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help='print {"kind", "T", "std": [level 0 .. T-1]}')
    p.add_argument(
        "--plot", default=None, metavar="FILE", help="also save a plot of the stds (.png, .pdf, .svg...; none: .png)"
    )


def add_subcommand(subparsers) -> None:
    """Register ``alpmbd schedule {vp,lp} --T N [--beta0 --beta1 | --sigma-max] [--json] [--plot FILE]``: its
    parser through :func:`alpmbd.experiments.command.add_command`, its own handler (no run folder; it prints)."""
    command.add_command(
        subparsers,
        __name__,
        help="print a schedule's proposal std per level (0 .. T-1)",
        description="Print the VP or LP schedule's proposal std per level (0 .. T-1) as a table or JSON; "
        "with --plot, also save a plot of it (nothing else is written).",
        arguments=_arguments,
        handler=_cmd,
        run_args=False,
    )

"""``alpmbd demo``: the README's demo, the shipped ALP-MBD policy on the S and the oval track.

Runs Table II (:mod:`alpmbd.experiments.table2`: VP-MBD, LP-MBD and ALP-MBD with the
shipped policy on the S track, a few seeds) into ``out/table2``, then the same policy on
the unseen oval track (:mod:`alpmbd.experiments.generalization`) into ``out/generalize``;
each writes its own files there.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from alpmbd import validation
from alpmbd.experiments import command, generalization, table2


@dataclasses.dataclass(frozen=True)
class DemoConfig:
    """The demo's budget.

    Attributes:
      seeds: Table II episodes per method, >= 1 (the oval-track run uses its default, 1).
    """

    seeds: int = 2

    def __post_init__(self) -> None:
        validation.check_int_at_least("seeds", self.seeds, 1)


COMMAND = "demo"
"""The ``alpmbd`` subcommand this module registers."""
Config = DemoConfig


def header(config: DemoConfig) -> str:
    """The line printed before the runs start."""
    return f"alpmbd demo: ALP-MBD (shipped policy) vs VP-MBD and LP-MBD on the S track, {config.seeds} seeds\n"


def run(config: DemoConfig, out: str | Path, progress: bool = True) -> dict:
    """Table II into ``out/table2``, then generalization into ``out/generalize``.

    Returns ``{"table2": <table2 payload>, "generalization": <generalization payload>}``,
    the payloads the two runs wrote.
    """
    out = Path(out)
    t2 = table2.run(table2.Table2Config(seeds=config.seeds), out / "table2", progress=progress)
    gen = generalization.run(generalization.GeneralizationConfig(), out / "generalize", progress=progress)
    return {"table2": t2, "generalization": gen}


def format_summary(payload: dict) -> str:
    """Table II's summary, then the oval-track analysis."""
    return "\n".join(
        [
            table2.format_summary(payload["table2"]),
            "the same policy on the unseen oval track:",
            generalization.format_summary(payload["generalization"]),
        ]
    )


def add_subcommand(subparsers) -> None:
    """Register ``alpmbd demo`` (``--quiet``, ``--out``) through :func:`alpmbd.experiments.command.add_command`:
    :func:`header`, the run, its summary, then the tables' and figures' paths."""
    command.add_command(
        subparsers,
        __name__,
        help="the README's demo: ALP-MBD with the shipped policy on the S and oval tracks",
        description="Run the README's demo: Table II (VP-, LP- and ALP-MBD on the S track) and the generalization "
        "run (the shipped ALP policy on the oval track), each written into its own subfolder of --out.",
        outputs=(
            ("", ()),
            ("results", ("table2/table2.md", "table2/table2.json")),
            ("figures", ("table2/table2.png", "generalize/generalization.png")),
        ),
        header=header,
    )

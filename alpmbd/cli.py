"""The ``alpmbd`` command line: one entry point, one subcommand per job.

Every subcommand is registered by its experiment module's ``add_subcommand`` (the
modules of :data:`alpmbd.experiments.EXPERIMENTS`, in that order). Bad input ends with
one sentence on stderr and exit status 2 (no traceback); Ctrl-C with status 130.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable, Sequence

from alpmbd import __version__, validation
from alpmbd.experiments import EXPERIMENTS


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``alpmbd`` (exposed for tests and docs)."""
    parser = argparse.ArgumentParser(
        prog="alpmbd",
        description="Adaptive Linear Path Model-Based Diffusion: the paper's experiments, one subcommand each.",
    )
    parser.add_argument("--version", action="version", version=f"alpmbd {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for name in EXPERIMENTS:
        importlib.import_module(f"alpmbd.experiments.{name}").add_subcommand(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (2 for bad input, 130 when interrupted)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except validation.InputError as err:
        print(f"alpmbd {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"alpmbd {args.command}: interrupted; results written so far are kept.", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

"""The ``alpmbd`` command line: one entry point, one subcommand per job.

Every subcommand is registered by its experiment module's ``add_subcommand`` (the
modules of :data:`alpmbd.experiments.EXPERIMENTS`, in that order). Exit statuses, each
failure being one sentence on stderr (no traceback):

* 0: done;
* 1: an operating-system error while the command ran (a folder it may not write, a
  full disk, a file that vanished...): the input was fine but the machine refused.
  Every file is written atomically (:mod:`alpmbd.io`), so none is left half-written;
* 2: bad input (:class:`~alpmbd.validation.InputError`), found before anything is written;
* 130: interrupted (Ctrl-C); files written so far are kept.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from alpmbd import __version__, validation
from alpmbd.experiments import EXPERIMENTS

EXIT_OS_ERROR = 1
"""Exit status of an operating-system error (:class:`OSError`) while a command runs."""
EXIT_BAD_INPUT = 2
"""Exit status of bad input (:class:`~alpmbd.validation.InputError`)."""

_TEMPORARY = re.compile(r"^\.(?P<name>.+)\.tmp-\d+$")
"""The name :func:`alpmbd.io.atomic_write` gives its temporary file beside the target."""


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _shown_path(filename: object) -> str:
    """An ``OSError``'s file name, with the target in place of :mod:`alpmbd.io`'s temporary file."""
    path = Path(os.fsdecode(filename)) if isinstance(filename, str | bytes | os.PathLike) else Path(str(filename))
    match = _TEMPORARY.match(path.name)
    return str(path.with_name(match["name"]) if match else path)


def describe_os_error(err: OSError) -> str:
    """One sentence for ``err``: the file and the reason, e.g. ``cannot write out/a.json: Permission denied.``."""
    reason = (err.strerror or str(err) or type(err).__name__).rstrip(".")
    if err.filename is None:
        return f"{reason} ({type(err).__name__})."
    where = _shown_path(err.filename)
    if err.filename2 is not None and _shown_path(err.filename2) != where:
        where += f" or {_shown_path(err.filename2)}"
    return f"cannot write or read {where}: {reason}."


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


def plugin_imports(argv: Sequence[str]) -> list[str]:
    """The values of ``--import X`` / ``--import=X`` in ``argv``, in order."""
    found = []
    for i, arg in enumerate(argv):
        if arg == "--import" and i + 1 < len(argv):
            found.append(argv[i + 1])
        elif arg.startswith("--import="):
            found.append(arg.partition("=")[2])
    return found


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 done, 1 an OS error, 2 bad input, 130 interrupted).

    The modules and files of ``--import`` are imported before the parser is built, so that the methods
    and tasks they register are choices of ``--method`` and ``--task`` and their parameters have flags.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        from alpmbd.tasks import registry

        for target in plugin_imports(argv):
            registry.import_plugin(target)
        parser = build_parser()
    except validation.InputError as err:
        print(f"alpmbd: error: {_one_line(str(err))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except validation.InputError as err:
        print(f"alpmbd {args.command}: error: {_one_line(str(err))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as err:
        print(f"alpmbd {args.command}: error: {_one_line(describe_os_error(err))}", file=sys.stderr)
        return EXIT_OS_ERROR
    except KeyboardInterrupt:
        print(f"alpmbd {args.command}: interrupted; results written so far are kept.", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

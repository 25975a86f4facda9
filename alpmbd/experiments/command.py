"""The shared command runner: a command's subparser from its Config, and the handler most commands share.

:func:`add_command` registers an experiment module's ``alpmbd`` subcommand: its options are the
:func:`~alpmbd.experiments.config_args.option` fields of the module's ``Config``, then any ``arguments`` the
command adds itself (positional arguments, mutually exclusive groups, presets such as ``--quick``), then the
common ``--quiet`` and ``--out`` (:func:`alpmbd.experiments.common.add_run_args`), and, for a command whose units
may run on a cluster, ``--executor`` (:mod:`alpmbd.experiments.executor`). Its handler,
:func:`run_command` unless the command gives its own, builds the config, makes the output folder, runs the
module's ``run``, prints its ``format_summary`` and the paths of the files it wrote, and returns 0::

    def add_subcommand(subparsers) -> None:
        command.add_command(
            subparsers,
            __name__,
            help="...",
            description="...",
            outputs=(("results", ("table2.json", "table2.md")), ("figure", ("table2.png",))),
        )

Bad input raises :class:`~alpmbd.validation.InputError` (from the config's ``__post_init__`` or a hook), which
:func:`alpmbd.cli.main` prints as one sentence with exit status 2.
"""

from __future__ import annotations

import argparse
import functools
import importlib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from alpmbd.experiments import common
from alpmbd.experiments import executor as executor_lib
from alpmbd.experiments.config_args import add_config_args, config_kwargs

Outputs = Sequence[tuple[str, Sequence[str]]]
"""What a command prints after its summary: ``(label, paths)`` lines, each path relative to the output folder
(``("figure", ("a.png",))`` prints ``figure:  OUT/a.png``); an entry with no paths prints an empty line."""


def config_from_args(module: str, args: argparse.Namespace) -> Any:
    """``module.Config`` built from its :func:`~alpmbd.experiments.config_args.option` fields as parsed into
    ``args`` (the other fields at their defaults); its ``__post_init__`` validates it."""
    cls = importlib.import_module(module).Config
    return cls(**config_kwargs(cls, args))


def output_lines(out: Path, outputs: Outputs) -> str:
    """The lines of ``outputs`` under ``out``: ``label:`` padded to 8 characters, then the paths, comma-separated."""
    return "\n".join(
        f"{label + ':':<8} {', '.join(str(out / p) for p in paths)}" if paths else "" for label, paths in outputs
    )


def run_command(
    args: argparse.Namespace,
    *,
    module: str,
    name: str,
    outputs: Outputs = (),
    make_config: Callable[[argparse.Namespace], Any] | None = None,
    header: Callable[[Any], str] | None = None,
    executor: bool = False,
) -> int:
    """The shared handler: the config (``make_config(args)``, else :func:`config_from_args`), the output folder
    (``--out`` or a new ``runs/<name>-<time>``, :func:`alpmbd.experiments.common.out_dir`), ``header(config)``
    printed first if given, then ``module.run(config, out, progress=not args.quiet)``, its ``format_summary``
    and :func:`output_lines`; returns 0. With ``executor``, ``run`` also gets ``executor=``, the
    :class:`~alpmbd.experiments.executor.ExecutorConfig` of ``--executor``/``--address``/``--cores-per-unit``.

    The module's ``Config``, ``run`` and ``format_summary`` are looked up when the command runs.

    Raises:
      InputError: bad input (a config field, ``--out`` an existing file, or whatever ``run`` refuses).
    """
    config = make_config(args) if make_config is not None else config_from_args(module, args)
    extra = {"executor": executor_lib.executor_from_args(args)} if executor else {}
    out = common.out_dir(args, name)
    if header is not None:
        print(header(config))
    mod = importlib.import_module(module)
    payload = mod.run(config, out, progress=not getattr(args, "quiet", False), **extra)
    print(mod.format_summary(payload))
    if outputs:
        print(output_lines(out, outputs))
    return 0


def add_command(
    subparsers: Any,
    module: str,
    *,
    help: str,  # noqa: A002  (argparse's name)
    description: str,
    outputs: Outputs = (),
    arguments: Callable[[argparse.ArgumentParser], None] | None = None,
    make_config: Callable[[argparse.Namespace], Any] | None = None,
    header: Callable[[Any], str] | None = None,
    handler: Callable[[argparse.Namespace], int] | None = None,
    run_args: bool = True,
    executor: bool = False,
) -> argparse.ArgumentParser:
    """Register the subcommand ``module.COMMAND`` of experiment module ``module`` (its ``__name__``).

    Args:
      subparsers: what ``ArgumentParser.add_subparsers`` returned.
      module: the experiment module's name, e.g. ``"alpmbd.experiments.table2"``.
      help, description: the subcommand's line in ``alpmbd --help`` and its ``--help`` text.
      outputs: the files printed after the summary (:data:`Outputs`).
      arguments: adds the command's own arguments, after its config's options.
      make_config: the config from the parsed arguments (default :func:`config_from_args`), e.g. a preset
        that the options override; it raises InputError on bad input.
      header: the text printed before the run starts, from the config.
      handler: the command's own handler in place of :func:`run_command` (it returns the exit status).
      run_args: add ``--quiet`` and ``--out``.
      executor: the command's units may run on a cluster: add ``--executor``, ``--address`` and
        ``--cores-per-unit`` (:mod:`alpmbd.experiments.executor`) and hand ``run`` the executor.

    Returns:
      The subcommand's parser.
    """
    mod = importlib.import_module(module)
    name = mod.COMMAND
    parser = subparsers.add_parser(name, help=help, description=description)
    add_config_args(parser, mod.Config)
    if arguments is not None:
        arguments(parser)
    if executor:
        executor_lib.add_executor_args(parser)
    if run_args:
        common.add_run_args(parser, name)
    if handler is None:
        handler = functools.partial(
            run_command,
            module=module,
            name=name,
            outputs=tuple(outputs),
            make_config=make_config,
            header=header,
            executor=executor,
        )
    parser.set_defaults(func=handler)
    return parser

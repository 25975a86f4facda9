"""A command's options from its Config dataclass: one place for a setting's name, type, default and help.

A field declared with :func:`option` is one ``--<field>`` option of the command (``_`` written ``-``,
or the ``flag`` given), of the field's type (``int``, ``float``, ``str``; a ``bool`` is a switch that
turns it on), with the field's default and ``help`` (the default appended); ``choices`` (a sequence,
or a function returning one, read when the parser is built) limits its values. The config's own
``__post_init__`` stays the validation. ``metavar`` names the value in the help; ``shown`` is the text the help
shows as the default (e.g. ``"the shipped one"`` for a long path): the parser's default is then None and an
option not given leaves the field at its default. A field with no default (``option(dataclasses.MISSING, ...)``)
is a required option, or a positional argument where ``flag`` has no leading ``-``.
:func:`add_config_args` adds the options to a parser and :func:`config_kwargs` reads them back as the config's
keyword arguments::

    @dataclasses.dataclass(frozen=True)
    class Config:
        seeds: int = option(5, "episodes, >= 1")
        num_samples: int = option(100, "samples per level N >= 1", flag="--samples")

    add_config_args(parser, Config)
    config = Config(**config_kwargs(Config, parser.parse_args()))
"""

from __future__ import annotations

import argparse
import dataclasses
import types
import typing
from collections.abc import Callable, Sequence
from typing import Any


def option(
    default: Any,
    help: str | None,  # noqa: A002  (argparse's name)
    *,
    flag: str | None = None,
    choices: Sequence[str] | Callable[[], Sequence[str]] | None = None,
    metavar: str | None = None,
    shown: str | None = None,
) -> Any:
    """A dataclass field with ``default`` (``dataclasses.MISSING``: none, a required option) that is a
    command-line option (see the module docstring)."""
    metadata = {"help": help, "flag": flag, "choices": choices, "metavar": metavar, "shown": shown}
    return dataclasses.field(default=default, metadata=metadata)


def option_fields(cls: type) -> tuple[dataclasses.Field, ...]:
    """The fields of dataclass ``cls`` declared with :func:`option`, in field order."""
    return tuple(f for f in dataclasses.fields(cls) if "help" in f.metadata)


def flag_of(f: dataclasses.Field) -> str:
    """The option of field ``f``: its ``flag``, else ``--<name>`` with ``-`` for ``_``."""
    return f.metadata.get("flag") or "--" + f.name.replace("_", "-")


def dest_of(f: dataclasses.Field) -> str:
    """Where argparse keeps field ``f``'s value: its flag without the dashes, ``_`` for ``-``."""
    return flag_of(f).lstrip("-").replace("-", "_")


def _base_type(hint: Any) -> Any:
    """``int`` of ``int`` or ``int | None``."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        return args[0] if len(args) == 1 else str
    return hint


def add_config_args(parser: argparse.ArgumentParser, cls: type) -> None:
    """One option per :func:`option` field of ``cls`` (type, default, help and choices from the field)."""
    hints = typing.get_type_hints(cls)
    for f in option_fields(cls):
        kind = _base_type(hints[f.name])
        choices = f.metadata.get("choices")
        choices = choices() if callable(choices) else choices
        help_text = f.metadata["help"]
        if kind is bool:
            if f.default is not False:
                raise TypeError(f"{cls.__name__}.{f.name}: a bool option is a switch, so its default must be False.")
            parser.add_argument(flag_of(f), dest=dest_of(f), action="store_true", help=help_text)
            continue
        settings: dict[str, Any] = {
            "type": kind if kind in (int, float, str) else str,
            "choices": None if choices is None else tuple(choices),
        }
        if f.metadata.get("metavar"):
            settings["metavar"] = f.metadata["metavar"]
        if f.default is dataclasses.MISSING:  # required: a positional argument, or an option that must be given
            if flag_of(f).startswith("-"):
                settings.update(dest=dest_of(f), required=True)
            parser.add_argument(flag_of(f), help=help_text, **settings)
            continue
        shown = f.metadata.get("shown")
        parser.add_argument(
            flag_of(f),
            dest=dest_of(f),
            default=None if shown is not None else f.default,
            help=f"{help_text} [{f.default if shown is None else shown}]",
            **settings,
        )


def config_kwargs(cls: type, args: argparse.Namespace) -> dict[str, Any]:
    """``{field: value}`` of the :func:`option` fields of ``cls`` as parsed into ``args`` (a field with ``shown``
    whose option was not given is left out, so it keeps its default)."""
    values = {f.name: getattr(args, dest_of(f)) for f in option_fields(cls)}
    return {
        f.name: values[f.name]
        for f in option_fields(cls)
        if not (values[f.name] is None and f.metadata.get("shown") is not None)
    }

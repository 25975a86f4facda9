"""A method's command-line flags come from its :attr:`~alpmbd.methods.MethodSpec.params`.

Every command that takes a method (``evaluate``, ``vehicle``, ``table1``) calls
:func:`add_method_args`: one ``--<param>`` flag (``_`` written ``-``, default None) per parameter
name of the registered methods, one flag for a name several methods share (``--sigma`` of MPPI and
CEM). :func:`given_params` reads back the flags given, and :func:`check_params` refuses, in one
sentence, a parameter given for a method that does not have it. A method registered before the
parser is built (by a module ``--import`` names: :func:`alpmbd.cli.main` imports those first) gets
its flags in every such command, with nothing else edited.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from alpmbd import methods, validation


def flag(name: str) -> str:
    """The flag of parameter ``name``: ``sigma_max`` -> ``--sigma-max``."""
    return "--" + name.replace("_", "-")


def param_owners() -> dict[str, tuple[methods.MethodSpec, ...]]:
    """``{parameter name: the registered methods that have it}``, in registry order."""
    owners: dict[str, list[methods.MethodSpec]] = {}
    for spec in methods.METHOD_SPECS.values():
        for p in spec.params:
            owners.setdefault(p.name, []).append(spec)
    return {name: tuple(specs) for name, specs in owners.items()}


def param_names() -> tuple[str, ...]:
    """Every parameter name of the registered methods, in registry order (each once)."""
    return tuple(param_owners())


def _help(name: str, specs: Sequence[methods.MethodSpec]) -> str:
    params = [next(p for p in s.params if p.name == name) for s in specs]
    defaults = {p.default for p in params}
    default = (
        f"{params[0].default:g}"
        if len(defaults) == 1
        else ", ".join(f"{s.name} {p.default:g}" for s, p in zip(specs, params, strict=True))
    )
    which = ("methods " if len(specs) > 1 else "method ") + ", ".join(s.name for s in specs)
    return f"{params[0].help} ({which}) [{default}]"


def add_method_args(parser: argparse.ArgumentParser) -> None:
    """One ``--<param>`` flag (float, default None, ``args.<param>``) per parameter of every registered method.

    Raises:
      InputError: a parameter whose flag is already an option of ``parser`` (rename the parameter).
    """
    taken = {s for action in parser._actions for s in action.option_strings}
    for name, specs in param_owners().items():
        if flag(name) in taken:
            raise validation.InputError(
                f"parameter {name!r} of method {specs[0].name} clashes with the option {flag(name)} of "
                f"{parser.prog}; give the parameter another name."
            )
        parser.add_argument(flag(name), dest=name, type=float, default=None, metavar="X", help=_help(name, specs))


def given_params(args: argparse.Namespace) -> dict[str, float]:
    """``{parameter: value}`` of the method flags given (not None), in registry order."""
    return {name: getattr(args, name) for name in param_names() if getattr(args, name, None) is not None}


def _owners_text(name: str) -> str:
    owners = param_owners().get(name, ())
    return " or ".join(s.name for s in owners)


def check_params(params: Mapping[str, Any], selected: Iterable[str], option: str = "--method") -> None:
    """Refuse, in one sentence, a parameter that none of the ``selected`` methods has.

    E.g. ``--sigma-max applies to --method lp, not vp.``; a name no registered method has is
    refused naming the parameters the selected methods take.

    Raises:
      InputError: as above, or a selected method that is not registered.
    """
    selected = tuple(selected)
    specs = [methods.get_spec(m) for m in selected]
    own = {p.name for s in specs for p in s.params}
    for name in params:
        if name in own:
            continue
        owners = _owners_text(name)
        if owners:
            raise validation.InputError(f"{flag(name)} applies to {option} {owners}, not {', '.join(selected)}.")
        allowed = ", ".join(flag(n) for n in sorted(own)) or "none"
        raise validation.InputError(
            f"no registered method has a parameter {name!r}; {option} {', '.join(selected)} takes {allowed}."
        )


def split_params(
    params: Mapping[str, Any], fields: Iterable[str]
) -> tuple[dict[str, Any], tuple[tuple[str, Any], ...]]:
    """``(the parameters named like one of a config's ``fields``, the others as sorted pairs)``.

    A config keeps the built-in parameters as fields of their own (so its recorded form does not
    change) and every other method parameter in one ``params`` field of ``(name, value)`` pairs.
    """
    fields = set(fields)
    named = {k: v for k, v in params.items() if k in fields}
    return named, tuple(sorted((k, v) for k, v in params.items() if k not in fields))


def normalize_pairs(params: Any, fields: Iterable[str], what: str = "params") -> tuple[tuple[str, float], ...]:
    """``params`` (a mapping or ``(name, value)`` pairs) as sorted pairs of floats; refuses a name of ``fields``
    (those have a field of their own) in one sentence."""
    pairs = dict(params.items() if isinstance(params, Mapping) else params)
    clash = sorted(set(pairs) & set(fields))
    if clash:
        raise validation.InputError(f"{clash[0]} has a field of its own; give it as {clash[0]}=..., not in {what}.")
    out = []
    for k, v in sorted(pairs.items()):
        try:
            out.append((str(k), float(v)))
        except (TypeError, ValueError):
            raise validation.InputError(f"method parameter {k!r} must be a number, got {v!r}.") from None
    return tuple(out)

"""The registry of schedulable tasks: what ``alpmbd train --task NAME`` trains a scheduler on.

A task is registered under a name with a factory and the frozen dataclass of its options
(field names, types and defaults: what ``--task-option KEY=VALUE`` may set)::

    from alpmbd.tasks.registry import register_task
    register_task("park", ParkTask, options=ParkTask, description="a point mass parking at the origin")

The factory takes the options instance's fields as keyword arguments and returns a
:class:`~alpmbd.tasks.base.SchedulableTask`. Outside code registers its tasks at import;
``alpmbd train --import MODULE_OR_FILE`` imports it first (and a resumed run again).
Built in: ``vehicle`` (its options are ``alpmbd train``'s vehicle flags,
:class:`VehicleOptions`), ``point-gate`` (:class:`~alpmbd.tasks.point_gate.PointGateTask`) and
``traffic`` (:class:`~alpmbd.tasks.traffic.sets.TrafficOptions`).
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import re
import sys
import typing
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from alpmbd import validation

NAME_PATTERN = re.compile(r"^[a-z][a-z0-9-]{0,39}$")
"""A task name: lower-case letters, digits and dashes, starting with a letter, at most 40 characters."""

VEHICLE = "vehicle"
"""The vehicle task's name (the default of ``alpmbd train``)."""


@dataclasses.dataclass(frozen=True)
class TaskEntry:
    """A registered task: ``factory(**dataclasses.asdict(options(...)))`` builds it."""

    name: str
    factory: Callable[..., Any]
    options: type | None
    description: str = ""


_TASKS: dict[str, TaskEntry] = {}
_BUILTINS_LOADED = False


def register_task(
    name: str, factory: Callable[..., Any], options: type | None = None, description: str = "", replace: bool = False
) -> None:
    """Register a schedulable task under ``name``.

    Args:
      name: matches :data:`NAME_PATTERN`.
      factory: ``factory(**options) -> SchedulableTask``.
      options: a dataclass whose fields (each with a default) are the task's options; None: none.
      description: one line for ``--help`` and errors.
      replace: allow replacing an earlier registration of ``name``.

    Raises:
      InputError: a bad name, a name taken (without ``replace``), options that are not a dataclass
        with defaults, or a factory that is not callable.
    """
    _builtins()
    if not isinstance(name, str) or not NAME_PATTERN.match(name):
        raise validation.InputError(
            f"task name {name!r} is not allowed; use lower-case letters, digits and dashes, starting with a letter."
        )
    if name in _TASKS and not replace:
        raise validation.InputError(f"task {name!r} is already registered; pass replace=True to replace it.")
    if not callable(factory):
        raise validation.InputError(f"the factory of task {name!r} must be callable, got {factory!r}.")
    if options is not None:
        if not dataclasses.is_dataclass(options) or not isinstance(options, type):
            raise validation.InputError(f"the options of task {name!r} must be a dataclass type, got {options!r}.")
        missing = [f.name for f in _option_fields(options) if _no_default(f)]
        if missing:
            raise validation.InputError(f"every option of task {name!r} needs a default; {missing} have none.")
    _TASKS[name] = TaskEntry(name, factory, options, description)


def task_names() -> tuple[str, ...]:
    """The registered names, sorted."""
    _builtins()
    return tuple(sorted(_TASKS))


def get_task(name: str) -> TaskEntry:
    """The entry of ``name``; InputError naming the registered tasks otherwise."""
    _builtins()
    if name not in _TASKS:
        raise validation.InputError(
            f"unknown task {name!r}; registered: {', '.join(task_names())} "
            "(register your own with alpmbd.tasks.registry.register_task and --import)."
        )
    return _TASKS[name]


def option_names(name: str) -> tuple[str, ...]:
    """The option fields of task ``name``."""
    entry = get_task(name)
    return () if entry.options is None else tuple(f.name for f in _option_fields(entry.options))


def parse_option(text: str) -> tuple[str, str]:
    """``"KEY=VALUE"`` -> ``(KEY, VALUE)`` (the value still text; :func:`task_options` converts it)."""
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise validation.InputError(f"--task-option {text!r} is not KEY=VALUE.")
    return key.strip().replace("-", "_"), value.strip()


def task_options(name: str, given: Mapping[str, Any]) -> Any:
    """The options instance of task ``name`` from ``given`` (text values converted by the field's type).

    Raises:
      InputError: an option the task does not declare (naming those it does), a value of the wrong type,
        or what the options' own checks refuse.
    """
    entry = get_task(name)
    if entry.options is None:
        if given:
            raise validation.InputError(f"task {name!r} takes no options, got {sorted(given)}.")
        return None
    fields = {f.name: f for f in _option_fields(entry.options)}
    unknown = sorted(set(given) - set(fields))
    if unknown:
        raise validation.InputError(
            f"task {name!r} has no option {unknown[0]!r}; its options: {', '.join(fields) or 'none'}."
        )
    hints = typing.get_type_hints(entry.options)
    values = {k: _convert(name, k, v, hints.get(k, str)) for k, v in given.items()}
    try:
        return entry.options(**values)
    except validation.InputError:
        raise
    except (TypeError, ValueError) as err:
        raise validation.InputError(f"the options of task {name!r} are not valid ({err}).") from None


def make_task(name: str, options: Mapping[str, Any] | None = None) -> Any:
    """Build task ``name`` with ``options`` (KEY -> value or text; defaults for the rest)."""
    entry = get_task(name)
    opts = task_options(name, dict(options or {}))
    kwargs = {} if opts is None else {f.name: getattr(opts, f.name) for f in _option_fields(entry.options)}
    return entry.factory(**kwargs)


def import_plugin(target: str) -> None:
    """Import ``target``, a module name or a ``.py`` file, so that its :func:`register_task` calls run."""
    path = Path(target)
    if target.endswith(".py"):
        if not path.is_file():
            raise validation.InputError(f"--import {target}: no such file.")
        module_name = f"alpmbd_plugin_{re.sub(r'[^0-9a-zA-Z_]', '_', path.stem)}"
        if module_name in sys.modules:
            return
        spec = importlib.util.spec_from_file_location(module_name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[module_name] = module
        spec.loader.exec_module(module)
        return
    try:
        importlib.import_module(target)
    except ModuleNotFoundError as err:
        raise validation.InputError(f"--import {target}: no module named {err.name!r}.") from None


# -- helpers ---------------------------------------------------------------------------------------
def _option_fields(options: type) -> tuple[dataclasses.Field, ...]:
    return tuple(f for f in dataclasses.fields(options) if f.init)


def _no_default(f: dataclasses.Field) -> bool:
    return f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING


def _convert(task: str, key: str, value: Any, kind: Any) -> Any:
    """``value`` as the field's type when it is text (int, float, bool, str; tuples of those from ``a,b``)."""
    if not isinstance(value, str):
        return value
    origin = typing.get_origin(kind)
    try:
        if kind is bool:
            if value.lower() not in ("true", "false", "1", "0"):
                raise ValueError(value)
            return value.lower() in ("true", "1")
        if kind in (int, float, str):
            return kind(value)
        if origin is tuple:
            inner = typing.get_args(kind)[0]
            return tuple(inner(v) for v in value.split(",") if v)
    except ValueError:
        raise validation.InputError(
            f"option {key!r} of task {task!r} must be {getattr(kind, '__name__', kind)}, got {value!r}."
        ) from None
    return value


# -- the built-in tasks ----------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class VehicleOptions:
    """The vehicle task's training options (``alpmbd train``'s ``--track``, ``--observation``, ...).

    Attributes:
      track: ``random`` (a bank of ``train_tracks`` generated tracks, one per episode), a registered
        track name or a ``.json`` track file.
      train_tracks: size of the bank, >= 1.
      observation: ``paper`` or ``preview``.
      start_lateral, start_heading, start_span, start_speed_min: the
        :class:`~alpmbd.tasks.vehicle.StartDistribution` of training starts (m, rad, fraction, fraction).
    """

    track: str = "random"
    train_tracks: int = 2048
    observation: str = "paper"
    start_lateral: float = 0.3
    start_heading: float = 0.1
    start_span: float = 0.7
    start_speed_min: float = 0.2


RANDOM_TRACKS = "random"
"""The vehicle ``track`` that trains on the distribution of generated tracks."""


def vehicle_training_task(
    *,
    track: str,
    train_tracks: int,
    observation: str,
    start_lateral: float,
    start_heading: float,
    start_span: float,
    start_speed_min: float,
):
    """The vehicle on ``track`` (or a bank of generated tracks) starting from a :class:`StartDistribution`
    (the fields of :class:`VehicleOptions`, whose defaults :func:`make_task` fills in)."""
    from alpmbd.tasks import vehicle
    from alpmbd.tasks.vehicle import seed_sets

    starts = vehicle.StartDistribution(
        lateral=start_lateral, heading=start_heading, span=start_span, speed_min=start_speed_min
    )
    if track == RANDOM_TRACKS:
        bank = seed_sets.training_bank(train_tracks)
        return vehicle.make_task(bank[0], start_distribution=starts, observation=observation, train_tracks=bank)
    return vehicle.make_task(track, start_distribution=starts, observation=observation)


def _builtins() -> None:
    global _BUILTINS_LOADED
    if _BUILTINS_LOADED:
        return
    _BUILTINS_LOADED = True
    from alpmbd.tasks.point_gate import PointGateTask

    _TASKS[VEHICLE] = TaskEntry(
        VEHICLE, vehicle_training_task, VehicleOptions, "the kinematic vehicle tracking a track with obstacles"
    )
    _TASKS["point-gate"] = TaskEntry(
        "point-gate", PointGateTask, PointGateTask, "a point mass passing a moving gate in a wall"
    )
    from alpmbd.tasks.traffic.sets import TrafficOptions, traffic_training_task

    _TASKS["traffic"] = TaskEntry(
        "traffic", traffic_training_task, TrafficOptions, "the vehicle among moving traffic on a multi-lane road"
    )

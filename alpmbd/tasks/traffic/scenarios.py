"""Traffic scenarios: the road, the ego's start and the other vehicles, as data and as JSON.

A :class:`Scenario` is the host-side description (validated, JSON round-trip); a
:class:`ScenarioData` is the same as fixed-size arrays padded to ``max_vehicles``, so a
batch of different scenarios runs under one ``jit``/``vmap`` (:func:`stack_scenarios`).

JSON format (``"format": "alpmbd-traffic-scenario"``, ``"version": 1``)::

    {"format": "alpmbd-traffic-scenario", "version": 1, "name": "overtake-1",
     "kind": "overtake", "lanes": 2, "lane_width": 1.2, "duration": 12.0,
     "ego": {"x": 0.0, "lane": 0, "v": 3.0},
     "vehicles": [{"x": 4.0, "lane": 0, "v": 1.6},
                  {"x": -5.0, "lane": 1, "v": 4.2, "to_lane": 1, "t_change": 0.0, "change_time": 2.0,
                   "length": 1.0, "width": 0.6}]}

Units: m, m/s, s. ``lane`` counts from the ego's lane 0 (the rightmost); ``to_lane``,
``t_change``, ``change_time``, ``length`` and ``width`` are optional (no lane change; the
ego's footprint). A bad file fails with one sentence naming the field and its allowed range.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any, NamedTuple

import jax
import numpy as np

from alpmbd import io, validation
from alpmbd.tasks.traffic.vehicles import VEHICLE_FIELDS

Array = jax.Array

FORMAT = "alpmbd-traffic-scenario"
VERSION = 1
MAX_LANES = 3
"""Most lanes a road has (the observation has a slot per lane)."""
KINDS = ("free", "overtake", "oncoming", "cut-in")
"""The scenario kinds: (a) free road, (b) overtake with a faster car behind in the passing lane,
(c) oncoming traffic in the passing lane, (d) a cut-in ahead."""
CAR_LENGTH, CAR_WIDTH = 1.0, 0.6
"""Default footprint of another vehicle (m): the ego's."""


@dataclasses.dataclass(frozen=True)
class OtherVehicle:
    """One other vehicle: starts at ``x`` (m) in ``lane`` at speed ``v`` (m/s, negative: oncoming).

    With ``to_lane`` other than ``lane`` it changes lanes at ``t_change`` (s) over ``change_time`` (s).
    """

    x: float
    lane: int
    v: float
    to_lane: int | None = None
    t_change: float = 0.0
    change_time: float = 2.0
    length: float = CAR_LENGTH
    width: float = CAR_WIDTH

    @property
    def target_lane(self) -> int:
        return self.lane if self.to_lane is None else self.to_lane


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A straight road of ``lanes`` lanes, the ego's start and the other vehicles, for ``duration`` seconds."""

    name: str
    kind: str
    lanes: int = 2
    lane_width: float = 1.2
    duration: float = 12.0
    ego_x: float = 0.0
    ego_lane: int = 0
    ego_v: float = 3.0
    vehicles: tuple[OtherVehicle, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "vehicles", tuple(self.vehicles))
        validation.check_choice("scenario kind", self.kind, KINDS)
        _check_int("lanes", self.lanes, 1, MAX_LANES)
        _check_range("lane_width", self.lane_width, 0.8, 5.0)
        _check_range("duration", self.duration, 0.5, 120.0)
        _check_range("ego v", self.ego_v, 0.0, 20.0)
        _check_range("ego x", self.ego_x, -1e3, 1e3)
        _check_int("ego lane", self.ego_lane, 0, self.lanes - 1)
        for i, car in enumerate(self.vehicles):
            _check_int(f"vehicle {i} lane", car.lane, 0, self.lanes - 1)
            _check_int(f"vehicle {i} to_lane", car.target_lane, 0, self.lanes - 1)
            _check_range(f"vehicle {i} v", car.v, -20.0, 20.0)
            _check_range(f"vehicle {i} x", car.x, -1e3, 1e3)
            _check_range(f"vehicle {i} t_change", car.t_change, 0.0, 120.0)
            _check_range(f"vehicle {i} change_time", car.change_time, 0.1, 20.0)
            _check_range(f"vehicle {i} length", car.length, 0.1, 10.0)
            _check_range(f"vehicle {i} width", car.width, 0.1, 3.0)

    def lane_y(self, lane: int) -> float:
        """``y`` of a lane's centre (m)."""
        return lane * self.lane_width


def _check_int(name: str, value: Any, low: int, high: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise validation.InputError(f"{name} must be an integer in [{low}, {high}], got {value!r}.")


def _check_range(name: str, value: Any, low: float, high: float) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise validation.InputError(f"{name} must be a finite number in [{low:g}, {high:g}], got {value!r}.")
    if not low <= value <= high:
        raise validation.InputError(f"{name} must be in [{low:g}, {high:g}], got {value!r}.")


# -- arrays ------------------------------------------------------------------------------------------
class ScenarioData(NamedTuple):
    """A scenario as arrays (a pytree; stack a batch with :func:`stack_scenarios`).

    Attributes:
      vehicles: ``(K, 8)`` rows of :mod:`~alpmbd.tasks.traffic.vehicles` (padding rows zero).
      mask: ``(K,)`` bool, True for a real vehicle.
      lanes: number of lanes (int32).
      lane_width: m (float32).
      ego_y: the ego's lane centre, its reference (m).
      start: ``(4,)`` the ego's start ``[x, y, th, v]``.
      max_steps: the episode's step limit (int32).
      kind: the scenario's kind, its index in :data:`KINDS` (int32; for reports, not used by the dynamics).
    """

    vehicles: Array
    mask: Array
    lanes: Array
    lane_width: Array
    ego_y: Array
    start: Array
    max_steps: Array
    kind: Array


def step_limit(scenario: Scenario, dt: float) -> int:
    """The episode's step limit: ``ceil(duration / dt)`` (a duration a whole number of steps long is exact)."""
    return int(np.ceil(scenario.duration / dt - 1e-6))


def scenario_data(scenario: Scenario, max_vehicles: int, dt: float) -> ScenarioData:
    """``scenario`` as arrays with room for ``max_vehicles`` (>= its vehicles), for a control period ``dt`` (s)."""
    if len(scenario.vehicles) > max_vehicles:
        raise validation.InputError(
            f"scenario {scenario.name!r} has {len(scenario.vehicles)} vehicles, more than the {max_vehicles} allowed."
        )
    rows = np.zeros((max_vehicles, VEHICLE_FIELDS), np.float32)
    mask = np.zeros(max_vehicles, bool)
    for i, car in enumerate(scenario.vehicles):
        rows[i] = [
            car.x,
            scenario.lane_y(car.lane),
            scenario.lane_y(car.target_lane),
            car.v,
            car.t_change,
            car.change_time,
            car.length / 2,
            car.width / 2,
        ]
        mask[i] = True
    ego_y = scenario.lane_y(scenario.ego_lane)
    return ScenarioData(  # host arrays: built once, they are constants wherever they are used (under jit too)
        vehicles=rows,
        mask=mask,
        lanes=np.int32(scenario.lanes),
        lane_width=np.float32(scenario.lane_width),
        ego_y=np.float32(ego_y),
        start=np.asarray([scenario.ego_x, ego_y, 0.0, scenario.ego_v], np.float32),
        max_steps=np.int32(step_limit(scenario, dt)),
        kind=np.int32(KINDS.index(scenario.kind)),
    )


def stack_scenarios(scenarios: tuple[Scenario, ...] | list[Scenario], max_vehicles: int, dt: float) -> ScenarioData:
    """A batch of scenarios as one :class:`ScenarioData` with a leading axis ``(B, ...)`` (host arrays)."""
    datas = [scenario_data(s, max_vehicles, dt) for s in scenarios]
    return jax.tree_util.tree_map(lambda *xs: np.stack(xs), *datas)


# -- JSON --------------------------------------------------------------------------------------------
def to_json(scenario: Scenario) -> dict:
    """The JSON form of ``scenario`` (see the module docstring)."""
    return {
        "format": FORMAT,
        "version": VERSION,
        "name": scenario.name,
        "kind": scenario.kind,
        "lanes": scenario.lanes,
        "lane_width": scenario.lane_width,
        "duration": scenario.duration,
        "ego": {"x": scenario.ego_x, "lane": scenario.ego_lane, "v": scenario.ego_v},
        "vehicles": [{k: v for k, v in dataclasses.asdict(car).items() if v is not None} for car in scenario.vehicles],
    }


_VEHICLE_KEYS = {f.name for f in dataclasses.fields(OtherVehicle)}


def from_json(payload: Any, where: str = "scenario") -> Scenario:
    """A :class:`Scenario` from its JSON form; one sentence naming the bad field otherwise."""
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise validation.InputError(f'{where} is not an alpmbd traffic scenario ("format": "{FORMAT}").')
    if payload.get("version") != VERSION:
        raise validation.InputError(f"{where} has version {payload.get('version')!r}; this code reads {VERSION}.")
    ego = payload.get("ego", {})
    cars = payload.get("vehicles", [])
    if not isinstance(ego, dict) or not isinstance(cars, list):
        raise validation.InputError(f"{where}: 'ego' must be an object and 'vehicles' a list.")
    vehicles = []
    for i, car in enumerate(cars):
        if not isinstance(car, dict) or not {"x", "lane", "v"} <= set(car):
            raise validation.InputError(f"{where}: vehicle {i} must be an object with x, lane and v.")
        unknown = sorted(set(car) - _VEHICLE_KEYS)
        if unknown:
            raise validation.InputError(
                f"{where}: vehicle {i} has unknown field {unknown[0]!r} (allowed: {', '.join(sorted(_VEHICLE_KEYS))})."
            )
        vehicles.append(OtherVehicle(**car))
    try:
        return Scenario(
            name=str(payload.get("name", Path(where).stem)),
            kind=payload.get("kind", "free"),
            lanes=payload.get("lanes", 2),
            lane_width=payload.get("lane_width", 1.2),
            duration=payload.get("duration", 12.0),
            ego_x=ego.get("x", 0.0),
            ego_lane=ego.get("lane", 0),
            ego_v=ego.get("v", 3.0),
            vehicles=tuple(vehicles),
        )
    except validation.InputError as err:
        raise validation.InputError(f"{where}: {err}") from None


def save_scenario(scenario: Scenario, path: str | Path) -> None:
    """Write ``scenario`` as JSON (atomically)."""
    io.write_json(path, to_json(scenario))


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario file; one sentence if it is missing, not JSON or not a valid scenario."""
    path = Path(path)
    try:
        payload = json.loads(path.read_text(encoding="utf-8"))
    except OSError:
        raise validation.InputError(f"scenario file {path} cannot be read.") from None
    except ValueError:
        raise validation.InputError(f"scenario file {path} is not valid JSON.") from None
    return from_json(payload, str(path))

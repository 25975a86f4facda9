"""Generated traffic scenarios, their seed sets and the feasibility checker.

:func:`generate` draws one scenario of a kind (:data:`~alpmbd.tasks.traffic.scenarios.KINDS`)
from a seed: speeds, gaps and timing from the ranges of :data:`IN_DISTRIBUTION` (or the
shifted :data:`SHIFTED` of the ``ood`` set). Seed sets, disjoint as the tracks' are:

* ``train``: seeds 0, 1, ... (what a scheduler trains on);
* ``val``: 20,000 + i (every choice is made here);
* ``test``: 30,000 + i, and ``ood``: 40,000 + i with the shifted ranges (sealed: looked at once; both
  were opened for the first recipe chosen on ``val``);
* ``test2``: 50,000 + i, and ``ood2``: 60,000 + i with the shifted ranges: fresh sealed sets for a
  recipe chosen on ``val`` after ``test`` and ``ood`` were opened (opened for round 3's recipe);
* ``test3``: 70,000 + i, and ``ood3``: 80,000 + i with the shifted ranges: fresh sealed sets for a
  scheduler chosen on ``val`` after ``test2`` and ``ood2`` were opened.

Scenario ``i`` of a set has kind ``KINDS[i % 4]``, so every set is balanced.

Feasibility: a scenario is kept only if **waiting behind** works, i.e. :func:`wait_behind`, a
driver that stays in the ego's lane and brakes for whatever is ahead in it (planned at
2.5 m/s^2, applied up to the ego's bound of 3), finishes without a collision under the true
motion. A draw that fails is drawn again from the same seed's stream (by construction
almost none fail). :func:`check_feasible` is the check, also for scenario files.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from alpmbd import validation
from alpmbd.tasks.traffic.scenarios import KINDS, OtherVehicle, Scenario
from alpmbd.tasks.vehicle.collision import obb_overlap
from alpmbd.tasks.vehicle.dynamics import VehicleParams

SET_SEEDS = {
    "train": 0,
    "val": 20_000,
    "test": 30_000,
    "ood": 40_000,
    "test2": 50_000,
    "ood2": 60_000,
    "test3": 70_000,
    "ood3": 80_000,
}
"""First seed of each scenario set."""
SEALED = ("test", "ood", "test2", "ood2", "test3", "ood3")
"""The sets judged once."""
SHIFTED_SETS = ("ood", "ood2", "ood3")
"""The sets drawn from the shifted ranges (:data:`SHIFTED`)."""
MAX_DRAWS = 50
"""Draws per scenario before the generator gives up (a sentence, never a silent bad scenario)."""


@dataclasses.dataclass(frozen=True)
class Ranges:
    """Sampling ranges of the scenario parameters, as fractions of ``v_ref`` for speeds (m, s otherwise)."""

    slow_speed: tuple[float, float] = (0.4, 0.7)
    slow_gap: tuple[float, float] = (3.5, 6.0)
    fast_speed: tuple[float, float] = (1.2, 1.5)
    fast_behind: tuple[float, float] = (2.0, 6.0)
    oncoming_speed: tuple[float, float] = (0.7, 1.0)
    oncoming_gap: tuple[float, float] = (12.0, 25.0)
    cut_speed: tuple[float, float] = (0.7, 0.9)
    cut_gap: tuple[float, float] = (1.5, 3.5)
    cut_time: tuple[float, float] = (0.5, 2.0)
    second_slow: bool = False


IN_DISTRIBUTION = Ranges()
SHIFTED = Ranges(
    slow_speed=(0.25, 0.45),
    slow_gap=(3.0, 5.0),
    fast_speed=(1.5, 1.9),
    fast_behind=(3.0, 9.0),
    oncoming_speed=(1.0, 1.3),
    oncoming_gap=(10.0, 20.0),
    cut_speed=(0.55, 0.75),
    cut_gap=(2.0, 3.2),
    cut_time=(0.4, 1.5),
    second_slow=True,
)
"""The ``ood`` set's ranges: slower leaders, faster cars behind and oncoming, closer cut-ins, two slow cars."""


def _draw(kind: str, rng: np.random.Generator, r: Ranges, v_ref: float, name: str) -> Scenario:
    u = lambda bounds: float(rng.uniform(*bounds))  # noqa: E731
    cars: list[OtherVehicle] = []
    if kind == "free":
        cars.append(OtherVehicle(x=u((8.0, 15.0)), lane=1, v=v_ref))
    elif kind in ("overtake", "oncoming"):
        first = u(r.slow_gap)
        cars.append(OtherVehicle(x=first, lane=0, v=v_ref * u(r.slow_speed)))
        if r.second_slow:
            cars.append(OtherVehicle(x=first + u((5.0, 9.0)), lane=0, v=v_ref * u(r.slow_speed)))
        if kind == "overtake":
            cars.append(OtherVehicle(x=-u(r.fast_behind), lane=1, v=v_ref * u(r.fast_speed)))
        else:
            x = u(r.oncoming_gap)
            for _ in range(int(rng.integers(1, 3))):
                cars.append(OtherVehicle(x=x, lane=1, v=-v_ref * u(r.oncoming_speed)))
                x += u((8.0, 15.0))
    else:  # cut-in: a slower car in the next lane, a little ahead, moves in front of the ego
        cars.append(
            OtherVehicle(
                x=u(r.cut_gap), lane=1, v=v_ref * u(r.cut_speed), to_lane=0, t_change=u(r.cut_time),
                change_time=u((1.0, 2.0)),
            )
        )  # fmt: skip
    return Scenario(name=name, kind=kind, lanes=2, ego_v=v_ref, vehicles=tuple(cars))


def _generate(seed: int, kind: str | None, shifted: bool, params: VehicleParams | None) -> tuple[Scenario, int]:
    validation.check_int_at_least("seed", seed, 0)
    kind = KINDS[seed % len(KINDS)] if kind is None else kind
    validation.check_choice("scenario kind", kind, KINDS)
    params = params or VehicleParams()
    rng = np.random.default_rng([seed, 1 if shifted else 0])
    for draw in range(1, MAX_DRAWS + 1):
        scenario = _draw(kind, rng, SHIFTED if shifted else IN_DISTRIBUTION, params.v_ref, f"{kind}-{seed}")
        if check_feasible(scenario, params) is None:
            return scenario, draw
    raise validation.InputError(f"no feasible {kind} scenario in {MAX_DRAWS} draws of seed {seed}.")


def generate(
    seed: int, kind: str | None = None, shifted: bool = False, params: VehicleParams | None = None
) -> Scenario:
    """The scenario of ``seed`` (kind ``KINDS[seed % 4]`` unless given), feasible by :func:`check_feasible`."""
    return _generate(seed, kind, shifted, params)[0]


def scenario_set(name: str, count: int) -> tuple[Scenario, ...]:
    """The first ``count`` scenarios of seed set ``name`` (a key of :data:`SET_SEEDS`)."""
    validation.check_choice("scenario set", name, tuple(SET_SEEDS))
    validation.check_int_at_least("count", count, 1)
    first = SET_SEEDS[name]
    return tuple(
        dataclasses.replace(
            generate(first + i, KINDS[i % len(KINDS)], shifted=name in SHIFTED_SETS), name=f"{name}-{i}"
        )
        for i in range(count)
    )


# -- feasibility ------------------------------------------------------------------------------------
def _true_positions(scenario: Scenario, t: float) -> list[tuple[float, float, float, float, float]]:
    """``(cx, cy, half_length, half_width, yaw)`` of every vehicle at time ``t`` (the true motion, in numpy)."""
    out = []
    for car in scenario.vehicles:
        y0, y1 = scenario.lane_y(car.lane), scenario.lane_y(car.target_lane)
        u = min(max((t - car.t_change) / car.change_time, 0.0), 1.0)
        inside = 0.0 < u < 1.0
        y = y0 + (y1 - y0) * u * u * (3 - 2 * u)
        vy = (y1 - y0) * (6 * u * (1 - u) if inside else 0.0) / car.change_time
        out.append((car.x + car.v * t, y, car.length / 2, car.width / 2, float(np.arctan2(vy, car.v))))
    return out


def wait_behind(scenario: Scenario, params: VehicleParams | None = None, brake: float = 2.5) -> list[float]:
    """Drive ``scenario`` staying in the ego's lane, braking for the nearest vehicle ahead in it.

    Returns the times (s) of the steps that collide (empty: waiting behind works). After
    each step's move the speed must let the ego stop behind the leader with 0.3 m to spare
    at a design deceleration of ``brake`` m/s^2; the braking applied is up to the ego's
    bound (``-accel_bounds[0]``).
    """
    p = params or VehicleParams()
    hl, hw = p.length / 2, p.width / 2
    x, v, y = scenario.ego_x, scenario.ego_v, scenario.lane_y(scenario.ego_lane)
    steps = int(np.ceil(scenario.duration / p.dt - 1e-6))
    collisions = []
    for k in range(steps):
        t = k * p.dt
        target = p.v_ref
        for (cx, cy, ohl, ohw, _), car in zip(_true_positions(scenario, t), scenario.vehicles, strict=True):
            gap = cx - ohl - (x + hl) + (car.v - v) * p.dt  # after this step's move
            if cx > x and abs(cy - y) < ohw + hw + 0.05:
                v_lead = max(car.v, 0.0)
                target = min(target, float(np.sqrt(v_lead**2 + 2 * brake * max(gap - 0.3, 0.0))))
        a = np.clip((target - v) / p.dt, p.accel_bounds[0], p.accel_bounds[1])
        x, v = x + v * p.dt, max(v + a * p.dt, 0.0)
        for row in _true_positions(scenario, t + p.dt):
            if obb_overlap(x, y, 1.0, 0.0, hl, hw, np.asarray(row), xp=np):
                collisions.append(round(t + p.dt, 6))
                break
    return collisions


def check_feasible(scenario: Scenario, params: VehicleParams | None = None) -> str | None:
    """None if ``scenario`` can be driven without a collision by waiting behind, else one sentence why not."""
    p = params or VehicleParams()
    start = (scenario.ego_x, scenario.lane_y(scenario.ego_lane))
    for i, row in enumerate(_true_positions(scenario, 0.0)):
        if obb_overlap(start[0], start[1], 1.0, 0.0, p.length / 2, p.width / 2, np.asarray(row), xp=np):
            return f"scenario {scenario.name!r}: vehicle {i} overlaps the ego at the start."
    hits = wait_behind(scenario, p)
    if hits:
        return (
            f"scenario {scenario.name!r} is blocked: waiting behind in the ego's lane collides at t = {hits[0]:g} s, "
            "so no safe way through is guaranteed."
        )
    return None


def draw_statistics(name: str, count: int) -> dict:
    """How the first ``count`` scenarios of set ``name`` came out: per kind the scenarios and the mean
    draws each needed (rejections by :func:`check_feasible` plus one), and how many have each number
    of other vehicles."""
    validation.check_choice("scenario set", name, tuple(SET_SEEDS))
    validation.check_int_at_least("count", count, 1)
    draws: dict[str, list[int]] = {k: [] for k in KINDS}
    vehicles: dict[int, int] = {}
    for i in range(count):
        scenario, n = _generate(SET_SEEDS[name] + i, KINDS[i % len(KINDS)], name in SHIFTED_SETS, None)
        draws[scenario.kind].append(n)
        vehicles[len(scenario.vehicles)] = vehicles.get(len(scenario.vehicles), 0) + 1
    return {
        "set": name,
        "count": count,
        "scenarios": {k: len(v) for k, v in draws.items()},
        "mean_draws": {k: round(float(np.mean(v)), 3) for k, v in draws.items() if v},
        "vehicles": dict(sorted(vehicles.items())),
    }

"""Moving traffic on a straight multi-lane road: the ego (the kinematic vehicle) among other vehicles.

The ego is the vehicle task's kinematic car (:mod:`alpmbd.tasks.vehicle.dynamics`: state
``[x, y, th, v]``, controls ``(a, w)``, the same bounds and footprint). The road runs along
``+x``; the reference is the centre of the ego's lane, ``y = ego_y``, at heading 0 and speed
``v_ref``. Per-step reward, at the state after the control::

    r = -w_lat |y - ego_y| - w_yaw th^2 - w_v (v - v_ref)^2 - w_col 1[collision]

where a collision is the ego's footprint overlapping another vehicle where it truly is at
that time (the separating-axis test of :mod:`alpmbd.tasks.vehicle.collision`) or leaving
the road. With the defaults of :class:`TrafficParams` (``w_lat = 0.3``, ``w_v = 0.5``),
following a car at 60% of ``v_ref`` costs ``0.5 (1.2)^2 = 0.72`` per step, more than the
``0.3 x 1.2 = 0.36`` per step of driving in the next lane (1.2 m over), so passing is
worth its lateral cost, and a collision (100) is never worth anything.

The planner scores a control sequence by its mean per-step reward over the horizon with
the other vehicles *predicted* at constant velocity from where they are now
(:func:`~alpmbd.tasks.traffic.vehicles.predict_rows`); the episode is judged on their true
motion. The scenario is data inside the state (:class:`~alpmbd.tasks.traffic.scenarios.ScenarioData`),
so different scenarios batch under one ``jit``/``vmap``. :class:`TrafficTask` is a
:class:`~alpmbd.tasks.base.SchedulableTask` (observation: :mod:`~alpmbd.tasks.traffic.observation`).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp

from alpmbd import validation
from alpmbd.tasks.traffic import observation as observation_lib
from alpmbd.tasks.traffic import scenarios as scenarios_lib
from alpmbd.tasks.traffic import vehicles as vehicles_lib
from alpmbd.tasks.traffic.scenarios import Scenario, ScenarioData
from alpmbd.tasks.vehicle import dynamics
from alpmbd.tasks.vehicle.collision import obb_overlap
from alpmbd.tasks.vehicle.dynamics import VehicleParams

Array = jax.Array

TEMPERATURE = 0.03
"""The softmax temperature on traffic: the vehicle task's (not tuned on traffic)."""


@dataclasses.dataclass(frozen=True)
class TrafficParams:
    """The traffic task's constants.

    Attributes:
      vehicle: the ego's dynamics, bounds and footprint (its reward weights are not used).
      w_lat: cost per metre away from the ego's lane centre.
      w_yaw: cost per rad^2 of heading.
      w_v: cost per (m/s)^2 of speed error.
      w_col: cost of a collision step (another vehicle or off the road).
      max_vehicles: other vehicles a state has room for (the padding of every scenario).
    """

    vehicle: VehicleParams = VehicleParams()
    w_lat: float = 0.3
    w_yaw: float = 0.5
    w_v: float = 0.5
    w_col: float = 100.0
    max_vehicles: int = 6

    def __post_init__(self) -> None:
        for name in ("w_lat", "w_yaw", "w_v", "w_col"):
            if not getattr(self, name) >= 0.0:
                raise validation.InputError(f"{name} must be >= 0, got {getattr(self, name)!r}.")
        validation.check_int_at_least("max_vehicles", self.max_vehicles, 1)


class TrafficState(NamedTuple):
    """Environment state (a pytree).

    Attributes:
      pose: ``(4,)`` the ego's ``[x, y, th, v]``.
      t: steps taken (int32); the time is ``t * dt``.
      done: the step limit was reached (or the state became non-finite).
      nonfinite: a state became non-finite (the episode is invalid).
      scenario: the scenario driven, as arrays.
    """

    pose: Array
    t: Array
    done: Array
    nonfinite: Array
    scenario: ScenarioData


class TrafficMetrics(NamedTuple):
    """Per-step outputs of :meth:`TrafficTask.step` (scalars)."""

    reward: Array
    d_lat: Array
    d_vel: Array
    collision: Array
    offroad: Array


def offroad(scenario: ScenarioData, y: Array, c: Array, sn: Array, hl: float, hw: float) -> Array:
    """The footprint at lateral position ``y`` (heading cos/sin ``c, sn``) leaves the road: bool of ``y``'s shape."""
    reach = hl * jnp.abs(sn) + hw * jnp.abs(c)
    low = -0.5 * scenario.lane_width
    high = (scenario.lanes.astype(jnp.float32) - 0.5) * scenario.lane_width
    return (y - reach < low) | (y + reach > high)


def hits(x: Array, y: Array, c: Array, sn: Array, hl: float, hw: float, rows: Array) -> Array:
    """The footprint overlaps a vehicle: ``rows`` ``(5, K, *R)`` broadcast against the pose arrays; bool."""
    hit = jnp.zeros(jnp.broadcast_shapes(jnp.shape(x), rows.shape[2:]), bool)
    for k in range(rows.shape[1]):
        hit = hit | obb_overlap(x, y, c, sn, hl, hw, rows[:, k])
    return hit


@dataclasses.dataclass(frozen=True)
class TrafficTask:
    """A default scenario and the traffic constants: reset, step, planning reward, observation.

    Attributes:
      scenario: the default scenario (of :meth:`reset`, and of :meth:`random_start` without a bank).
      params: the task constants.
      train_scenarios: scenarios :meth:`random_start` draws from, uniformly (empty: :attr:`scenario`);
        an evaluation drives them in order (:meth:`indexed_start`).
      sealed_set: the sealed set (``test``, ``ood``) the scenarios come from, or None; a result on
        one says so, and ``train`` refuses one.
    """

    scenario: Scenario
    params: TrafficParams = TrafficParams()
    train_scenarios: tuple[Scenario, ...] = ()
    sealed_set: str | None = None

    control_dim = 2
    observation_scale = observation_lib.OBSERVATION_SCALE

    @property
    def max_steps(self) -> int:
        """The longest episode (steps) of :attr:`scenario` and :attr:`train_scenarios`; each ends at its own."""
        every = (self.scenario, *self.train_scenarios)
        return max(scenarios_lib.step_limit(s, self.params.vehicle.dt) for s in every)

    def data(self, scenario: Scenario | None = None) -> ScenarioData:
        """``scenario`` (default :attr:`scenario`) as arrays padded to ``params.max_vehicles``."""
        return scenarios_lib.scenario_data(scenario or self.scenario, self.params.max_vehicles, self.params.vehicle.dt)

    def reset(self, scenario: ScenarioData | None = None) -> TrafficState:
        """Start ``scenario`` (arrays; default :attr:`scenario`) at its ego start."""
        data = jax.tree_util.tree_map(jnp.asarray, self.data() if scenario is None else scenario)
        return TrafficState(
            pose=data.start, t=jnp.int32(0), done=jnp.bool_(False), nonfinite=jnp.bool_(False), scenario=data
        )

    def _reward_terms(self, scenario: ScenarioData, x, y, th, v, c, sn, rows) -> tuple[Array, ...]:
        p, car = self.params, self.params.vehicle
        hl, hw = car.length / 2, car.width / 2
        collision = hits(x, y, c, sn, hl, hw, rows)
        off = offroad(scenario, y, c, sn, hl, hw)
        d_lat = y - scenario.ego_y
        bad = collision | off
        reward = -p.w_lat * jnp.abs(d_lat) - p.w_yaw * th**2 - p.w_v * (v - car.v_ref) ** 2 - p.w_col * bad
        return reward, d_lat, collision, off

    def step(self, state: TrafficState, u: Array) -> tuple[TrafficState, TrafficMetrics]:
        """Apply the normalized control ``u`` ``(2,)``; a finished episode stays as it is (reward 0)."""
        car = self.params.vehicle
        pose = dynamics.euler_step(car, state.pose, u)
        t = state.t + 1
        scenario = state.scenario
        rows = vehicles_lib.true_rows(scenario.vehicles, scenario.mask, t.astype(jnp.float32) * car.dt)
        c, sn = jnp.cos(pose[2]), jnp.sin(pose[2])
        reward, d_lat, collision, off = self._reward_terms(scenario, pose[0], pose[1], pose[2], pose[3], c, sn, rows)
        nonfinite = ~jnp.all(jnp.isfinite(pose))
        new = state._replace(pose=pose, t=t, done=(t >= scenario.max_steps) | nonfinite, nonfinite=nonfinite)
        metrics = TrafficMetrics(
            reward=reward, d_lat=d_lat, d_vel=pose[3] - car.v_ref, collision=collision, offroad=off
        )
        frozen = jax.tree_util.tree_map(lambda old, nw: jnp.where(state.done, old, nw), state, new)
        zero = jax.tree_util.tree_map(lambda m: jnp.where(state.done, jnp.zeros_like(m), m), metrics)
        return frozen, zero

    def plan_reward(self, state: TrafficState):
        """The planner's batched reward: ``(N, H, 2) -> (N,)``, mean per-step reward, vehicles at constant velocity."""
        car = self.params.vehicle
        t_now = state.t.astype(jnp.float32) * car.dt
        scenario = state.scenario

        def reward(U: Array) -> Array:
            ahead = car.dt * jnp.arange(1, U.shape[-2] + 1, dtype=jnp.float32)
            rows = vehicles_lib.predict_rows(scenario.vehicles, scenario.mask, t_now, ahead)
            x, y, th, v, c, sn = dynamics.rollout_arrays(car, state.pose, U)
            r, _, _, _ = self._reward_terms(scenario, x, y, th, v, c, sn, rows)
            return jnp.mean(r, axis=-1)

        return reward

    def observation(self, state: TrafficState) -> Array:
        """The scheduler's input ``(OBS_DIM,)`` (:func:`~alpmbd.tasks.traffic.observation.observe`)."""
        return observation_lib.observe(state.pose, state.t.astype(jnp.float32) * self.params.vehicle.dt,
                                       state.scenario, self.params.vehicle)  # fmt: skip

    def random_start(self, key: Array) -> TrafficState:
        """A training start: a scenario from :attr:`train_scenarios` (uniform), at its ego start."""
        if not self.train_scenarios:
            return self.reset()
        return self.indexed_start(jax.random.randint(key, (), 0, len(self.train_scenarios)))

    @property
    def num_starts(self) -> int:
        """How many distinct starts :meth:`indexed_start` has: one per scenario of the bank."""
        return max(len(self.train_scenarios), 1)

    def indexed_start(self, index: Array) -> TrafficState:
        """The start of scenario ``index`` (int32, in ``[0, num_starts)``) of the bank: an evaluation's episode."""
        if not self.train_scenarios:
            return self.reset()
        bank = _stacked(self.train_scenarios, self.params.max_vehicles, self.params.vehicle.dt)
        return self.reset(jax.tree_util.tree_map(lambda a: jnp.asarray(a)[index], bank))

    def episode_tags(self, state: TrafficState) -> dict[str, Array]:
        """What an evaluation records of an episode from its start state: ``kind``, an index into ``KINDS``."""
        return {"kind": state.scenario.kind}

    def critic_features(self, state: TrafficState) -> Array:
        """Training-only critic input ``(1,)``: the elapsed fraction of the episode, in [0, 1]."""
        return jnp.clip(state.t.astype(jnp.float32) / state.scenario.max_steps, 0.0, 1.0)[None]


_BANKS: dict[tuple, ScenarioData] = {}


def _stacked(bank: tuple[Scenario, ...], max_vehicles: int, dt: float) -> ScenarioData:
    """:func:`~alpmbd.tasks.traffic.scenarios.stack_scenarios` of a bank (cached: built once per bank)."""
    key = (bank, max_vehicles, dt)
    if key not in _BANKS:
        _BANKS[key] = scenarios_lib.stack_scenarios(bank, max_vehicles, dt)
    return _BANKS[key]

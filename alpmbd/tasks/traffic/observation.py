"""What the scheduler sees on a traffic scenario: the ego's errors and the nearest vehicles in each lane.

``observe`` returns ``(OBS_DIM,)`` = ``(3 + 7 * MAX_LANES,)`` float32:

* the ego's tracking errors ``(d_lat, th, v - v_ref)`` (m, rad, m/s);
* for each lane ``0 .. MAX_LANES - 1`` (lane 0 is the ego's lane of reference): whether the
  lane exists (1/0), then the nearest vehicle **ahead** and the nearest **behind** in that
  lane, each as ``(dx, dv, ttc)``: the centre's distance along the road (m; ahead > 0),
  its speed along the road minus the ego's (m/s), and the time to collision (s): the gap
  between the footprints over the closing speed, :data:`TTC_CAP` when they do not close.
  An empty slot (no vehicle there, or no such lane) is ``(+-NO_VEHICLE, 0, TTC_CAP)``.

A vehicle is in the lane whose centre is nearest to it now (during a lane change it moves
from one to the next halfway). Positions and speeds are the true ones now, which is what a
sensor would see; nothing of a vehicle's future lane change is in the observation.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from alpmbd.tasks.traffic.scenarios import MAX_LANES, ScenarioData
from alpmbd.tasks.traffic.vehicles import true_state
from alpmbd.tasks.vehicle.dynamics import VehicleParams

Array = jax.Array

NO_VEHICLE = 30.0
"""``|dx|`` of an empty slot (m): farther than any vehicle the horizon reaches."""
TTC_CAP = 10.0
"""The time to collision of vehicles that do not close, and of an empty slot (s)."""
PER_LANE = 7
OBS_DIM = 3 + PER_LANE * MAX_LANES
OBSERVATION_SCALE = (0.5, 0.2, 1.0) + (1.0, 10.0, 2.0, 5.0, 10.0, 2.0, 5.0) * MAX_LANES
"""Per-component divisor of the observation (roughly each component's typical magnitude)."""


def _slot(dx: Array, dv: Array, gap: Array, closing: Array, member: Array, ahead: bool) -> Array:
    """``(dx, dv, ttc)`` of the nearest member vehicle on one side (empty slot if none)."""
    side = member & ((dx > 0.0) if ahead else (dx <= 0.0))
    far = jnp.where(side, jnp.abs(dx), jnp.inf)
    k = jnp.argmin(far)
    found = jnp.isfinite(far[k])
    ttc = jnp.where(closing[k] > 1e-6, jnp.maximum(gap[k], 0.0) / jnp.maximum(closing[k], 1e-6), TTC_CAP)
    empty = jnp.asarray([NO_VEHICLE if ahead else -NO_VEHICLE, 0.0, TTC_CAP], jnp.float32)
    value = jnp.stack([dx[k], dv[k], jnp.minimum(ttc, TTC_CAP)])
    return jnp.where(found, value, empty)


def observe(pose: Array, time: Array, scenario: ScenarioData, params: VehicleParams) -> Array:
    """The observation ``(OBS_DIM,)`` at ego ``pose`` ``(4,)`` and time ``time`` (s) on ``scenario``."""
    x, y, vx, _ = true_state(scenario.vehicles, time)
    ego_x, ego_y, th, v = pose[0], pose[1], pose[2], pose[3]
    ego_vx = v * jnp.cos(th)
    dx, dv = x - ego_x, vx - ego_vx
    gap = jnp.abs(dx) - scenario.vehicles[:, 6] - params.length / 2
    closing = jnp.where(dx > 0.0, -dv, dv)  # ahead: the ego is faster; behind: the other is
    lane_of = jnp.round(y / scenario.lane_width).astype(jnp.int32)
    parts = [jnp.stack([ego_y - scenario.ego_y, th, v - params.v_ref])]
    for lane in range(MAX_LANES):
        exists = lane < scenario.lanes
        member = scenario.mask & (lane_of == lane) & exists
        parts.append(exists.astype(jnp.float32)[None])
        parts.append(_slot(dx, dv, gap, closing, member, ahead=True))
        parts.append(_slot(dx, dv, gap, closing, member, ahead=False))
    return jnp.concatenate(parts).astype(jnp.float32)

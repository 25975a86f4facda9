"""The other vehicles on a straight multi-lane road: how they truly move, and what the planner predicts.

The road runs along ``+x``; lane ``i`` is centred on ``y = i * lane_width`` (lane 0 is the
ego's). Every other vehicle is one row of a padded array ``(K, VEHICLE_FIELDS)``::

    [x0, y0, y1, v, t_change, change_time, half_length, half_width]

(m, m, m, m/s, s, s, m, m) with a mask ``(K,)``. Its **true** motion: constant speed ``v``
along ``x`` (negative: oncoming), starting at ``x0`` at ``t = 0``; it drives at ``y0`` until
``t_change``, then moves to ``y1`` along a smoothstep over ``change_time`` seconds (a lane
change; ``y1 = y0`` for none)::

    x(t) = x0 + v t,   y(t) = y0 + (y1 - y0) S((t - t_change) / change_time),  S(u) = 3u^2 - 2u^3 on [0, 1]

Its heading is that of its velocity. The **planner** does not know ``y1`` or ``t_change``:
it sees each vehicle's position and velocity now and predicts constant velocity over its
horizon (:func:`predict_rows`). The two differ only while a lane change is about to start
or is under way (a cut-in is seen late); the episode is judged on the true motion
(:func:`true_rows`).

Rows for the collision test are ``[cx, cy, half_length, half_width, yaw]``, as the static
obstacles of :mod:`alpmbd.tasks.vehicle.collision`; a padding vehicle becomes a zero-size
row far away (:data:`FAR`), which never overlaps.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

Array = jax.Array

VEHICLE_FIELDS = 8
"""Columns of a vehicle row: ``x0, y0, y1, v, t_change, change_time, half_length, half_width``."""

FAR = 1.0e4
"""Where a padding vehicle's collision row sits (m): never near the ego."""


def _smoothstep(u: Array) -> tuple[Array, Array]:
    """``S(u)`` and ``dS/du`` of ``3u^2 - 2u^3`` with ``u`` clipped to ``[0, 1]``."""
    inside = (u > 0.0) & (u < 1.0)
    u = jnp.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u), jnp.where(inside, 6.0 * u * (1.0 - u), 0.0)


def true_state(vehicles: Array, t: Array) -> tuple[Array, Array, Array, Array]:
    """Positions and velocities at time ``t`` (s; any shape ``S``): ``(x, y, vx, vy)``, each ``(K, *S)``."""
    t = jnp.asarray(t, jnp.float32)
    col = [vehicles[:, i].reshape((-1,) + (1,) * t.ndim) for i in range(6)]
    x0, y0, y1, v, t_change, change_time = col
    duration = jnp.maximum(change_time, 1e-3)
    s, ds = _smoothstep((t - t_change) / duration)
    x = x0 + v * t
    y = y0 + (y1 - y0) * s
    vx = v * jnp.ones_like(t)
    vy = (y1 - y0) * ds / duration
    return x, y, vx, vy


def rows(x: Array, y: Array, vx: Array, vy: Array, vehicles: Array, mask: Array) -> Array:
    """Collision rows ``(5, K, *S)`` (``[cx, cy, half_length, half_width, yaw]`` first) from positions ``(K, *S)``.

    Padding vehicles (``mask`` False) sit at :data:`FAR` with zero size.
    """
    shape = jnp.shape(x)
    m = mask.reshape((-1,) + (1,) * (len(shape) - 1))
    half_l = jnp.broadcast_to(vehicles[:, 6].reshape(m.shape), shape)
    half_w = jnp.broadcast_to(vehicles[:, 7].reshape(m.shape), shape)
    yaw = jnp.arctan2(vy, vx)
    return jnp.stack(
        [
            jnp.where(m, x, FAR),
            jnp.where(m, y, FAR),
            jnp.where(m, half_l, 0.0),
            jnp.where(m, half_w, 0.0),
            jnp.where(m, yaw, 0.0),
        ]
    )


def true_rows(vehicles: Array, mask: Array, t: Array) -> Array:
    """Collision rows ``(5, K, *S)`` of where the vehicles truly are at times ``t`` (s, shape ``S``)."""
    return rows(*true_state(vehicles, t), vehicles, mask)


def predict_rows(vehicles: Array, mask: Array, t_now: Array, ahead: Array) -> Array:
    """The planner's collision rows ``(5, K, H)``: constant velocity from time ``t_now`` (s).

    ``ahead`` ``(H,)`` holds the look-ahead times (s) after ``t_now``; position and velocity
    at ``t_now`` are the ones observed (:func:`true_state`), extrapolated in a straight line.
    """
    x, y, vx, vy = true_state(vehicles, t_now)
    x = x[:, None] + vx[:, None] * ahead
    y = y[:, None] + vy[:, None] * ahead
    return rows(x, y, jnp.broadcast_to(vx[:, None], x.shape), jnp.broadcast_to(vy[:, None], y.shape), vehicles, mask)

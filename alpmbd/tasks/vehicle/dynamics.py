"""The kinematic vehicle: its constants, its Euler step and the closed-form planning rollout.

State ``[x, y, th, v]`` (m, m, rad, m/s); controls ``(a, w)`` (m/s^2, rad/s) mapped from the
sampler's normalized box ``[-1, 1]^2`` to the bounds of :class:`VehicleParams`. Dynamics
(explicit Euler)::

    x' = x + v cos(th) dt,  y' = y + v sin(th) dt,  th' = th + w dt,  v' = v + a dt

A horizon is rolled out in closed form with cumulative sums (no sequential loop over the
``H`` steps), which keeps a whole MPC control step cheap (:func:`rollout_arrays`).
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import fastmath, validation

Array = jax.Array


@dataclasses.dataclass(frozen=True)
class VehicleParams:
    """Fixed task constants (SI units).

    Attributes:
      dt: control period (s), > 0.
      v_ref: reference speed (m/s).
      accel_bounds: ``(low, high)`` of the acceleration ``a`` (m/s^2).
      yaw_rate_bounds: ``(low, high)`` of the yaw rate ``w`` (rad/s).
      w_lat, w_yaw, w_v, w_col: reward weights.
      length, width: the vehicle's footprint (m).
      window: track pieces searched by a nearest-point query (O(window) per query).
      goal_tolerance: the episode ends when the progress is within this of the end (m).
      max_steps_factor: step limit = factor * (track length / (v_ref dt)).
    """

    dt: float = 0.1
    v_ref: float = 3.0
    accel_bounds: tuple[float, float] = (-3.0, 3.0)
    yaw_rate_bounds: tuple[float, float] = (-1.5, 1.5)
    w_lat: float = 1.0
    w_yaw: float = 2.0
    w_v: float = 0.5
    w_col: float = 100.0
    length: float = 1.0
    width: float = 0.6
    window: int = 3
    goal_tolerance: float = 0.3
    max_steps_factor: float = 1.6

    def __post_init__(self) -> None:
        validation.check_positive("dt", self.dt)
        validation.check_positive("v_ref", self.v_ref)
        validation.check_bounds("accel_bounds", self.accel_bounds[0], self.accel_bounds[1])
        validation.check_bounds("yaw_rate_bounds", self.yaw_rate_bounds[0], self.yaw_rate_bounds[1])
        validation.check_positive("length", self.length)
        validation.check_positive("width", self.width)
        validation.check_int_at_least("window", self.window, 1)


def to_physical(params: VehicleParams, u: Array) -> Array:
    """Normalized controls ``(..., 2)`` in ``[-1, 1]`` -> ``(a, w)`` (m/s^2, rad/s) in their bounds."""
    lo = jnp.asarray([params.accel_bounds[0], params.yaw_rate_bounds[0]], jnp.float32)
    hi = jnp.asarray([params.accel_bounds[1], params.yaw_rate_bounds[1]], jnp.float32)
    return lo + (jnp.clip(u, -1.0, 1.0) + 1.0) * 0.5 * (hi - lo)


def euler_step(params: VehicleParams, pose: Array, u: Array) -> Array:
    """One explicit Euler step: pose ``(4,)`` ``[x, y, th, v]`` and normalized control ``u (2,)`` -> the next pose."""
    a, w = to_physical(params, u)
    x, y, th, v = pose
    dt = params.dt
    return jnp.stack([x + v * jnp.cos(th) * dt, y + v * jnp.sin(th) * dt, th + w * dt, v + a * dt])


def rollout_arrays(params: VehicleParams, pose: Array, U: Array) -> tuple[Array, ...]:
    """``(x, y, th, v, cos th, sin th)`` after each control, each ``U.shape[:-1]`` (``(N, H)``).

    ``pose`` is ``(4,)`` ``[x, y, th, v]``; ``U`` holds normalized controls ``(..., H, 2)``.
    Closed form of the Euler recursion, two matrix products in all (cheaper on a CPU
    than ``cumsum`` or a loop over ``H``): ``[w; a] @ tri`` gives every heading change
    and speed (``tri`` upper triangular, times ``dt``), and ``[v cos th; v sin th] @
    strict`` every position (``strict``: strictly upper triangular, as position ``h``
    uses the heading and speed *before* control ``h``; the initial pose's term is added
    separately). Headings are ``th0 + dth`` with ``|dth| <= H dt max|w|``, so their
    sin/cos are :func:`~alpmbd.fastmath.sincos_bounded` of ``dth`` rotated by ``th0``.
    """
    dt = params.dt
    lead, H = U.shape[:-2], U.shape[-2]
    rows = math.prod(lead)
    tri = jnp.asarray(np.triu(np.ones((H, H), np.float32)) * dt)  # x @ tri = dt * cumsum(x)
    strict = jnp.asarray(np.triu(np.ones((H, H), np.float32), 1) * dt)
    wa = jnp.moveaxis(to_physical(params, U)[..., ::-1], -1, 0).reshape(2 * rows, H)  # rows [w; a]
    sums = (wa @ tri).reshape(2, *lead, H)
    dth, v = sums[0], pose[3] + sums[1]
    max_turn = H * dt * max(abs(b) for b in params.yaw_rate_bounds)
    sd, cd = fastmath.sincos_bounded(dth, max_turn)
    c0, s0 = jnp.cos(pose[2]), jnp.sin(pose[2])
    c, sn = c0 * cd - s0 * sd, s0 * cd + c0 * sd
    moves = (jnp.stack([v * c, v * sn]).reshape(2 * rows, H) @ strict).reshape(2, *lead, H)
    x = pose[0] + dt * pose[3] * c0 + moves[0]
    y = pose[1] + dt * pose[3] * s0 + moves[1]
    return x, y, pose[2] + dth, v, c, sn

"""What the scheduler sees of a vehicle state: the observation kinds, their scales and terms.

``paper`` is the paper's 5 inputs (tracking errors and the nearest obstacle); ``preview``
adds the two nearest obstacles ahead with their extents, the reference curvature ahead and
the speed (:func:`observe`). Obstacles are read in the vehicle frame
(:func:`obstacles_in_vehicle_frame`); curvature is read from the track's arrays
(:func:`curvature_at`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from alpmbd.tasks.vehicle import track_files

Array = jax.Array

OBSERVATIONS = ("paper", "preview")
"""What the scheduler can see (:meth:`VehicleTask.observation`): the paper's 5 inputs, or a
preview of the road ahead."""

PAPER_SCALE = (1.0, 0.5, 1.0, 10.0, 10.0)
"""Scales of the ``paper`` observation ``(d_lat [m], d_th [rad], d_vel [m/s], dx_obs [m], dy_obs [m])``."""
OBSERVATION_SCALE = PAPER_SCALE

PREVIEW_DISTANCES = (2.0, 5.0, 10.0)
"""Arc lengths ahead of the vehicle (m) at which the ``preview`` observation reads the reference curvature."""

PREVIEW_SCALE = (1.0, 0.5, 1.0) + (10.0, 2.0, 1.0) * 2 + (0.25,) * len(PREVIEW_DISTANCES) + (3.0,)
"""Scales of the ``preview`` observation (see :meth:`VehicleTask.observation`)."""

OBSERVATION_SCALES = {"paper": PAPER_SCALE, "preview": PREVIEW_SCALE}

NO_OBSTACLE = (100.0, 0.0, 0.0)
"""``(dx, dy, half-extent)`` reported for an obstacle slot with no obstacle (m): far ahead, on the path, zero size."""

AHEAD_MIN_DX = -1.0
"""An obstacle counts as *ahead* while its centre is at most this far behind the vehicle (m, vehicle frame)."""


def curvature_at(data: track_files.TrackData, s: Array) -> Array:
    """Reference curvature (1/m) at arc lengths ``s`` (any shape) of a track; 0 past the goal."""
    p = jax.tree_util.tree_map(jnp.asarray, data.pieces)
    on = (p.s0 <= s[..., None]) & data.piece_mask
    index = jnp.clip(jnp.sum(on, axis=-1) - 1, 0, data.num_pieces - 1)
    return jnp.where(s < data.length, p.kappa[index], 0.0)


def obstacles_in_vehicle_frame(pose: Array, obstacles: Array) -> tuple[Array, Array, Array]:
    """Centres ``(dx, dy)`` (m, vehicle frame) and lateral half-extents (m) of every obstacle row, each ``(M,)``.

    ``pose`` is ``(4,)`` ``[x, y, th, v]``; ``obstacles`` ``(M, 5)`` rows ``[cx, cy, half_length, half_width, yaw]``.
    """
    x, y, th, _ = pose
    ob = obstacles
    c, s = jnp.cos(th), jnp.sin(th)
    dxw, dyw = ob[:, 0] - x, ob[:, 1] - y
    dx, dy = c * dxw + s * dyw, -s * dxw + c * dyw
    rel = ob[:, 4] - th
    extent = jnp.abs(jnp.sin(rel)) * ob[:, 2] + jnp.abs(jnp.cos(rel)) * ob[:, 3]
    return dx, dy, extent


def observe(
    kind: str,
    errors: tuple[Array, Array, Array],
    pose: Array,
    progress: Array,
    track: track_files.TrackData,
) -> Array:
    """The scheduler's input of one kind (:data:`OBSERVATIONS`).

    ``errors`` are the tracking errors ``(d_lat, d_th, d_vel)`` (m, rad, m/s, scalars);
    ``pose`` ``(4,)`` ``[x, y, th, v]``; ``progress`` the arc length of the nearest track
    point (m); ``track`` the track driven.

    ``paper`` (5,): ``(d_lat, d_th, d_vel, dx_obs, dy_obs)`` -- tracking errors (m, rad,
    m/s) and the nearest obstacle's centre in the vehicle frame (m); ``(100, 0)`` on a
    track without obstacles.

    ``preview`` (13,): ``(d_lat, d_th, d_vel)``, then for the two nearest obstacles
    *ahead* (centre at most 1 m behind the vehicle; nearest first) ``(dx, dy, e)`` --
    centre in the vehicle frame and the half-extent across the vehicle's heading (m),
    :data:`NO_OBSTACLE` for an empty slot -- then the reference curvature (1/m) at
    :data:`PREVIEW_DISTANCES` metres ahead of the vehicle's progress, and the speed (m/s).
    """
    d_lat, d_th, d_vel = errors
    dx, dy, extent = obstacles_in_vehicle_frame(pose, track.obstacles)
    mask = track.obstacle_mask
    if kind == "paper":
        if dx.shape[0] == 0:
            return jnp.stack([d_lat, d_th, d_vel, jnp.float32(100.0), jnp.float32(0.0)])
        d2 = jnp.where(mask, dx**2 + dy**2, jnp.inf)
        nearest = jnp.argmin(d2)
        any_real = jnp.any(mask)
        ox = jnp.where(any_real, dx[nearest], 100.0)
        oy = jnp.where(any_real, dy[nearest], 0.0)
        return jnp.stack([d_lat, d_th, d_vel, ox, oy])
    slots = []
    if dx.shape[0]:
        d2 = jnp.where(mask & (dx >= AHEAD_MIN_DX), dx**2 + dy**2, jnp.inf)
        order = jnp.argsort(d2)
    for k in range(2):
        if k < dx.shape[0]:
            i = order[k]
            present = jnp.isfinite(d2[i])
            slots += [jnp.where(present, v[i], far) for v, far in zip((dx, dy, extent), NO_OBSTACLE, strict=True)]
        else:
            slots += [jnp.float32(v) for v in NO_OBSTACLE]
    ahead = progress + jnp.asarray(PREVIEW_DISTANCES, jnp.float32)
    kappa = curvature_at(track, ahead)
    return jnp.concatenate([jnp.stack([d_lat, d_th, d_vel, *slots]), kappa, pose[3:4]])

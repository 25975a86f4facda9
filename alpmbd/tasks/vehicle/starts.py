"""Where training episodes start: the start distribution, reference poses, a track drawn from a bank.

:meth:`~alpmbd.tasks.vehicle.task.VehicleTask.random_start` composes these: it draws a
track (:func:`pick_track` from :func:`stacked_bank`, or the task's own track), then a pose
on it (:func:`random_pose`, from :func:`start_pose` and a :class:`StartDistribution`).
Units: metres, radians, m/s.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp

from alpmbd import validation
from alpmbd.tasks.vehicle import track_files, tracks

Array = jax.Array


@dataclasses.dataclass(frozen=True)
class StartDistribution:
    """Where training episodes start (:meth:`VehicleTask.random_start`).

    A start is the reference pose at a uniformly random arc length (on a 0.25 m grid) in
    ``[0, span * track length]``, shifted sideways by ``U(-lateral, lateral)`` metres,
    rotated by ``U(-heading, heading)`` radians, at a speed ``U(speed_min, 1) * v_ref``.
    The defaults are the track's start at ``v_ref``, exactly.

    Attributes:
      lateral: sideways jitter (m), >= 0.
      heading: heading jitter (rad), >= 0.
      span: fraction of the track starts are drawn from, in [0, 1) (0: the start only).
      speed_min: slowest start speed as a fraction of ``v_ref``, in [0, 1].
    """

    lateral: float = 0.0
    heading: float = 0.0
    span: float = 0.0
    speed_min: float = 1.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.span < 1.0:
            raise validation.InputError(f"start_span must lie in [0, 1), got {self.span}.")
        if not 0.0 <= self.speed_min <= 1.0:
            raise validation.InputError(f"start_speed_min must lie in [0, 1], got {self.speed_min}.")
        if not (self.lateral >= 0 and self.heading >= 0):
            raise validation.InputError(
                f"start_lateral and start_heading must be >= 0, got {self.lateral}, {self.heading}."
            )


@functools.lru_cache(maxsize=8)
def stacked_bank(track_list: tuple[tracks.Track, ...], max_pieces: int, max_obstacles: int) -> track_files.TrackData:
    """:func:`~alpmbd.tasks.vehicle.track_files.stack_tracks` of a bank of tracks (cached: built once per bank)."""
    return track_files.stack_tracks(track_list, max_pieces, max_obstacles)


def pick_track(key: Array, bank: track_files.TrackData, count: int) -> track_files.TrackData:
    """One of the first ``count`` tracks of a stacked ``bank``, uniformly (``key``: raw ``(2,)`` key data)."""
    index = jax.random.randint(key, (), 0, count)
    return jax.tree_util.tree_map(lambda a: jnp.asarray(a)[index], bank)


def start_pose(data: track_files.TrackData, s: Array) -> tuple[Array, Array]:
    """Reference pose ``[x, y, yaw]`` and its piece (int32) at arc length ``s`` in ``[0, length]``."""
    p = jax.tree_util.tree_map(jnp.asarray, data.pieces)
    index = jnp.clip(jnp.sum((p.s0 <= s) & data.piece_mask) - 1, 0, data.num_pieces - 2)
    x0, y0, th0, k = p.x0[index], p.y0[index], p.th0[index], p.kappa[index]
    ds = s - p.s0[index]
    straight = jnp.abs(k) < 1e-9
    safe_k = jnp.where(straight, 1.0, k)
    th1 = th0 + k * ds
    x = jnp.where(straight, x0 + ds * jnp.cos(th0), x0 + (jnp.sin(th1) - jnp.sin(th0)) / safe_k)
    y = jnp.where(straight, y0 + ds * jnp.sin(th0), y0 - (jnp.cos(th1) - jnp.cos(th0)) / safe_k)
    return jnp.stack([x, y, th1]), index.astype(jnp.int32)


def random_pose(
    keys: tuple[Array, Array, Array, Array],
    start: StartDistribution,
    v_ref: float,
    data: track_files.TrackData,
) -> tuple[Array, Array]:
    """A start pose ``(4,)`` float32 ``[x, y, th, v]`` on ``data`` and the piece (int32) of its reference point.

    ``keys`` (raw key data, for the arc length, the lateral shift, the heading jitter and
    the speed) draw from ``start``; the arc length is uniform on a 0.25 m grid over
    ``[0, span * length]`` of the track, the speed a fraction of ``v_ref`` (m/s).
    """
    k_s, k_l, k_h, k_v = keys
    grid_points = jnp.floor(start.span * data.length / 0.25 + 1e-6).astype(jnp.int32) + 1
    s = 0.25 * jax.random.randint(k_s, (), 0, grid_points).astype(jnp.float32)
    (x, y, th), piece = start_pose(data, s)
    lat = start.lateral * jax.random.uniform(k_l, (), minval=-1.0, maxval=1.0)
    dth = start.heading * jax.random.uniform(k_h, (), minval=-1.0, maxval=1.0)
    v = v_ref * jax.random.uniform(k_v, (), minval=start.speed_min, maxval=1.0)
    pose = jnp.stack([x - lat * jnp.sin(th), y + lat * jnp.cos(th), th + dth, v]).astype(jnp.float32)
    return pose, piece

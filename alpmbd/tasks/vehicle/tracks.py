"""Reference tracks made of straight and circular pieces, with O(1) nearest-point queries.

A track is a chain of ``K`` constant-curvature pieces (a line when the curvature is 0,
a circular arc otherwise), each given by its start pose ``(x0, y0, th0)``, length ``L``
and curvature ``kappa`` (1/m, positive = left turn). A nearest-point query looks at a
*window* of ``W`` consecutive pieces starting at a given piece index, so its cost is
``O(W)`` whatever the track's length; the vehicle keeps its current piece index as it
drives, so the window follows it (and a figure-eight's crossing never confuses it).

Shapes: a query point is ``(..., 2)``; results broadcast over the leading axes.
Units: metres and radians.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import fastmath, validation

Array = jax.Array


class Pieces(NamedTuple):
    """Per-piece arrays, each of shape ``(K,)``: start pose, length, curvature, start arc length."""

    x0: Array
    y0: Array
    th0: Array
    length: Array
    kappa: Array
    s0: Array


@dataclasses.dataclass(frozen=True)
class Obstacle:
    """A static rectangle: centre ``(cx, cy)``, half-extents ``(half_length, half_width)``, yaw."""

    cx: float
    cy: float
    half_length: float
    half_width: float
    yaw: float = 0.0

    def as_array(self) -> np.ndarray:
        """``[cx, cy, half_length, half_width, yaw]``."""
        return np.asarray([self.cx, self.cy, self.half_length, self.half_width, self.yaw], np.float32)


@dataclasses.dataclass(frozen=True)
class Track:
    """A reference path: pieces as ``(length, kappa)`` from a start pose, plus obstacles.

    Attributes:
      name: identifier used by the CLI.
      start: ``(x, y, yaw)`` of the path's start.
      segments: ``((length, kappa), ...)``; ``kappa = 0`` is a straight line.
      obstacles: static rectangles.
    """

    name: str
    start: tuple[float, float, float]
    segments: tuple[tuple[float, float], ...]
    obstacles: tuple[Obstacle, ...] = ()

    @property
    def length(self) -> float:
        """Total arc length in metres."""
        return float(sum(L for L, _ in self.segments))

    def pieces(self, extension: float = 50.0) -> Pieces:
        """Start poses and arc lengths of every piece, as float32 arrays of shape ``(K + 1,)``.

        A straight piece of ``extension`` metres continues the path past its goal, so that
        a planning horizon reaching beyond the goal keeps a reference to follow.
        """
        return Pieces(*(jnp.asarray(c) for c in self.piece_table(extension)))

    def piece_table(self, extension: float = 50.0) -> Pieces:
        """:meth:`pieces` as host (NumPy float32) arrays: the same numbers, safe to build inside a ``jit`` trace."""
        x, y, th = (float(v) for v in self.start)
        s = 0.0
        rows = []
        for L, k in (*self.segments, (extension, 0.0)):
            rows.append((x, y, th, L, k, s))
            x, y, th = _advance(x, y, th, L, k)
            s += L
        return Pieces(*np.asarray(rows, np.float64).T.astype(np.float32))

    def goal(self) -> tuple[float, float, float]:
        """End pose ``(x, y, yaw)`` of the path."""
        x, y, th = self.start
        for L, k in self.segments:
            x, y, th = _advance(x, y, th, L, k)
        return x, y, th

    def pose_at(self, s: float) -> tuple[float, float, float, int]:
        """Reference pose ``(x, y, yaw)`` at arc length ``s`` in ``[0, length]``, and its piece index."""
        if not 0.0 <= s <= self.length:
            raise validation.InputError(f"arc length s must lie in [0, {self.length:.2f}] m, got {s}.")
        x, y, th = (float(v) for v in self.start)
        for i, (L, k) in enumerate(self.segments):
            if s <= L or i == len(self.segments) - 1:
                return (*_advance(x, y, th, min(s, L), k), i)
            x, y, th = _advance(x, y, th, L, k)
            s -= L
        raise AssertionError("unreachable")

    def sample_points(self, spacing: float = 0.2) -> np.ndarray:
        """Points along the path (for plots), shape ``(M, 2)``."""
        pts = []
        x, y, th = self.start
        for L, k in self.segments:
            for s in np.arange(0.0, L, spacing):
                pts.append(_advance(x, y, th, s, k)[:2])
            x, y, th = _advance(x, y, th, L, k)
        pts.append((x, y))
        return np.asarray(pts)

    def bounds(self, margin: float = 10.0) -> tuple[float, float, float, float]:
        """Axis-aligned map box ``(xmin, xmax, ymin, ymax)``: the path's box plus ``margin``."""
        pts = self.sample_points(0.5)
        return (
            float(pts[:, 0].min() - margin),
            float(pts[:, 0].max() + margin),
            float(pts[:, 1].min() - margin),
            float(pts[:, 1].max() + margin),
        )


def _advance(x: float, y: float, th: float, s: float, k: float) -> tuple[float, float, float]:
    """Pose after driving arc length ``s`` with curvature ``k`` from ``(x, y, th)``."""
    if abs(k) < 1e-12:
        return x + s * math.cos(th), y + s * math.sin(th), th
    th1 = th + k * s
    return x + (math.sin(th1) - math.sin(th)) / k, y - (math.cos(th1) - math.cos(th)) / k, th1


class Projection(NamedTuple):
    """Nearest point on the track window (leading shape of the query).

    Attributes:
      d_lat: signed lateral offset (m), positive = left of the path.
      th_ref: path heading at the nearest point (rad, unwrapped along the track).
      s: arc length of the nearest point from the track's start (m).
      piece: index of the nearest piece (int32).
    """

    d_lat: Array
    th_ref: Array
    s: Array
    piece: Array


def _project_piece(px: Array, py: Array, x0, y0, th0, L, k) -> tuple[Array, Array, Array, Array]:
    """Distance^2, signed lateral, heading and local arc length of the nearest point on one piece."""
    c, s = jnp.cos(th0), jnp.sin(th0)
    dx, dy = px - x0, py - y0
    along = dx * c + dy * s
    across = -dx * s + dy * c
    straight = jnp.abs(k) < 1e-9
    safe_k = jnp.where(straight, 1.0, k)
    # line
    s_line = jnp.clip(along, 0.0, L)
    dist2_line = (along - s_line) ** 2 + across**2
    # arc: centre at distance 1/k to the left of the start pose
    r = 1.0 / safe_k
    qx, qy = along, across - r  # point relative to the centre, in the piece's start frame
    rho = jnp.sqrt(qx**2 + qy**2)
    # swept angle from the start radius (0, -r) to q, in the turning direction
    phi = jnp.arctan2(qx, -qy * jnp.sign(safe_k))
    phi = jnp.where(phi < 0, phi + 2 * jnp.pi, phi)  # [0, 2 pi)
    sweep = L * jnp.abs(safe_k)
    gap = 2 * jnp.pi - sweep
    phi_c = jnp.where(phi <= sweep, phi, jnp.where(phi - sweep < gap / 2, sweep, 0.0))
    s_arc = phi_c / jnp.abs(safe_k)
    th_c = k * s_arc
    ex = jnp.sin(th_c) / safe_k  # nearest arc point in the start frame
    ey = (1.0 - jnp.cos(th_c)) / safe_k
    dist2_arc = (along - ex) ** 2 + (across - ey) ** 2
    # signed lateral: positive when the point is on the left of the path
    lat_arc = jnp.sign(safe_k) * (jnp.abs(r) - rho)
    dist2 = jnp.where(straight, dist2_line, dist2_arc)
    lat = jnp.where(straight, across, lat_arc)
    s_loc = jnp.where(straight, s_line, s_arc)
    head = th0 + jnp.where(straight, 0.0, th_c)
    return dist2, lat, head, s_loc


def project(pieces: Pieces, point: Array, first: Array | int, window: int) -> Projection:
    """Nearest point to ``point`` ``(..., 2)`` among pieces ``first .. first + window - 1``.

    ``first`` is a traced int (clipped so the window stays on the track); the cost is
    ``O(window)`` per point.
    """
    K = pieces.x0.shape[0]
    window = min(window, K)
    first = jnp.clip(jnp.asarray(first, jnp.int32), 0, K - window)
    idx = first + jnp.arange(window)
    sel = jax.tree_util.tree_map(lambda a: jnp.asarray(a)[idx], pieces)
    px, py = point[..., 0][..., None], point[..., 1][..., None]
    dist2, lat, head, s_loc = _project_piece(px, py, sel.x0, sel.y0, sel.th0, sel.length, sel.kappa)
    best = jnp.argmin(dist2, axis=-1)

    def pick(a):
        return jnp.take_along_axis(a, best[..., None], axis=-1)[..., 0]

    return Projection(
        d_lat=pick(lat),
        th_ref=pick(head),
        s=pick(s_loc + sel.s0),
        piece=(first + best).astype(jnp.int32),
    )


class PieceFrame(NamedTuple):
    """Planning-time view of one piece (scalars): what :func:`lateral_and_heading` needs."""

    x0: Array
    y0: Array
    c0: Array  # cos(th0)
    s0: Array  # sin(th0)
    length: Array
    kappa: Array
    x1: Array  # end point
    y1: Array
    c1: Array  # cos(th1), end heading
    s1: Array


def piece_frames(pieces: Pieces, first: Array | int, window: int) -> list[PieceFrame]:
    """Scalar frames of pieces ``first .. first + window - 1`` (clipped to the track)."""
    K = pieces.x0.shape[0]
    window = min(window, K)
    first = jnp.clip(jnp.asarray(first, jnp.int32), 0, K - window)
    frames = []
    for i in range(window):
        x0, y0, th0, L, k = (
            jnp.asarray(a)[first + i] for a in (pieces.x0, pieces.y0, pieces.th0, pieces.length, pieces.kappa)
        )
        straight = jnp.abs(k) < 1e-9
        safe_k = jnp.where(straight, 1.0, k)
        th1 = th0 + k * L
        x1 = jnp.where(straight, x0 + L * jnp.cos(th0), x0 + (jnp.sin(th1) - jnp.sin(th0)) / safe_k)
        y1 = jnp.where(straight, y0 + L * jnp.sin(th0), y0 - (jnp.cos(th1) - jnp.cos(th0)) / safe_k)
        frames.append(PieceFrame(x0, y0, jnp.cos(th0), jnp.sin(th0), L, k, x1, y1, jnp.cos(th1), jnp.sin(th1)))
    return frames


def lateral_and_heading(
    frames: list[PieceFrame], px: Array, py: Array, hc: Array, hs: Array, xp=jnp
) -> tuple[Array, Array]:
    """Distance to the nearest track point and the wrapped heading error, without trig per piece.

    ``px, py`` positions and ``hc, hs`` = cos/sin of the heading, all of one shape;
    returns ``(distance (m), heading error (rad) in [-pi, pi])`` of that shape. The
    nearest point on an arc is the radial projection (no angle needed); the path
    tangent there is perpendicular to the radius. Cost: O(len(frames)) elementwise ops
    plus one ``atan2`` per point. ``xp=numpy`` runs the same arithmetic in NumPy.
    """
    atan2 = fastmath.atan2 if xp is jnp else xp.arctan2
    best_d2 = best_tc = best_ts = None
    for f in frames:
        dx, dy = px - f.x0, py - f.y0
        along = dx * f.c0 + dy * f.s0
        across = -dx * f.s0 + dy * f.c0
        straight = xp.abs(f.kappa) < 1e-9
        sign = xp.where(f.kappa < 0, -1.0, 1.0)
        # line: clamp the foot point to the segment
        s_line = xp.clip(along, 0.0, f.length)
        d2_line = (along - s_line) ** 2 + across**2
        # arc: centre r to the left; q = point - centre (start frame)
        r = 1.0 / xp.where(straight, 1.0, f.kappa)
        qx, qy = along, across - r
        rho2 = qx * qx + qy * qy
        rho = xp.sqrt(rho2)
        d2_circle = (rho - xp.abs(r)) ** 2
        # angular range: cross(r0, q) and cross(q, r1) in the turning sense; r0 = (0, -r)
        sweep = f.length * xp.abs(f.kappa)
        e_along = (f.x1 - f.x0) * f.c0 + (f.y1 - f.y0) * f.s0  # end point, start frame
        e_across = -(f.x1 - f.x0) * f.s0 + (f.y1 - f.y0) * f.c0
        r1x, r1y = e_along, e_across - r
        a_ok = sign * (0.0 * qy - (-r) * qx) >= 0.0  # cross(r0, q) = r0x qy - r0y qx
        b_ok = sign * (qx * r1y - qy * r1x) >= 0.0
        inside = xp.where(sweep <= xp.pi, a_ok & b_ok, a_ok | b_ok)
        d2_start = along**2 + across**2
        d2_end = (along - e_along) ** 2 + (across - e_across) ** 2
        d2_arc = xp.where(inside, d2_circle, xp.minimum(d2_start, d2_end))
        # tangent direction (world frame): on the arc, perpendicular to the radius in the
        # turning sense. Left unnormalized (length rho): only its direction matters, since
        # the heading error is an atan2 of two components scaled alike.
        tlx, tly = -qy * sign, qx * sign  # local frame
        t_arc_c = xp.where(inside, tlx * f.c0 - tly * f.s0, xp.where(d2_start <= d2_end, f.c0, f.c1))
        t_arc_s = xp.where(inside, tlx * f.s0 + tly * f.c0, xp.where(d2_start <= d2_end, f.s0, f.s1))
        d2 = xp.where(straight, d2_line, d2_arc)
        tc = xp.where(straight, f.c0, t_arc_c)
        ts = xp.where(straight, f.s0, t_arc_s)
        if best_d2 is None:
            best_d2, best_tc, best_ts = d2, tc, ts
        else:
            closer = d2 < best_d2
            best_d2 = xp.where(closer, d2, best_d2)
            best_tc = xp.where(closer, tc, best_tc)
            best_ts = xp.where(closer, ts, best_ts)
    d_th = atan2(best_tc * hs - best_ts * hc, best_tc * hc + best_ts * hs)
    return xp.sqrt(best_d2), d_th


def wrap_angle(a: Array) -> Array:
    """Wrap angles to ``[-pi, pi)``."""
    return (a + jnp.pi) % (2 * jnp.pi) - jnp.pi


# ---------------------------------------------------------------------------------------
# The tracks of the vehicle experiments (all lengths in metres).

S_RADIUS = 8.0
S_TRACK = Track(
    name="s",
    start=(0.0, 0.0, 0.0),
    segments=((6.0, 0.0), (S_RADIUS * math.pi / 2, 1 / S_RADIUS), (S_RADIUS * math.pi / 2, -1 / S_RADIUS), (8.0, 0.0)),
    # on the S's inflection point, slightly to the right of the path: pass it on the left
    obstacles=(Obstacle(cx=6.0 + S_RADIUS - 0.3, cy=S_RADIUS, half_length=0.8, half_width=1.0, yaw=math.pi / 2),),
)
"""Training track: straight, left quarter circle, right quarter circle, straight (~39 m);
one 1.6 m x 2.0 m obstacle on the inflection point."""

OVAL_RADIUS = 6.0
OVAL_TRACK = Track(
    name="oval",
    start=(0.0, 0.0, 0.0),
    segments=(
        (12.0, 0.0),
        (OVAL_RADIUS * math.pi, 1 / OVAL_RADIUS),
        (12.0, 0.0),
        (OVAL_RADIUS * math.pi - 2.0, 1 / OVAL_RADIUS),
    ),
    # on the far straight
    obstacles=(Obstacle(cx=6.0, cy=2 * OVAL_RADIUS + 0.3, half_length=1.0, half_width=0.8),),
)
"""Generalization track: an oval lap (two 12 m straights, two R = 6 m half circles,
ending 2 m before the start, ~60 m); one 2.0 m x 1.6 m obstacle on the far straight."""

EIGHT_RADIUS = 5.0
EIGHT_TRACK = Track(
    name="eight",
    start=(0.0, 0.0, math.pi / 4),
    segments=(
        (EIGHT_RADIUS, 0.0),
        (EIGHT_RADIUS * 1.5 * math.pi, 1 / EIGHT_RADIUS),
        (2 * EIGHT_RADIUS, 0.0),
        (EIGHT_RADIUS * 1.5 * math.pi, -1 / EIGHT_RADIUS),
        (EIGHT_RADIUS, 0.0),
    ),
    obstacles=(),
)
"""Test track: a figure-eight crossing itself at the start (~67 m), no obstacle."""

TRACKS = {t.name: t for t in (S_TRACK, OVAL_TRACK, EIGHT_TRACK)}

"""Procedurally generated tracks: the random track distribution and its gap rule.

A track chains ``straight`` pieces and circular ``arc`` pieces (piece lengths uniform in
``piece_length_range``, an arc's ``|kappa|`` uniform in ``[min_kappa, max_kappa]``, at most
``max_turn`` rad per arc) up to a total length uniform in ``length_range``, from the
origin at a uniform random heading. It carries ``k`` obstacles, ``k`` uniform in
``0 .. max_obstacles``, each a rectangle aligned with the path at its centre, on one side
of the path, reaching at most ``road_half_width - min_gap`` across the reference line.

**The gap rule.** The *road* is the band of Frenet lateral offsets ``|d| <= W``
(``W = road_half_width``) around the path. Every obstacle

1. covers one side of the road only: measured exactly in the Frenet frame of its piece
   (its corners and edge midpoints, so the bulge of a rectangle on an arc is included), it
   reaches at most ``W - min_gap`` past the reference line into the other side, so a
   corridor at least ``min_gap`` wide (default 1.6 m = the 0.6 m footprint width plus
   1.0 m) stays free there, and it does not reach past the road's edge on its own side;
2. lies, with ``along_margin`` metres before and after it, on one piece whose curvature
   is at most ``obstacle_max_kappa`` (1/8 per m), so that the free corridor, even at the
   inner road edge, has curvature ``kappa / (1 - kappa W) <= 0.18`` per m, well below the
   ``max_yaw_rate / v_ref = 0.5`` per m the vehicle can turn at its reference speed;
3. keeps ``obstacle_spacing`` metres of path (6 m) to the next obstacle and
   ``start_clearance`` (6 m) / ``goal_clearance`` (3 m) to the start / goal, so corridors
   never overlap and the vehicle has room to move from one side of the road to the other
   (a full swap of about 2.4 m needs about 4 m at the turning limit).

The path itself never comes back near itself: path points more than
``self_separation = (pi / 2) self_clearance`` metres apart along the path are at least
``self_clearance = 6 m > 2 W`` apart in the plane, so the roads of distant stretches do not
touch and an obstacle (inside its own road) never blocks another stretch. Tracks breaking a
rule are rejected and redrawn (at most ``max_attempts`` times), so every returned track
satisfies all of them by construction; ``tests/test_track_gen.py`` checks the result with
an independent footprint sweep. The named sets drawn from this distribution (training,
``dev``, ``val``, ``test``, ``ood``) are :mod:`~alpmbd.tasks.vehicle.seed_sets`.

Units: metres and radians. The generator runs on the host (NumPy), once per track, with a
NumPy generator seeded from the JAX key: the same key always gives the same track.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import numpy as np

from alpmbd import validation
from alpmbd.tasks.vehicle import tracks


@dataclasses.dataclass(frozen=True)
class TrackGenConfig:
    """The track distribution and the gap rule's constants (metres, radians, 1/m).

    Attributes:
      length_range: total path length, uniform in ``[low, high]`` (the S track is 39 m).
      piece_length_range: length of one piece before the turn cap, uniform in ``[low, high]``.
      straight_prob: probability that a piece is straight.
      min_kappa, max_kappa: an arc's ``|kappa|`` is uniform in ``[min_kappa, max_kappa]``.
      max_turn: an arc turns at most this much (rad).
      min_obstacles, max_obstacles: the obstacle count is uniform in ``min_obstacles .. max_obstacles``.
      obstacle_half_length_range, obstacle_half_width_range: half extents along / across the path.
      max_beside: an obstacle's inner edge lies at most this far beyond the reference line
        on its own side (the other end of its range is ``min_gap - road_half_width``, across it).
      road_half_width: half width ``W`` of the road band around the path.
      min_gap: width of the corridor every obstacle leaves free on the other side.
      obstacle_max_kappa: obstacles only on pieces with ``|kappa|`` up to this.
      along_margin: free path on the obstacle's piece before and after it.
      obstacle_spacing: free path between two obstacles.
      start_clearance, goal_clearance: free path after the start and before the goal.
      self_clearance: distance kept between path points ``self_separation`` apart along it.
      vehicle_length, vehicle_width, v_ref, max_yaw_rate: the vehicle the rule is sized for
        (the defaults of :class:`alpmbd.tasks.vehicle.VehicleParams`).
      max_attempts: redraws of a whole track before giving up.
    """

    length_range: tuple[float, float] = (30.0, 60.0)
    piece_length_range: tuple[float, float] = (4.0, 12.0)
    straight_prob: float = 0.35
    min_kappa: float = 0.04
    max_kappa: float = 0.25
    max_turn: float = 0.75 * math.pi
    max_obstacles: int = 3
    min_obstacles: int = 0
    obstacle_half_length_range: tuple[float, float] = (0.4, 1.2)
    obstacle_half_width_range: tuple[float, float] = (0.3, 1.0)
    max_beside: float = 0.6
    road_half_width: float = 2.5
    min_gap: float = 1.6
    obstacle_max_kappa: float = 0.125
    along_margin: float = 1.5
    obstacle_spacing: float = 6.0
    start_clearance: float = 6.0
    goal_clearance: float = 3.0
    self_clearance: float = 6.0
    vehicle_length: float = 1.0
    vehicle_width: float = 0.6
    v_ref: float = 3.0
    max_yaw_rate: float = 1.5
    max_attempts: int = 200

    def __post_init__(self) -> None:
        for name in ("length_range", "piece_length_range", "obstacle_half_length_range", "obstacle_half_width_range"):
            low, high = getattr(self, name)
            validation.check_positive(f"{name}[0]", low)
            validation.check_bounds(name, low, high)
        for name in ("min_kappa", "max_turn", "road_half_width", "min_gap", "obstacle_max_kappa", "v_ref"):
            validation.check_positive(name, getattr(self, name))
        for name in ("vehicle_length", "vehicle_width", "max_yaw_rate", "self_clearance", "along_margin"):
            validation.check_positive(name, getattr(self, name))
        if not 0.0 <= self.straight_prob <= 1.0:
            raise validation.InputError(f"straight_prob must lie in [0, 1], got {self.straight_prob!r}.")
        validation.check_int_at_least("max_obstacles", self.max_obstacles, 0)
        validation.check_int_at_least("min_obstacles", self.min_obstacles, 0)
        if self.min_obstacles > self.max_obstacles:
            raise validation.InputError(
                f"min_obstacles must be at most max_obstacles = {self.max_obstacles}, got {self.min_obstacles}."
            )
        validation.check_int_at_least("max_attempts", self.max_attempts, 1)
        turn_limit = self.max_yaw_rate / self.v_ref
        validation.check_half_open_interval("max_kappa", self.max_kappa, self.min_kappa, turn_limit)
        validation.check_open_interval("min_gap", self.min_gap, self.vehicle_width, self.road_half_width)
        validation.check_open_interval("road_half_width", self.road_half_width, 0.0, 1.0 / self.max_kappa)
        validation.check_open_interval("self_clearance", self.self_clearance, 2 * self.road_half_width, math.inf)
        corridor_kappa = self.obstacle_max_kappa / (1.0 - self.obstacle_max_kappa * self.road_half_width)
        if not 0 < corridor_kappa <= turn_limit:
            raise validation.InputError(
                f"obstacle_max_kappa = {self.obstacle_max_kappa:g} makes the corridor at the inner road edge curve "
                f"by {corridor_kappa:g} per m; it must be at most max_yaw_rate / v_ref = {turn_limit:g} per m."
            )

    @property
    def self_separation(self) -> float:
        """Arc-length separation (m) beyond which path points keep ``self_clearance`` apart."""
        return 0.5 * math.pi * self.self_clearance


# -- sampling the path ----------------------------------------------------------------------
def advance(x, y, th, s, k: float):
    """Pose after arc length ``s`` (m; float or array) along curvature ``k`` (1/m) from ``(x, y, th)``."""
    s = np.asarray(s, np.float64)
    if abs(k) < 1e-12:
        return x + s * np.cos(th), y + s * np.sin(th), th + 0.0 * s
    th1 = th + k * s
    return x + (np.sin(th1) - np.sin(th)) / k, y - (np.cos(th1) - np.cos(th)) / k, th1


def sample_poses(track: tracks.Track, spacing: float) -> np.ndarray:
    """Path poses every ``spacing`` metres from the start to the goal: ``(M, 4)`` rows ``[s, x, y, th]``."""
    validation.check_positive("spacing", spacing)
    stations = np.append(np.arange(0.0, track.length, spacing), track.length)
    out = np.empty((stations.size, 4))
    x, y, th = (float(v) for v in track.start)
    s0 = 0.0
    for i, (L, k) in enumerate(track.segments):
        last = i == len(track.segments) - 1
        sel = (stations >= s0) & ((stations <= s0 + L) if last else (stations < s0 + L))
        px, py, pth = advance(x, y, th, stations[sel] - s0, k)
        out[sel] = np.stack([stations[sel], px, py, pth], axis=-1)
        x, y, th = (float(v) for v in advance(x, y, th, L, k))
        s0 += L
    return out


def _random_segments(rng: np.random.Generator, cfg: TrackGenConfig) -> tuple[tuple[float, float], ...]:
    """Pieces ``(length, kappa)`` summing to a total length drawn from ``cfg.length_range``."""
    p_min, p_max = cfg.piece_length_range
    remaining = round(float(rng.uniform(*cfg.length_range)), 2)
    segments = []
    while remaining > 1e-9:
        kappa = 0.0
        if rng.random() >= cfg.straight_prob:
            kappa = round(float(rng.choice([-1.0, 1.0]) * rng.uniform(cfg.min_kappa, cfg.max_kappa)), 4)
        length = float(rng.uniform(p_min, p_max))
        if kappa:
            length = min(length, cfg.max_turn / abs(kappa))
        length = round(min(length, remaining), 2)
        if remaining - length < p_min:
            length = round(remaining, 2)
            if kappa and abs(kappa) * length > cfg.max_turn:
                kappa = 0.0
        segments.append((length, kappa))
        remaining = round(remaining - length, 2)
    return tuple(segments)


def clear_of_itself(track: tracks.Track, cfg: TrackGenConfig, spacing: float = 0.25) -> bool:
    """True when path points more than ``cfg.self_separation`` apart along it are ``cfg.self_clearance`` apart."""
    poses = sample_poses(track, spacing)
    s, xy = poses[:, 0], poses[:, 1:3]
    far_along = np.abs(s[:, None] - s[None, :]) > cfg.self_separation
    dist2 = np.sum((xy[:, None, :] - xy[None, :, :]) ** 2, axis=-1)
    return not np.any(far_along & (dist2 < cfg.self_clearance**2))


# -- placing obstacles ---------------------------------------------------------------------
def frenet_reach(obstacle: tracks.Obstacle, piece: tuple[float, float, float, float], side: int) -> tuple[float, float]:
    """How far an obstacle reaches across the reference line and outward, in the Frenet frame of one piece.

    ``piece = (x0, y0, th0, kappa)``; ``side`` is +1 (obstacle left of the path) or -1. The
    extremes of the lateral offset over a rectangle lie at its corners or at the midpoints
    of its long edges (the points nearest the arc's centre), so these six points give them
    exactly. Returns ``(inner, outer)`` (m): ``inner`` = the largest offset into the other
    side (negative when the obstacle stays clear of the line), ``outer`` = the largest
    offset on its own side.
    """
    x0, y0, th0, kappa = piece
    c, s = math.cos(obstacle.yaw), math.sin(obstacle.yaw)
    hl, hw = obstacle.half_length, obstacle.half_width
    local = np.asarray([(hl, hw), (hl, -hw), (-hl, hw), (-hl, -hw), (0.0, hw), (0.0, -hw)])
    wx = obstacle.cx + local[:, 0] * c - local[:, 1] * s - x0
    wy = obstacle.cy + local[:, 0] * s + local[:, 1] * c - y0
    along = wx * math.cos(th0) + wy * math.sin(th0)
    across = -wx * math.sin(th0) + wy * math.cos(th0)
    if abs(kappa) < 1e-12:
        d = across
    else:
        r = 1.0 / kappa
        d = r - math.copysign(1.0, r) * np.hypot(along, across - r)
    return float(np.max(-side * d)), float(np.max(side * d))


def _place_obstacles(
    rng: np.random.Generator, track: tracks.Track, count: int, cfg: TrackGenConfig
) -> tuple[tracks.Obstacle, ...] | None:
    """``count`` obstacles obeying the gap rule on ``track``'s path, or None when they do not fit."""
    pieces, s0 = [], 0.0
    x, y, th = (float(v) for v in track.start)
    for L, k in track.segments:
        pieces.append((x, y, th, k, s0, L))
        x, y, th = (float(v) for v in advance(x, y, th, L, k))
        s0 += L
    eligible = [p for p in pieces if abs(p[3]) <= cfg.obstacle_max_kappa]
    placed: list[tuple[float, tracks.Obstacle]] = []
    W = cfg.road_half_width
    for _ in range(count):
        for _try in range(50):
            if not eligible:
                return None
            hl = round(float(rng.uniform(*cfg.obstacle_half_length_range)), 3)
            hw = round(float(rng.uniform(*cfg.obstacle_half_width_range)), 3)
            px, py, pth, k, ps0, L = eligible[int(rng.integers(len(eligible)))]
            lo, hi = hl + cfg.along_margin, L - hl - cfg.along_margin
            if hi < lo:
                continue
            u = float(rng.uniform(lo, hi))
            sc = ps0 + u
            if sc - hl < cfg.start_clearance or sc + hl > track.length - cfg.goal_clearance:
                continue
            if any(abs(sc - so) < hl + o.half_length + cfg.obstacle_spacing for so, o in placed):
                continue
            side = int(rng.choice([-1, 1]))
            edge = float(rng.uniform(cfg.min_gap - W, cfg.max_beside))  # inner edge beyond the line
            cx, cy, cth = (float(v) for v in advance(px, py, pth, u, k))
            offset = side * (edge + hw)
            obstacle = tracks.Obstacle(
                cx=round(cx - offset * math.sin(cth), 3),
                cy=round(cy + offset * math.cos(cth), 3),
                half_length=hl,
                half_width=hw,
                yaw=round(math.remainder(cth, 2 * math.pi), 4),
            )
            inner, outer = frenet_reach(obstacle, (px, py, pth, k), side)
            if inner <= W - cfg.min_gap and outer <= W:
                placed.append((sc, obstacle))
                break
        else:
            return None
    return tuple(o for _, o in sorted(placed, key=lambda p: p[0]))


def _rng_from_key(key: jax.Array) -> np.random.Generator:
    data = np.asarray(jax.random.key_data(key))
    if data.ndim != 1:
        raise validation.InputError(f"key must be one PRNG key, got a batch of shape {data.shape[:-1]}.")
    return np.random.default_rng([int(v) for v in data.astype(np.uint32)])


def random_track(key: jax.Array, config: TrackGenConfig = TrackGenConfig(), name: str = "generated") -> tracks.Track:
    """A random track obeying the gap rule (module docstring); the same ``key`` gives the same track.

    Raises :class:`~alpmbd.validation.InputError` if ``config`` admits no track within
    ``config.max_attempts`` draws (never with the defaults: a handful of draws suffice).
    """
    rng = _rng_from_key(key)
    count = int(rng.integers(config.min_obstacles, config.max_obstacles + 1))
    for _ in range(config.max_attempts):
        start = (0.0, 0.0, round(float(rng.uniform(-math.pi, math.pi)), 4))
        path = tracks.Track(name=name, start=start, segments=_random_segments(rng, config))
        if not clear_of_itself(path, config):
            continue
        obstacles = _place_obstacles(rng, path, count, config)
        if obstacles is not None:
            return dataclasses.replace(path, obstacles=obstacles)
    raise validation.InputError(
        f"no track with {count} obstacles obeys the gap rule within max_attempts = {config.max_attempts} draws; "
        "allow more attempts or loosen the config."
    )


# -- checking a track ------------------------------------------------------------------------
def _rectangles_overlap(cx, cy, c, s, hl: float, hw: float, box: tracks.Obstacle) -> np.ndarray:
    """Separating-axis test of rectangles (centres ``cx, cy``, axes ``(c, s)``, half extents ``hl, hw``;
    broadcast arrays) against one obstacle -> bool of the broadcast shape.

    Two rectangles are disjoint iff, on one of their four edge normals, the distance between
    the centres' projections exceeds the sum of the two projected half widths.
    """
    bc, bs = math.cos(box.yaw), math.sin(box.yaw)
    dx, dy = box.cx - cx, box.cy - cy
    overlap = np.ones(np.broadcast(cx, cy, c, s).shape, bool)
    for nx, ny in ((c, s), (-s, c), (bc, bs), (-bs, bc)):
        r_self = hl * np.abs(c * nx + s * ny) + hw * np.abs(-s * nx + c * ny)
        r_box = box.half_length * np.abs(bc * nx + bs * ny) + box.half_width * np.abs(-bs * nx + bc * ny)
        overlap &= np.abs(dx * nx + dy * ny) <= r_self + r_box
    return overlap


def validate_track(
    track: tracks.Track,
    road_half_width: float = TrackGenConfig.road_half_width,
    vehicle_length: float = TrackGenConfig.vehicle_length,
    vehicle_width: float = TrackGenConfig.vehicle_width,
    spacing: float = 0.1,
    lateral_step: float = 0.05,
) -> None:
    """Raise :class:`~alpmbd.validation.InputError` when obstacles block the whole road somewhere.

    Every ``spacing`` metres along the path, the vehicle's footprint, oriented along the
    path, is tried at lateral offsets ``lateral_step`` apart with the footprint inside the
    road (``|d| <= road_half_width - vehicle_width / 2``); the road is blocked where none is
    clear of every obstacle. Generated tracks never are; tracks from files may be (an
    evaluation still runs them and reports the collisions).
    """
    validation.check_positive("lateral_step", lateral_step)
    validation.check_open_interval("vehicle_width", vehicle_width, 0.0, 2 * road_half_width)
    if not track.obstacles:
        return
    poses = sample_poses(track, spacing)
    reach = road_half_width - vehicle_width / 2
    offsets = np.linspace(-reach, reach, int(np.ceil(2 * reach / lateral_step)) + 1)
    centres = np.asarray([(o.cx, o.cy) for o in track.obstacles])
    radii = np.asarray([math.hypot(o.half_length, o.half_width) for o in track.obstacles])
    dist = np.linalg.norm(poses[:, None, 1:3] - centres[None], axis=-1)
    poses = poses[np.any(dist <= road_half_width + math.hypot(vehicle_length, vehicle_width) / 2 + radii, axis=1)]
    c, s = np.cos(poses[:, 3:4]), np.sin(poses[:, 3:4])
    cx, cy = poses[:, 1:2] - offsets * s, poses[:, 2:3] + offsets * c
    blocked = np.zeros(cx.shape, bool)
    for o in track.obstacles:
        blocked |= _rectangles_overlap(cx, cy, c, s, vehicle_length / 2, vehicle_width / 2, o)
    full = np.all(blocked, axis=1)
    if np.any(full):
        at = float(poses[int(np.argmax(full)), 0])
        raise validation.InputError(
            f"track {track.name!r}: obstacles block the whole road at arc length {at:.1f} m (no {vehicle_length:g} m x "
            f"{vehicle_width:g} m footprint along the path fits within {road_half_width:g} m of it)."
        )

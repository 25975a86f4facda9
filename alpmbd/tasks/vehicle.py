"""Kinematic-vehicle trajectory tracking with obstacles (paper Table II).

State ``[x, y, th, v]`` (m, m, rad, m/s); controls ``(a, w)`` (m/s^2, rad/s) mapped from the
sampler's normalized box ``[-1, 1]^2`` to the bounds below. Dynamics (explicit Euler)::

    x' = x + v cos(th) dt,  y' = y + v sin(th) dt,  th' = th + w dt,  v' = v + a dt

Per-step reward, evaluated at the state after the control::

    r = -w_lat |d_lat| - w_yaw (th - th_ref)^2 - w_v (v - v_ref)^2 - w_col 1[collision]

with ``th - th_ref`` wrapped to ``[-pi, pi)`` and collision = the vehicle's rectangular
footprint overlapping an obstacle rectangle (separating-axis test). The planner scores a
control sequence by the mean per-step reward over its horizon; the episode score is the
summed reward. A horizon is rolled out in closed form with cumulative sums (no sequential
loop over the ``H`` steps), which keeps a whole MPC control step cheap.

All numbers are fixed across methods (:class:`VehicleParams`); the docs list them.
:class:`VehicleTask` is a :class:`~alpmbd.tasks.base.SchedulableTask`: besides the MPC
interface it gives the scheduler's observation and its scale, random training starts
along the track (:class:`StartDistribution`) and the critic's features.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import fastmath, validation
from alpmbd.tasks import tracks as tracks_lib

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


class VehicleState(NamedTuple):
    """Environment state (a pytree; batch it with ``vmap``).

    Attributes:
      pose: ``(4,)`` ``[x, y, th, v]``.
      piece: current track piece (int32), the start of the query window.
      progress: arc length of the nearest track point (m).
      t: steps taken (int32).
      done: reached the goal or the step limit.
      reached_goal: reached the goal.
      nonfinite: a state became non-finite (the episode is invalid).
    """

    pose: Array
    piece: Array
    progress: Array
    t: Array
    done: Array
    reached_goal: Array
    nonfinite: Array


OBSERVATION_SCALE = (1.0, 0.5, 1.0, 10.0, 10.0)
"""Scales of the observation ``(d_lat [m], d_th [rad], d_vel [m/s], dx_obs [m], dy_obs [m])``."""


class StepMetrics(NamedTuple):
    """Per-step outputs of :meth:`VehicleTask.step` (scalars)."""

    reward: Array
    d_lat: Array
    d_th: Array
    d_vel: Array
    collision: Array


def _obb_overlap(cx, cy, c1, s1, hl, hw, obstacle: Array, xp=jnp) -> Array:
    """Separating-axis test: vehicle rectangles (centre, cos/sin of yaw, half extents;
    broadcast arrays) against one obstacle ``(5,)`` ``[cx, cy, half_length, half_width, yaw]``."""
    ox, oy, ohl, ohw, oyaw = (obstacle[i] for i in range(5))
    dx, dy = ox - cx, oy - cy
    c2, s2 = xp.cos(oyaw), xp.sin(oyaw)
    # relative rotation of the obstacle in the vehicle frame
    cr, sr = c1 * c2 + s1 * s2, s1 * c2 - c1 * s2
    acr, asr = xp.abs(cr), xp.abs(sr)
    # offset in each box's frame
    dv_x, dv_y = dx * c1 + dy * s1, -dx * s1 + dy * c1
    do_x, do_y = dx * c2 + dy * s2, -dx * s2 + dy * c2
    sep = (
        (xp.abs(dv_x) > hl + ohl * acr + ohw * asr)
        | (xp.abs(dv_y) > hw + ohl * asr + ohw * acr)
        | (xp.abs(do_x) > ohl + hl * acr + hw * asr)
        | (xp.abs(do_y) > ohw + hl * asr + hw * acr)
    )
    return ~sep


@dataclasses.dataclass(frozen=True)
class VehicleTask:
    """A track plus the fixed vehicle parameters: reset, step, planning reward, observation.

    Attributes:
      track: the reference path and its obstacles.
      params: the task constants.
      start_distribution: where :meth:`random_start` puts training episodes.
    """

    track: tracks_lib.Track
    params: VehicleParams = VehicleParams()
    start_distribution: StartDistribution = StartDistribution()

    control_dim = 2
    observation_scale = OBSERVATION_SCALE

    @property
    def max_steps(self) -> int:
        """Episode step limit."""
        p = self.params
        return int(np.ceil(p.max_steps_factor * self.track.length / (p.v_ref * p.dt)))

    def _pieces(self) -> tracks_lib.Pieces:
        return self.track.pieces()

    def _obstacles(self) -> Array:
        if not self.track.obstacles:
            return jnp.zeros((0, 5), jnp.float32)
        return jnp.asarray(np.stack([o.as_array() for o in self.track.obstacles]))

    # -- controls ------------------------------------------------------------------
    def to_physical(self, u: Array) -> Array:
        """Normalized controls ``(..., 2)`` in ``[-1, 1]`` -> ``(a, w)`` in their bounds."""
        lo = jnp.asarray([self.params.accel_bounds[0], self.params.yaw_rate_bounds[0]], jnp.float32)
        hi = jnp.asarray([self.params.accel_bounds[1], self.params.yaw_rate_bounds[1]], jnp.float32)
        return lo + (jnp.clip(u, -1.0, 1.0) + 1.0) * 0.5 * (hi - lo)

    # -- episode -------------------------------------------------------------------
    def reset(self, pose: Array | None = None) -> VehicleState:
        """Start at the track's start pose with ``v = v_ref`` (or at ``pose`` ``[x, y, th, v]``)."""
        if pose is None:
            x, y, th = self.track.start
            pose = jnp.asarray([x, y, th, self.params.v_ref], jnp.float32)
        else:
            pose = jnp.asarray(pose, jnp.float32)
            self.check_pose(pose)
        proj = tracks_lib.project(self._pieces(), pose[:2], 0, self.params.window)
        return VehicleState(
            pose=pose,
            piece=proj.piece,
            progress=proj.s,
            t=jnp.int32(0),
            done=jnp.bool_(False),
            reached_goal=jnp.bool_(False),
            nonfinite=jnp.bool_(False),
        )

    def check_pose(self, pose: Array) -> None:
        """Raise :class:`~alpmbd.validation.InputError` for a pose off the map or not finite."""
        if not validation.is_concrete(pose):
            return
        p = np.asarray(pose, float)
        validation.check_shape("pose", p.shape, (4,))
        xmin, xmax, ymin, ymax = self.track.bounds()
        if not (np.all(np.isfinite(p)) and xmin <= p[0] <= xmax and ymin <= p[1] <= ymax):
            raise validation.InputError(
                f"initial pose {p.tolist()} is off the map: x must lie in [{xmin:.1f}, {xmax:.1f}] "
                f"and y in [{ymin:.1f}, {ymax:.1f}] (m), all values finite."
            )

    def _reward_terms(self, x, y, th, v, c, sn, frames) -> tuple[Array, Array, Array, Array]:
        """Reward and its terms at poses given as arrays of one shape (``c, sn`` = cos/sin ``th``).

        ``frames``: the query window, :func:`alpmbd.tasks.tracks.piece_frames` at the current piece.
        """
        p = self.params
        d_lat, d_th = tracks_lib.lateral_and_heading(frames, x, y, c, sn)
        collision = self._collides(x, y, c, sn)
        reward = -p.w_lat * d_lat - p.w_yaw * d_th**2 - p.w_v * (v - p.v_ref) ** 2 - p.w_col * collision
        return reward, d_lat, d_th, collision

    def _frames(self, piece: Array) -> list[tracks_lib.PieceFrame]:
        return tracks_lib.piece_frames(self._pieces(), piece, self.params.window)

    def _collides(self, x, y, c, sn) -> Array:
        hit = jnp.zeros(jnp.shape(x), bool)
        obstacles = self._obstacles()
        for i in range(obstacles.shape[0]):
            hit = hit | _obb_overlap(x, y, c, sn, self.params.length / 2, self.params.width / 2, obstacles[i])
        return hit

    def collides(self, pose: Array) -> Array:
        """Footprint of poses ``(..., 4)`` overlaps any obstacle -> bool ``(...)``."""
        th = pose[..., 2]
        return self._collides(pose[..., 0], pose[..., 1], jnp.cos(th), jnp.sin(th))

    def step(self, state: VehicleState, u: Array) -> tuple[VehicleState, StepMetrics]:
        """Apply the normalized control ``u`` ``(2,)``; a finished episode stays as it is (reward 0)."""
        p = self.params
        a, w = self.to_physical(u)
        x, y, th, v = state.pose
        pose = jnp.stack([x + v * jnp.cos(th) * p.dt, y + v * jnp.sin(th) * p.dt, th + w * p.dt, v + a * p.dt])
        proj = tracks_lib.project(self._pieces(), pose[:2], state.piece, p.window)
        reward, d_lat, d_th, collision = self._reward_terms(
            pose[0], pose[1], pose[2], pose[3], jnp.cos(pose[2]), jnp.sin(pose[2]), self._frames(state.piece)
        )
        nonfinite = ~jnp.all(jnp.isfinite(pose))
        t = state.t + 1
        reached = proj.s >= self.track.length - p.goal_tolerance
        done = reached | (t >= self.max_steps) | nonfinite
        new = VehicleState(
            pose=pose,
            piece=jnp.maximum(state.piece, proj.piece),
            progress=proj.s,
            t=t,
            done=done,
            reached_goal=reached,
            nonfinite=nonfinite,
        )
        metrics = StepMetrics(reward=reward, d_lat=d_lat, d_th=d_th, d_vel=pose[3] - p.v_ref, collision=collision)
        frozen = jax.tree_util.tree_map(lambda old, nw: jnp.where(state.done, old, nw), state, new)
        zero = jax.tree_util.tree_map(lambda m: jnp.where(state.done, jnp.zeros_like(m), m), metrics)
        return frozen, zero

    # -- planning ------------------------------------------------------------------
    def _rollout_arrays(self, pose: Array, U: Array) -> tuple[Array, ...]:
        """``(x, y, th, v, cos th, sin th)`` after each control, each ``U.shape[:-1]`` (``(N, H)``).

        Closed form of the Euler recursion, two matrix products in all (cheaper on a CPU
        than ``cumsum`` or a loop over ``H``): ``[w; a] @ tri`` gives every heading change
        and speed (``tri`` upper triangular, times ``dt``), and ``[v cos th; v sin th] @
        strict`` every position (``strict``: strictly upper triangular, as position ``h``
        uses the heading and speed *before* control ``h``; the initial pose's term is added
        separately). Headings are ``th0 + dth`` with ``|dth| <= H dt max|w|``, so their
        sin/cos are :func:`~alpmbd.fastmath.sincos_bounded` of ``dth`` rotated by ``th0``.
        """
        p = self.params
        dt = p.dt
        lead, H = U.shape[:-2], U.shape[-2]
        rows = math.prod(lead)
        tri = jnp.asarray(np.triu(np.ones((H, H), np.float32)) * dt)  # x @ tri = dt * cumsum(x)
        strict = jnp.asarray(np.triu(np.ones((H, H), np.float32), 1) * dt)
        wa = jnp.moveaxis(self.to_physical(U)[..., ::-1], -1, 0).reshape(2 * rows, H)  # rows [w; a]
        sums = (wa @ tri).reshape(2, *lead, H)
        dth, v = sums[0], pose[3] + sums[1]
        max_turn = H * dt * max(abs(b) for b in p.yaw_rate_bounds)
        sd, cd = fastmath.sincos_bounded(dth, max_turn)
        c0, s0 = jnp.cos(pose[2]), jnp.sin(pose[2])
        c, sn = c0 * cd - s0 * sd, s0 * cd + c0 * sd
        moves = (jnp.stack([v * c, v * sn]).reshape(2 * rows, H) @ strict).reshape(2, *lead, H)
        x = pose[0] + dt * pose[3] * c0 + moves[0]
        y = pose[1] + dt * pose[3] * s0 + moves[1]
        return x, y, pose[2] + dth, v, c, sn

    def rollout(self, pose: Array, U: Array) -> Array:
        """Poses after each control: ``pose (4,)``, normalized ``U (N, H, 2)`` -> ``(N, H, 4)``."""
        x, y, th, v, _, _ = self._rollout_arrays(pose, U)
        return jnp.stack([x, y, th, v], axis=-1)

    def plan_reward(self, state: VehicleState):
        """The planner's batched reward at ``state``: ``(N, H, 2) -> (N,)`` mean per-step reward."""

        frames = self._frames(state.piece)  # once per solve, outside the sampler's loop

        def reward(U: Array) -> Array:
            r, _, _, _ = self._reward_terms(*self._rollout_arrays(state.pose, U), frames)
            return jnp.mean(r, axis=-1)

        return reward

    def observation(self, state: VehicleState) -> Array:
        """Scheduler input ``(d_lat, d_th, d_vel, dx_obs, dy_obs)``, shape ``(5,)``.

        ``(dx_obs, dy_obs)`` is the nearest obstacle's centre in the vehicle frame (m);
        far away (100, 0) when the track has none.
        """
        proj = tracks_lib.project(self._pieces(), state.pose[:2], state.piece, self.params.window)
        x, y, th, v = state.pose
        obstacles = self._obstacles()
        if obstacles.shape[0]:
            dxw, dyw = obstacles[:, 0] - x, obstacles[:, 1] - y
            nearest = jnp.argmin(dxw**2 + dyw**2)
            dxw, dyw = dxw[nearest], dyw[nearest]
            dx = jnp.cos(th) * dxw + jnp.sin(th) * dyw
            dy = -jnp.sin(th) * dxw + jnp.cos(th) * dyw
        else:
            dx, dy = jnp.float32(100.0), jnp.float32(0.0)
        d_th = tracks_lib.wrap_angle(th - proj.th_ref)
        return jnp.stack([proj.d_lat, d_th, v - self.params.v_ref, dx, dy])

    # -- scheduler training --------------------------------------------------------
    def _start_table(self) -> Array:
        """Reference poses ``[x, y, yaw, piece]`` every 0.25 m over the start span, ``(M, 4)``."""
        span = self.start_distribution.span * self.track.length
        grid = np.arange(0.0, span + 1e-9, 0.25) if span > 0 else np.zeros(1)
        return jnp.asarray([self.track.pose_at(float(s)) for s in grid], jnp.float32)

    def random_start(self, key: Array) -> VehicleState:
        """A training start drawn from :attr:`start_distribution`; ``key`` is raw ``(2,)`` uint32 key data."""
        start = self.start_distribution
        table = self._start_table()
        k_s, k_l, k_h, k_v = jax.random.split(key, 4)
        x, y, th, piece = table[jax.random.randint(k_s, (), 0, table.shape[0])]
        lat = start.lateral * jax.random.uniform(k_l, (), minval=-1.0, maxval=1.0)
        dth = start.heading * jax.random.uniform(k_h, (), minval=-1.0, maxval=1.0)
        v = self.params.v_ref * jax.random.uniform(k_v, (), minval=start.speed_min, maxval=1.0)
        pose = jnp.stack([x - lat * jnp.sin(th), y + lat * jnp.cos(th), th + dth, v]).astype(jnp.float32)
        state = self.reset(pose)
        proj = tracks_lib.project(self._pieces(), pose[:2], piece.astype(jnp.int32), self.params.window)
        return state._replace(piece=proj.piece, progress=proj.s)

    def critic_features(self, state: VehicleState) -> Array:
        """Training-only critic inputs ``(2,)``: progress along the track and elapsed time, in [0, 1]."""
        progress = state.progress / self.track.length
        elapsed = state.t.astype(jnp.float32) / self.max_steps
        return jnp.clip(jnp.stack([progress, elapsed]), 0.0, 1.5)


def make_task(
    track: str, params: VehicleParams | None = None, start_distribution: StartDistribution | None = None
) -> VehicleTask:
    """The vehicle task on a named track (``s``, ``oval``, ``eight``)."""
    validation.check_choice("track", track, tuple(tracks_lib.TRACKS))
    return VehicleTask(tracks_lib.TRACKS[track], params or VehicleParams(), start_distribution or StartDistribution())

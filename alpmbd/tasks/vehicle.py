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
The track is data inside the state (:class:`~alpmbd.tasks.track_io.TrackData`: padded
pieces and obstacles with masks), so states on different tracks run side by side under
one ``jit``/``vmap``. :class:`VehicleTask` is a :class:`~alpmbd.tasks.base.SchedulableTask`:
besides the MPC interface it gives the scheduler's observation (``paper`` or ``preview``)
and its scale, random training starts on a track drawn from a bank of training tracks
(:class:`StartDistribution`) and the critic's features.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import fastmath, validation
from alpmbd.tasks import track_io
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
      track: the track driven, as fixed-size arrays (:class:`~alpmbd.tasks.track_io.TrackData`);
        reward, observation and step limit read it, so states on different tracks batch.
      max_steps: this episode's step limit (int32), from the track's length.
    """

    pose: Array
    piece: Array
    progress: Array
    t: Array
    done: Array
    reached_goal: Array
    nonfinite: Array
    track: track_io.TrackData
    max_steps: Array


TEMPERATURE = 0.03
"""The vehicle task's weighting temperature ``lambda``, the same for every softmax method
(VP-MBD, LP-MBD, MPPI and the solves of ALP/AVP; CEM's elite mean does not use one).

Chosen on the 20 validation tracks (never the test set): LP-MBD (``sigma_max`` 0.3, ``T`` 17)
and VP-MBD (``T`` 17) at lambda in {0.01, 0.03, 0.1, 0.3, 1} scored best at 0.03
(``evals/val20``, ``docs/adaptive.md``). Earlier results (Table II before this choice, the
first held-out sweep) used the sampler's generic default 0.1 and say so in their configs."""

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


@functools.lru_cache(maxsize=8)
def _stacked(track_list: tuple[tracks_lib.Track, ...], max_pieces: int, max_obstacles: int) -> track_io.TrackData:
    return track_io.stack_tracks(track_list, max_pieces, max_obstacles)


def curvature_at(data: track_io.TrackData, s: Array) -> Array:
    """Reference curvature (1/m) at arc lengths ``s`` (any shape) of a track; 0 past the goal."""
    p = jax.tree_util.tree_map(jnp.asarray, data.pieces)
    on = (p.s0 <= s[..., None]) & data.piece_mask
    index = jnp.clip(jnp.sum(on, axis=-1) - 1, 0, data.num_pieces - 1)
    return jnp.where(s < data.length, p.kappa[index], 0.0)


@dataclasses.dataclass(frozen=True)
class VehicleTask:
    """A track plus the fixed vehicle parameters: reset, step, planning reward, observation.

    The track a state drives is data inside the state (:attr:`VehicleState.track`):
    :meth:`reset` puts :attr:`track` there unless given another, and :meth:`random_start`
    draws a track from :attr:`train_tracks` when there are any, so one compiled function
    runs a batch of different tracks.

    Attributes:
      track: the default track (of :meth:`reset` and, without ``train_tracks``, of
        :meth:`random_start`).
      params: the task constants.
      start_distribution: where :meth:`random_start` puts training episodes.
      observation_kind: what :meth:`observation` returns, one of :data:`OBSERVATIONS`.
      train_tracks: tracks :meth:`random_start` draws from, uniformly, one per episode
        (empty: always :attr:`track`).
    """

    track: tracks_lib.Track
    params: VehicleParams = VehicleParams()
    start_distribution: StartDistribution = StartDistribution()
    observation_kind: str = "paper"
    train_tracks: tuple[tracks_lib.Track, ...] = ()

    control_dim = 2

    def __post_init__(self) -> None:
        validation.check_choice("observation", self.observation_kind, OBSERVATIONS)

    @property
    def observation_scale(self) -> tuple[float, ...]:
        """Per-component scale of :meth:`observation` (:data:`PAPER_SCALE` or :data:`PREVIEW_SCALE`)."""
        return OBSERVATION_SCALES[self.observation_kind]

    @property
    def padding(self) -> tuple[int, int]:
        """``(max_pieces, max_obstacles)`` of every state's track arrays.

        The largest of :attr:`track` and :attr:`train_tracks`.
        """
        every = (self.track, *self.train_tracks)
        return max(len(t.segments) + 1 for t in every), max(len(t.obstacles) for t in every)

    def track_data(self, track: tracks_lib.Track | None = None) -> track_io.TrackData:
        """``track`` (default :attr:`track`) as arrays padded to :attr:`padding`."""
        return track_io.track_data(track or self.track, *self.padding)

    def step_limit(self, length: Array | float) -> Array:
        """Step limit (int32) of a track ``length`` metres long: ``ceil(max_steps_factor * length / (v_ref dt))``."""
        p = self.params
        per_metre = jnp.float32(p.max_steps_factor / (p.v_ref * p.dt))
        return jnp.ceil(jnp.asarray(length, jnp.float32) * per_metre).astype(jnp.int32)

    @property
    def max_steps(self) -> int:
        """Episode step limit on :attr:`track`."""
        p = self.params
        per_metre = np.float32(p.max_steps_factor / (p.v_ref * p.dt))
        return int(np.ceil(np.float32(self.track.length) * per_metre))  # step_limit's float32 arithmetic

    # -- controls ------------------------------------------------------------------
    def to_physical(self, u: Array) -> Array:
        """Normalized controls ``(..., 2)`` in ``[-1, 1]`` -> ``(a, w)`` in their bounds."""
        lo = jnp.asarray([self.params.accel_bounds[0], self.params.yaw_rate_bounds[0]], jnp.float32)
        hi = jnp.asarray([self.params.accel_bounds[1], self.params.yaw_rate_bounds[1]], jnp.float32)
        return lo + (jnp.clip(u, -1.0, 1.0) + 1.0) * 0.5 * (hi - lo)

    # -- episode -------------------------------------------------------------------
    def reset(self, pose: Array | None = None, track: track_io.TrackData | None = None) -> VehicleState:
        """Start on ``track`` (default :attr:`track`) at its start pose and ``v = v_ref``, or at ``pose``.

        ``track`` is a :class:`~alpmbd.tasks.track_io.TrackData` (any padding; a batch of
        them under ``vmap``); a given ``pose`` is checked against :attr:`track`'s map only
        when ``track`` is not given.
        """
        data = jax.tree_util.tree_map(jnp.asarray, self.track_data() if track is None else track)
        if pose is None:
            pose = jnp.concatenate([data.start, jnp.full((1,), self.params.v_ref, jnp.float32)])
        else:
            pose = jnp.asarray(pose, jnp.float32)
            if track is None:
                self.check_pose(pose)
        first = track_io.window_first(data, 0, self.params.window)
        proj = tracks_lib.project(data.pieces, pose[:2], first, self.params.window)
        return VehicleState(
            pose=pose,
            piece=proj.piece,
            progress=proj.s,
            t=jnp.int32(0),
            done=jnp.bool_(False),
            reached_goal=jnp.bool_(False),
            nonfinite=jnp.bool_(False),
            track=data,
            max_steps=self.step_limit(data.length),
        )

    def check_pose(self, pose: Array) -> None:
        """Raise :class:`~alpmbd.validation.InputError` for a pose off :attr:`track`'s map or not finite."""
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

    def _reward_terms(self, x, y, th, v, c, sn, frames, obstacles) -> tuple[Array, Array, Array, Array]:
        """Reward and its terms at poses given as arrays of one shape (``c, sn`` = cos/sin ``th``).

        ``frames``: the query window (:meth:`_frames`); ``obstacles``: ``(M, 5)`` rows.
        """
        p = self.params
        d_lat, d_th = tracks_lib.lateral_and_heading(frames, x, y, c, sn)
        collision = self._collides(x, y, c, sn, obstacles)
        reward = -p.w_lat * d_lat - p.w_yaw * d_th**2 - p.w_v * (v - p.v_ref) ** 2 - p.w_col * collision
        return reward, d_lat, d_th, collision

    def _frames(self, state: VehicleState) -> list[tracks_lib.PieceFrame]:
        first = track_io.window_first(state.track, state.piece, self.params.window)
        return tracks_lib.piece_frames(state.track.pieces, first, self.params.window)

    def _project(self, state: VehicleState, xy: Array) -> tracks_lib.Projection:
        first = track_io.window_first(state.track, state.piece, self.params.window)
        return tracks_lib.project(state.track.pieces, xy, first, self.params.window)

    def _collides(self, x, y, c, sn, obstacles: Array) -> Array:
        """Padding obstacles (zero size, far away) never overlap, so no mask is needed."""
        hit = jnp.zeros(jnp.shape(x), bool)
        for i in range(obstacles.shape[0]):
            hit = hit | _obb_overlap(x, y, c, sn, self.params.length / 2, self.params.width / 2, obstacles[i])
        return hit

    def collides(self, pose: Array, track: track_io.TrackData | None = None) -> Array:
        """Footprint of poses ``(..., 4)`` overlaps an obstacle of ``track`` (default :attr:`track`): bool ``(...)``."""
        data = self.track_data() if track is None else track
        th = pose[..., 2]
        return self._collides(pose[..., 0], pose[..., 1], jnp.cos(th), jnp.sin(th), data.obstacles)

    def step(self, state: VehicleState, u: Array) -> tuple[VehicleState, StepMetrics]:
        """Apply the normalized control ``u`` ``(2,)``; a finished episode stays as it is (reward 0)."""
        p = self.params
        a, w = self.to_physical(u)
        x, y, th, v = state.pose
        pose = jnp.stack([x + v * jnp.cos(th) * p.dt, y + v * jnp.sin(th) * p.dt, th + w * p.dt, v + a * p.dt])
        proj = self._project(state, pose[:2])
        reward, d_lat, d_th, collision = self._reward_terms(
            pose[0],
            pose[1],
            pose[2],
            pose[3],
            jnp.cos(pose[2]),
            jnp.sin(pose[2]),
            self._frames(state),
            state.track.obstacles,
        )
        nonfinite = ~jnp.all(jnp.isfinite(pose))
        t = state.t + 1
        reached = proj.s >= state.track.length - p.goal_tolerance
        done = reached | (t >= state.max_steps) | nonfinite
        new = state._replace(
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

        frames = self._frames(state)  # once per solve, outside the sampler's loop
        obstacles = state.track.obstacles

        def reward(U: Array) -> Array:
            r, _, _, _ = self._reward_terms(*self._rollout_arrays(state.pose, U), frames, obstacles)
            return jnp.mean(r, axis=-1)

        return reward

    # -- scheduler -----------------------------------------------------------------
    def _tracking_errors(self, state: VehicleState) -> tuple[Array, Array, Array]:
        proj = self._project(state, state.pose[:2])
        d_th = tracks_lib.wrap_angle(state.pose[2] - proj.th_ref)
        return proj.d_lat, d_th, state.pose[3] - self.params.v_ref

    def _obstacles_in_vehicle_frame(self, state: VehicleState) -> tuple[Array, Array, Array]:
        """Centres ``(dx, dy)`` (m, vehicle frame) and lateral half-extents (m) of every obstacle row, each ``(M,)``."""
        x, y, th, _ = state.pose
        ob = state.track.obstacles
        c, s = jnp.cos(th), jnp.sin(th)
        dxw, dyw = ob[:, 0] - x, ob[:, 1] - y
        dx, dy = c * dxw + s * dyw, -s * dxw + c * dyw
        rel = ob[:, 4] - th
        extent = jnp.abs(jnp.sin(rel)) * ob[:, 2] + jnp.abs(jnp.cos(rel)) * ob[:, 3]
        return dx, dy, extent

    def observation(self, state: VehicleState) -> Array:
        """The scheduler's input, by :attr:`observation_kind`.

        ``paper`` (5,): ``(d_lat, d_th, d_vel, dx_obs, dy_obs)`` -- tracking errors (m, rad,
        m/s) and the nearest obstacle's centre in the vehicle frame (m); ``(100, 0)`` on a
        track without obstacles.

        ``preview`` (13,): ``(d_lat, d_th, d_vel)``, then for the two nearest obstacles
        *ahead* (centre at most 1 m behind the vehicle; nearest first) ``(dx, dy, e)`` --
        centre in the vehicle frame and the half-extent across the vehicle's heading (m),
        :data:`NO_OBSTACLE` for an empty slot -- then the reference curvature (1/m) at
        :data:`PREVIEW_DISTANCES` metres ahead of the vehicle's progress, and the speed (m/s).
        """
        d_lat, d_th, d_vel = self._tracking_errors(state)
        dx, dy, extent = self._obstacles_in_vehicle_frame(state)
        mask = state.track.obstacle_mask
        if self.observation_kind == "paper":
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
        ahead = state.progress + jnp.asarray(PREVIEW_DISTANCES, jnp.float32)
        kappa = curvature_at(state.track, ahead)
        return jnp.concatenate([jnp.stack([d_lat, d_th, d_vel, *slots]), kappa, state.pose[3:4]])

    # -- scheduler training --------------------------------------------------------
    def start_pose(self, data: track_io.TrackData, s: Array) -> tuple[Array, Array]:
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

    def random_start(self, key: Array) -> VehicleState:
        """A training start: a track (from :attr:`train_tracks` if any), then a pose from :attr:`start_distribution`.

        ``key`` is raw ``(2,)`` uint32 key data. The arc length is uniform on a 0.25 m grid
        over ``[0, span * length]`` of the drawn track.
        """
        start = self.start_distribution
        k_s, k_l, k_h, k_v, k_track = jax.random.split(key, 5)
        if self.train_tracks:
            bank = _stacked(self.train_tracks, *self.padding)
            index = jax.random.randint(k_track, (), 0, len(self.train_tracks))
            data = jax.tree_util.tree_map(lambda a: jnp.asarray(a)[index], bank)
        else:
            data = self.track_data()
        grid_points = jnp.floor(start.span * data.length / 0.25 + 1e-6).astype(jnp.int32) + 1
        s = 0.25 * jax.random.randint(k_s, (), 0, grid_points).astype(jnp.float32)
        (x, y, th), piece = self.start_pose(data, s)
        lat = start.lateral * jax.random.uniform(k_l, (), minval=-1.0, maxval=1.0)
        dth = start.heading * jax.random.uniform(k_h, (), minval=-1.0, maxval=1.0)
        v = self.params.v_ref * jax.random.uniform(k_v, (), minval=start.speed_min, maxval=1.0)
        pose = jnp.stack([x - lat * jnp.sin(th), y + lat * jnp.cos(th), th + dth, v]).astype(jnp.float32)
        state = self.reset(pose, data)
        proj = tracks_lib.project(
            data.pieces, pose[:2], track_io.window_first(data, piece, self.params.window), self.params.window
        )
        return state._replace(piece=proj.piece, progress=proj.s)

    def critic_features(self, state: VehicleState) -> Array:
        """Training-only critic inputs ``(2,)``: progress along the track and elapsed time, in [0, 1]."""
        progress = state.progress / state.track.length
        elapsed = state.t.astype(jnp.float32) / state.max_steps
        return jnp.clip(jnp.stack([progress, elapsed]), 0.0, 1.5)


def make_task(
    track: str | tracks_lib.Track,
    params: VehicleParams | None = None,
    start_distribution: StartDistribution | None = None,
    observation: str = "paper",
    train_tracks: tuple[tracks_lib.Track, ...] = (),
) -> VehicleTask:
    """The vehicle task on a track: a registered name (``s``, ``oval``, ``eight``), a ``.json``
    track file, or a :class:`~alpmbd.tasks.tracks.Track`."""
    resolved = track if isinstance(track, tracks_lib.Track) else track_io.resolve_track(track)
    return VehicleTask(
        resolved,
        params or VehicleParams(),
        start_distribution or StartDistribution(),
        observation_kind=observation,
        train_tracks=tuple(train_tracks),
    )

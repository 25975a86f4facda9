"""Kinematic-vehicle trajectory tracking with obstacles (paper Table II): the task.

State ``[x, y, th, v]`` (m, m, rad, m/s); controls ``(a, w)`` (m/s^2, rad/s) mapped from the
sampler's normalized box ``[-1, 1]^2`` to the bounds of :class:`VehicleParams`. Dynamics
(explicit Euler, :mod:`~alpmbd.tasks.vehicle.dynamics`)::

    x' = x + v cos(th) dt,  y' = y + v sin(th) dt,  th' = th + w dt,  v' = v + a dt

Per-step reward, evaluated at the state after the control::

    r = -w_lat |d_lat| - w_yaw (th - th_ref)^2 - w_v (v - v_ref)^2 - w_col 1[collision]

with ``th - th_ref`` wrapped to ``[-pi, pi)`` and collision = the vehicle's rectangular
footprint overlapping an obstacle rectangle (separating-axis test,
:mod:`~alpmbd.tasks.vehicle.collision`). The planner scores a control sequence by the mean
per-step reward over its horizon; the episode score is the summed reward. A horizon is
rolled out in closed form with cumulative sums (no sequential loop over the ``H`` steps),
which keeps a whole MPC control step cheap.

All numbers are fixed across methods (:class:`VehicleParams`); the docs list them.
The track is data inside the state (:class:`~alpmbd.tasks.vehicle.track_files.TrackData`:
padded pieces and obstacles with masks), so states on different tracks run side by side
under one ``jit``/``vmap``. :class:`VehicleTask` is a :class:`~alpmbd.tasks.base.SchedulableTask`:
besides the MPC interface it gives the scheduler's observation (``paper`` or ``preview``)
and its scale, random training starts on a track drawn from a bank of training tracks
(:class:`StartDistribution`, :mod:`~alpmbd.tasks.vehicle.starts`) and the critic's features;
:mod:`~alpmbd.tasks.vehicle.observation` holds the observation's terms and scales.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import validation
from alpmbd.tasks.vehicle import collision as collision_lib
from alpmbd.tasks.vehicle import dynamics, starts, track_files
from alpmbd.tasks.vehicle import observation as observation_lib
from alpmbd.tasks.vehicle import tracks as tracks_lib
from alpmbd.tasks.vehicle.dynamics import VehicleParams
from alpmbd.tasks.vehicle.observation import OBSERVATION_SCALES, OBSERVATIONS
from alpmbd.tasks.vehicle.starts import StartDistribution

Array = jax.Array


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
      track: the track driven, as fixed-size arrays (:class:`~alpmbd.tasks.vehicle.track_files.TrackData`);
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
    track: track_files.TrackData
    max_steps: Array


TEMPERATURE = 0.03
"""The vehicle task's weighting temperature ``lambda``, the same for every softmax method
(VP-MBD, LP-MBD, MPPI and the solves of ALP/AVP; CEM's elite mean does not use one).

Chosen on the 20 validation tracks (never the test set): LP-MBD (``sigma_max`` 0.3, ``T`` 17)
and VP-MBD (``T`` 17) at lambda in {0.01, 0.03, 0.1, 0.3, 1} scored best at 0.03
(``results/evals/val20``, ``docs/adaptive.md``). Earlier results (Table II before this choice, the
first held-out sweep) used the sampler's generic default 0.1 and say so in their configs."""


class StepMetrics(NamedTuple):
    """Per-step outputs of :meth:`VehicleTask.step` (scalars)."""

    reward: Array
    d_lat: Array
    d_th: Array
    d_vel: Array
    collision: Array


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

    def track_data(self, track: tracks_lib.Track | None = None) -> track_files.TrackData:
        """``track`` (default :attr:`track`) as arrays padded to :attr:`padding`."""
        return track_files.track_data(track or self.track, *self.padding)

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
        return dynamics.to_physical(self.params, u)

    # -- episode -------------------------------------------------------------------
    def reset(self, pose: Array | None = None, track: track_files.TrackData | None = None) -> VehicleState:
        """Start on ``track`` (default :attr:`track`) at its start pose and ``v = v_ref``, or at ``pose``.

        ``track`` is a :class:`~alpmbd.tasks.vehicle.track_files.TrackData` (any padding; a batch of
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
        first = track_files.window_first(data, 0, self.params.window)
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
        with jax.named_scope("track"):
            d_lat, d_th = tracks_lib.lateral_and_heading(frames, x, y, c, sn)
        with jax.named_scope("collision"):
            collision = collision_lib.footprint_hits(x, y, c, sn, p.length, p.width, obstacles)
        reward = -p.w_lat * d_lat - p.w_yaw * d_th**2 - p.w_v * (v - p.v_ref) ** 2 - p.w_col * collision
        return reward, d_lat, d_th, collision

    def _frames(self, state: VehicleState) -> list[tracks_lib.PieceFrame]:
        first = track_files.window_first(state.track, state.piece, self.params.window)
        return tracks_lib.piece_frames(state.track.pieces, first, self.params.window)

    def _project(self, state: VehicleState, xy: Array) -> tracks_lib.Projection:
        first = track_files.window_first(state.track, state.piece, self.params.window)
        return tracks_lib.project(state.track.pieces, xy, first, self.params.window)

    def collides(self, pose: Array, track: track_files.TrackData | None = None) -> Array:
        """Footprint of poses ``(..., 4)`` overlaps an obstacle of ``track`` (default :attr:`track`): bool ``(...)``."""
        data = self.track_data() if track is None else track
        th = pose[..., 2]
        p = self.params
        return collision_lib.footprint_hits(
            pose[..., 0], pose[..., 1], jnp.cos(th), jnp.sin(th), p.length, p.width, data.obstacles
        )

    def step(self, state: VehicleState, u: Array) -> tuple[VehicleState, StepMetrics]:
        """Apply the normalized control ``u`` ``(2,)``; a finished episode stays as it is (reward 0)."""
        p = self.params
        pose = dynamics.euler_step(p, state.pose, u)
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
        """``(x, y, th, v, cos th, sin th)`` after each control, each ``U.shape[:-1]``
        (:func:`~alpmbd.tasks.vehicle.dynamics.rollout_arrays`)."""
        return dynamics.rollout_arrays(self.params, pose, U)

    def rollout(self, pose: Array, U: Array) -> Array:
        """Poses after each control: ``pose (4,)``, normalized ``U (N, H, 2)`` -> ``(N, H, 4)``."""
        x, y, th, v, _, _ = self._rollout_arrays(pose, U)
        return jnp.stack([x, y, th, v], axis=-1)

    def plan_reward(self, state: VehicleState):
        """The planner's batched reward at ``state``: ``(N, H, 2) -> (N,)`` mean per-step reward."""

        frames = self._frames(state)  # once per solve, outside the sampler's loop
        obstacles = state.track.obstacles

        def reward(U: Array) -> Array:
            with jax.named_scope("rollout"):
                poses = self._rollout_arrays(state.pose, U)
            r, _, _, _ = self._reward_terms(*poses, frames, obstacles)
            return jnp.mean(r, axis=-1)

        return reward

    # -- scheduler -----------------------------------------------------------------
    def _tracking_errors(self, state: VehicleState) -> tuple[Array, Array, Array]:
        proj = self._project(state, state.pose[:2])
        d_th = tracks_lib.wrap_angle(state.pose[2] - proj.th_ref)
        return proj.d_lat, d_th, state.pose[3] - self.params.v_ref

    def observation(self, state: VehicleState) -> Array:
        """The scheduler's input, by :attr:`observation_kind`.

        ``paper`` (5,): ``(d_lat, d_th, d_vel, dx_obs, dy_obs)`` -- tracking errors (m, rad,
        m/s) and the nearest obstacle's centre in the vehicle frame (m); ``(100, 0)`` on a
        track without obstacles.

        ``preview`` (13,): ``(d_lat, d_th, d_vel)``, then for the two nearest obstacles
        *ahead* (centre at most 1 m behind the vehicle; nearest first) ``(dx, dy, e)`` --
        centre in the vehicle frame and the half-extent across the vehicle's heading (m),
        :data:`~alpmbd.tasks.vehicle.observation.NO_OBSTACLE` for an empty slot -- then the
        reference curvature (1/m) at :data:`~alpmbd.tasks.vehicle.observation.PREVIEW_DISTANCES`
        metres ahead of the vehicle's progress, and the speed (m/s).
        See :func:`~alpmbd.tasks.vehicle.observation.observe`.
        """
        errors = self._tracking_errors(state)
        return observation_lib.observe(self.observation_kind, errors, state.pose, state.progress, state.track)

    # -- scheduler training --------------------------------------------------------
    def start_pose(self, data: track_files.TrackData, s: Array) -> tuple[Array, Array]:
        """Reference pose ``[x, y, yaw]`` and its piece (int32) at arc length ``s`` in ``[0, length]``."""
        return starts.start_pose(data, s)

    def random_start(self, key: Array) -> VehicleState:
        """A training start: a track (from :attr:`train_tracks` if any), then a pose from :attr:`start_distribution`.

        ``key`` is raw ``(2,)`` uint32 key data. The arc length is uniform on a 0.25 m grid
        over ``[0, span * length]`` of the drawn track.
        """
        k_s, k_l, k_h, k_v, k_track = jax.random.split(key, 5)
        if self.train_tracks:
            bank = starts.stacked_bank(self.train_tracks, *self.padding)
            data = starts.pick_track(k_track, bank, len(self.train_tracks))
        else:
            data = self.track_data()
        pose, piece = starts.random_pose((k_s, k_l, k_h, k_v), self.start_distribution, self.params.v_ref, data)
        state = self.reset(pose, data)
        proj = tracks_lib.project(
            data.pieces, pose[:2], track_files.window_first(data, piece, self.params.window), self.params.window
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
    track file, or a :class:`~alpmbd.tasks.vehicle.tracks.Track`."""
    resolved = track if isinstance(track, tracks_lib.Track) else track_files.resolve_track(track)
    return VehicleTask(
        resolved,
        params or VehicleParams(),
        start_distribution or StartDistribution(),
        observation_kind=observation,
        train_tracks=tuple(train_tracks),
    )

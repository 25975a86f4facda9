"""The scheduler's MDP: a task driven by MPC whose schedule an agent picks at every step.

State ``s_t`` is the task state (plus the MPC warm start); the action ``a_t`` is a schedule
action ``(t_index, z)`` mapped by the action space to ``(T_t, schedule_t)``; the control
``u_t`` comes from one MPC solve with that schedule (its cost follows ``T_t``); the reward
is the task's step reward and its compute-penalized form ``r - w_T * T / T_max``
(paper Eq. 12). Episodes reset automatically when they end, so many environments run
side by side under ``vmap`` (Brax style: ``reset(key)`` / ``step(state, action)``).

PRNG keys inside :class:`EnvState` are raw ``uint32`` key data, so the state can be
checkpointed as plain arrays.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import mpc, validation
from alpmbd.adaptive.distributions import ScheduleAction
from alpmbd.adaptive.spaces import Space
from alpmbd.tasks import tracks as tracks_lib

Array = jax.Array


class EnvState(NamedTuple):
    """One environment (add a leading axis for many).

    Attributes:
      task_state: the task's state pytree.
      plan: ``(H, nu)`` warm start of the next solve.
      key: ``(2,)`` uint32 raw key data of this environment's stream.
      episode_task_return: task reward summed over the running episode.
      episode_return: augmented reward summed over the running episode.
      episode_steps: steps taken in the running episode.
    """

    task_state: Any
    plan: Array
    key: Array
    episode_task_return: Array
    episode_return: Array
    episode_steps: Array


class Transition(NamedTuple):
    """What one step returns besides the next state (scalars per environment).

    Attributes:
      reward: augmented reward ``r - w_T T / T_max``.
      task_reward: the task's reward ``r``.
      done: the episode ended at this step (the state returned is already reset).
      T: noise levels used.
      sigma_max: the schedule's top-level std.
      num_clipped: components of the action outside the allowed range (clipped).
      finished_task_return: the finished episode's task return (0 unless ``done``).
      finished_return: the finished episode's augmented return (0 unless ``done``).
      finished_steps: the finished episode's length (0 unless ``done``).
      collision: the vehicle's footprint hit an obstacle at this step.
    """

    reward: Array
    task_reward: Array
    done: Array
    T: Array
    sigma_max: Array
    num_clipped: Array
    finished_task_return: Array
    finished_return: Array
    finished_steps: Array
    collision: Array


@dataclasses.dataclass(frozen=True)
class SchedulerEnv:
    """MPC on ``task`` with the schedule chosen by the agent.

    Attributes:
      task: a task as in :mod:`alpmbd.mpc` with ``reset(pose)``, ``observation(state)`` and
        a ``track.start`` pose (the vehicle task).
      mpc_config: horizon and sampler of every solve.
      space: the action space (ALP or AVP).
      w_T: compute-penalty weight ``w_T >= 0``.
      start_lateral: training starts are shifted sideways by ``U(-a, a)`` metres (0: exact).
      start_heading: and rotated by ``U(-b, b)`` radians.
      start_span: episodes start at a uniformly random arc length in
        ``[0, start_span * track length]`` (0: always at the track's start).
      start_speed_min: and at a uniformly random speed in ``[start_speed_min, 1] * v_ref``.
    """

    task: Any
    mpc_config: mpc.MPCConfig
    space: Space
    w_T: float = 0.02
    start_lateral: float = 0.0
    start_heading: float = 0.0
    start_span: float = 0.0
    start_speed_min: float = 1.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.start_span < 1.0:
            raise validation.InputError(f"start_span must lie in [0, 1), got {self.start_span}.")
        if not 0.0 <= self.start_speed_min <= 1.0:
            raise validation.InputError(f"start_speed_min must lie in [0, 1], got {self.start_speed_min}.")
        if not (self.w_T >= 0):
            raise validation.InputError(f"w_T must be >= 0, got {self.w_T}.")
        if not (self.start_lateral >= 0 and self.start_heading >= 0):
            raise validation.InputError(
                f"start_lateral and start_heading must be >= 0, got {self.start_lateral}, {self.start_heading}."
            )

    @property
    def obs_dim(self) -> int:
        """Observation length."""
        return int(jnp.shape(self.task.observation(self.task.reset()))[0])

    def _start_table(self) -> Array:
        """Reference poses ``[x, y, yaw, piece]`` every 0.25 m over the start span, ``(M, 4)``."""
        track = self.task.track
        span = self.start_span * track.length
        grid = np.arange(0.0, span + 1e-9, 0.25) if span > 0 else np.zeros(1)
        return jnp.asarray([track.pose_at(float(s)) for s in grid], jnp.float32)

    def _start_pose(self, key: Array) -> tuple[Array, Array]:
        table = self._start_table()
        k_s, k_l, k_h, k_v = jax.random.split(key, 4)
        x, y, th, piece = table[jax.random.randint(k_s, (), 0, table.shape[0])]
        lat = self.start_lateral * jax.random.uniform(k_l, (), minval=-1.0, maxval=1.0)
        dth = self.start_heading * jax.random.uniform(k_h, (), minval=-1.0, maxval=1.0)
        v = self.task.params.v_ref * jax.random.uniform(k_v, (), minval=self.start_speed_min, maxval=1.0)
        pose = jnp.stack([x - lat * jnp.sin(th), y + lat * jnp.cos(th), th + dth, v]).astype(jnp.float32)
        return pose, piece.astype(jnp.int32)

    def reset(self, key: Array) -> EnvState:
        """A new episode; ``key`` is raw ``(2,)`` uint32 key data."""
        k_start, k_run = jax.random.split(key)
        pose, piece = self._start_pose(k_start)
        task_state = self.task.reset(pose)
        proj = tracks_lib.project(self.task.track.pieces(), pose[:2], piece, self.task.params.window)
        task_state = task_state._replace(piece=proj.piece, progress=proj.s)
        plan = jnp.zeros((self.mpc_config.horizon, self.task.control_dim), jnp.float32)
        zero = jnp.float32(0.0)
        return EnvState(task_state, plan, k_run, zero, zero, jnp.int32(0))

    def observe(self, state: EnvState) -> Array:
        """The scheduler's observation ``(obs_dim,)``."""
        return self.task.observation(state.task_state)

    def critic_features(self, state: EnvState) -> Array:
        """Training-only critic inputs ``(2,)``: progress along the track and elapsed time, in [0, 1]."""
        ts = state.task_state
        progress = ts.progress / self.task.track.length
        elapsed = ts.t.astype(jnp.float32) / self.task.max_steps
        return jnp.clip(jnp.stack([progress, elapsed]), 0.0, 1.5)

    def step(self, state: EnvState, action: ScheduleAction) -> tuple[EnvState, Transition]:
        """One control step with the schedule of ``action``; resets when the episode ends."""
        T, schedule, clipped = self.space.to_schedule(action)
        k_solve, k_next, k_reset = jax.random.split(state.key, 3)
        u, full, info = mpc.plan_step(self.task, self.mpc_config, k_solve, state.task_state, state.plan, T, schedule)
        task_state, metrics = self.task.step(state.task_state, u)
        reward = metrics.reward - self.w_T * T.astype(jnp.float32) / self.space.T_max
        ep_task = state.episode_task_return + metrics.reward
        ep_aug = state.episode_return + reward
        ep_steps = state.episode_steps + 1
        done = task_state.done
        running = EnvState(task_state, mpc.shift_plan(full), k_next, ep_task, ep_aug, ep_steps)
        fresh = self.reset(k_reset)
        next_state = jax.tree_util.tree_map(lambda a, b: jnp.where(done, a, b), fresh, running)
        zero = jnp.float32(0.0)
        transition = Transition(
            reward=reward,
            task_reward=metrics.reward,
            done=done,
            T=T,
            sigma_max=info.sigma_max,
            num_clipped=clipped,
            finished_task_return=jnp.where(done, ep_task, zero),
            finished_return=jnp.where(done, ep_aug, zero),
            finished_steps=jnp.where(done, ep_steps, 0),
            collision=metrics.collision,
        )
        return next_state, transition

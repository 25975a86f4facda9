"""A 2-D point mass that must pass through a moving gate in a wall: a small schedulable task.

State: position ``p = (x, y)`` (m), velocity ``v`` (m/s), the gate's phase (rad) and the
step count. Controls: the acceleration ``a = a_max * u`` with ``u`` in ``[-1, 1]^2``.
Dynamics (semi-implicit Euler)::

    v' = v + a dt,   p' = p + v' dt

A wall stands at ``x = wall_x`` with one opening of half width ``gate_half_width`` whose
centre moves along the wall, ``y_g(t) = amplitude * sin(omega * t * dt + phase)``.
The episode ends when the mass crosses the wall line (or at ``max_steps``). Per-step
reward, at the state after the control::

    r = -w_v (vx - v_ref)^2 - w_u |u|^2 / 2 + crossing,   crossing = +pass_bonus (through the gate)
                                                                  -hit_penalty (into the wall)

with the crossing point interpolated along the step. The planner scores a control sequence by its mean
per-step reward over the horizon, rolled out in closed form (cumulative sums).

Why the schedule should depend on the state: while the wall is beyond the horizon's
reach, holding the cruise speed is an easy problem that a cheap solve (small ``T``)
handles; once the crossing falls inside the horizon, the plan must time the moving gate,
which takes more noise levels. Measured (LP-MBD, ``sigma_max = 1``, ``N = 16``,
``H = 10``, 256 random starts; mean episode reward): ``T = 2`` everywhere 1.83, ``T = 16``
everywhere 2.92; ``T = 16`` only while the wall is 0.5-2 m ahead (``T = 2`` elsewhere)
2.72 at a mean ``T`` of 10.7; ``T = 16`` only farther than 2.5 m 1.77 (no better than
``T = 2``), and ``T = 16`` except in the last 0.5 m 2.83. A scheduler trained with a
compute penalty can therefore save levels away from the approach and spend them on it.

:class:`PointGateTask` implements :class:`~alpmbd.tasks.base.SchedulableTask`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from alpmbd import validation

Array = jax.Array


class PointGateState(NamedTuple):
    """Environment state (a pytree).

    Attributes:
      pos: ``(2,)`` position (m).
      vel: ``(2,)`` velocity (m/s).
      phase: the gate's phase (rad).
      t: steps taken (int32).
      done: crossed the wall line or reached the step limit.
      passed: crossed through the gate.
    """

    pos: Array
    vel: Array
    phase: Array
    t: Array
    done: Array
    passed: Array


class PointGateMetrics(NamedTuple):
    """Per-step outputs of :meth:`PointGateTask.step` (scalars).

    Attributes:
      reward: the step reward.
      speed_error: ``vx - v_ref`` after the step (m/s).
      passed: crossed through the gate at this step.
      hit: crossed into the wall at this step.
    """

    reward: Array
    speed_error: Array
    passed: Array
    hit: Array


@dataclasses.dataclass(frozen=True)
class PointGateTask:
    """The point mass, the wall with its moving gate, and the reward weights.

    Attributes:
      dt: control period (s), > 0.
      a_max: largest acceleration per axis (m/s^2), > 0.
      wall_x: the wall's position (m), > 0 (starts lie left of it).
      gate_half_width: half the opening (m), > 0.
      amplitude: the gate centre's swing (m), >= 0.
      omega: its angular speed (rad/s).
      v_ref: the cruise speed along ``x`` (m/s), > 0.
      w_v, w_u: speed-error and control-effort weights, >= 0.
      pass_bonus, hit_penalty: crossing rewards, >= 0.
      max_steps: step limit, >= 1.
      start_x: training starts have ``x`` in ``U(0, start_x)`` (m), ``0 <= start_x < wall_x``.
      start_y: and ``y`` in ``U(-start_y, start_y)`` (m), >= 0, moving at ``v_ref`` along
        ``x``; the gate's phase is ``U(0, 2 pi)``.
    """

    dt: float = 0.1
    a_max: float = 2.0
    wall_x: float = 3.0
    gate_half_width: float = 0.25
    amplitude: float = 1.0
    omega: float = 2.0
    v_ref: float = 1.5
    w_v: float = 0.5
    w_u: float = 0.05
    pass_bonus: float = 5.0
    hit_penalty: float = 5.0
    max_steps: int = 40
    start_x: float = 1.5
    start_y: float = 1.0

    control_dim = 2
    observation_scale = (3.0, 1.0, 2.0, 2.0, 2.0)
    """Scales of the observation ``(wall_x - x [m], y - y_g [m], vx, vy [m/s], dy_g/dt [m/s])``."""

    def __post_init__(self) -> None:
        for name in ("dt", "a_max", "wall_x", "gate_half_width", "v_ref"):
            validation.check_positive(name, getattr(self, name))
        validation.check_int_at_least("max_steps", self.max_steps, 1)
        for name in ("amplitude", "w_v", "w_u", "pass_bonus", "hit_penalty", "start_y"):
            if not getattr(self, name) >= 0:
                raise validation.InputError(f"{name} must be >= 0, got {getattr(self, name)}.")
        if not 0.0 <= self.start_x < self.wall_x:
            raise validation.InputError(f"start_x must lie in [0, wall_x={self.wall_x}), got {self.start_x}.")

    # -- gate ----------------------------------------------------------------------
    def gate_y(self, t: Array, phase: Array) -> Array:
        """Gate centre (m) after ``t`` steps (any shape; ``t`` may be fractional)."""
        return self.amplitude * jnp.sin(self.omega * self.dt * t + phase)

    # -- episode -------------------------------------------------------------------
    def reset(self, pos=(0.0, 0.0), vel=(1.0, 0.0), phase: float = 0.0) -> PointGateState:
        """A start at ``pos`` (left of the wall) with velocity ``vel`` and gate phase ``phase``."""
        pos = jnp.asarray(pos, jnp.float32)
        if validation.is_concrete(pos):
            validation.check_shape("pos", tuple(pos.shape), (2,))
            if not float(pos[0]) < self.wall_x:
                raise validation.InputError(f"start x must be < wall_x={self.wall_x}, got {float(pos[0])}.")
        return PointGateState(
            pos=pos,
            vel=jnp.asarray(vel, jnp.float32),
            phase=jnp.asarray(phase, jnp.float32),
            t=jnp.int32(0),
            done=jnp.bool_(False),
            passed=jnp.bool_(False),
        )

    def _rollout(self, state: PointGateState, U: Array) -> tuple[Array, Array, Array, Array]:
        """Positions before and after each control, velocities after it, and the effort.

        ``U (..., H, 2) -> (..., H, 2)`` three times and ``(..., H)``.
        """
        u = jnp.clip(U, -1.0, 1.0)
        vel = state.vel + self.a_max * self.dt * jnp.cumsum(u, axis=-2)
        pos = state.pos + self.dt * jnp.cumsum(vel, axis=-2)
        prev = jnp.concatenate([jnp.broadcast_to(state.pos, pos[..., :1, :].shape), pos[..., :-1, :]], axis=-2)
        return prev, pos, vel, 0.5 * jnp.sum(u * u, axis=-1)

    def _rewards(self, state: PointGateState, prev: Array, pos: Array, vel: Array, effort: Array):
        """Per-step ``(reward, speed_error, passed, hit)`` of a rollout, each ``(..., H)``.

        Steps after the first crossing score 0 (the episode is over there).
        """
        x0, y0, x1, y1 = prev[..., 0], prev[..., 1], pos[..., 0], pos[..., 1]
        crossed = (x0 < self.wall_x) & (x1 >= self.wall_x)
        frac = jnp.clip((self.wall_x - x0) / jnp.where(crossed, x1 - x0, 1.0), 0.0, 1.0)
        steps = state.t + jnp.arange(1, x1.shape[-1] + 1, dtype=jnp.float32)
        t_cross = steps - 1.0 + frac
        y_cross = y0 + frac * (y1 - y0)
        inside = jnp.abs(y_cross - self.gate_y(t_cross, state.phase)) <= self.gate_half_width
        alive = (jnp.cumsum(crossed, axis=-1) - crossed) == 0
        passed = crossed & inside & alive
        hit = crossed & ~inside & alive
        speed_error = vel[..., 0] - self.v_ref
        running = jnp.where(alive, self.w_v * speed_error**2 + self.w_u * effort, 0.0)
        reward = self.pass_bonus * passed - self.hit_penalty * hit - running
        return reward, speed_error, passed, hit

    def step(self, state: PointGateState, u: Array) -> tuple[PointGateState, PointGateMetrics]:
        """Apply the normalized control ``u`` ``(2,)``; a finished episode stays as it is (reward 0)."""
        prev, pos, vel, effort = self._rollout(state, u[None])
        reward, speed_error, passed, hit = (x[0] for x in self._rewards(state, prev, pos, vel, effort))
        t = state.t + 1
        new = PointGateState(
            pos=pos[0],
            vel=vel[0],
            phase=state.phase,
            t=t,
            done=passed | hit | (t >= self.max_steps),
            passed=passed,
        )
        metrics = PointGateMetrics(reward=reward, speed_error=speed_error, passed=passed, hit=hit)
        frozen = jax.tree_util.tree_map(lambda old, nw: jnp.where(state.done, old, nw), state, new)
        zero = jax.tree_util.tree_map(lambda m: jnp.where(state.done, jnp.zeros_like(m), m), metrics)
        return frozen, zero

    def plan_reward(self, state: PointGateState):
        """The planner's batched reward at ``state``: ``(N, H, 2) -> (N,)`` mean per-step reward."""

        def reward(U: Array) -> Array:
            r, _, _, _ = self._rewards(state, *self._rollout(state, U))
            return jnp.mean(r, axis=-1)

        return reward

    # -- scheduler -----------------------------------------------------------------
    def observation(self, state: PointGateState) -> Array:
        """Scheduler input ``(wall_x - x, y - y_g, vx, vy, dy_g/dt)``, shape ``(5,)``."""
        t = state.t.astype(jnp.float32)
        gate = self.gate_y(t, state.phase)
        gate_speed = self.amplitude * self.omega * jnp.cos(self.omega * self.dt * t + state.phase)
        return jnp.stack([self.wall_x - state.pos[0], state.pos[1] - gate, state.vel[0], state.vel[1], gate_speed])

    def random_start(self, key: Array) -> PointGateState:
        """A training start (see :attr:`start_x`, :attr:`start_y`); ``key`` is raw ``(2,)`` uint32 key data."""
        k_x, k_y, k_p = jax.random.split(key, 3)
        x = jax.random.uniform(k_x, (), minval=0.0, maxval=self.start_x)
        y = jax.random.uniform(k_y, (), minval=-self.start_y, maxval=self.start_y)
        phase = jax.random.uniform(k_p, (), minval=0.0, maxval=2.0 * math.pi)
        return self.reset(jnp.stack([x, y]), jnp.asarray([self.v_ref, 0.0], jnp.float32), phase)

    def critic_features(self, state: PointGateState) -> Array:
        """Training-only critic input ``(1,)``: the elapsed fraction of the step limit."""
        return (state.t.astype(jnp.float32) / self.max_steps)[None]

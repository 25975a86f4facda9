"""The scheduler's MDP: a task driven by MPC whose schedule an agent picks at every step.

Works on any :class:`~alpmbd.tasks.base.SchedulableTask`. State ``s_t`` is the task
state (plus the MPC warm start); the action ``a_t`` is a schedule action ``(t_index, z)``
mapped by the action space to ``(T_t, schedule_t)``; the control ``u_t`` comes from one
MPC solve with that schedule (its cost follows ``T_t``); the reward is the task's step
reward and its compute-penalized form ``r - w_T * T / T_max`` (paper Eq. 12; with a guard, its
fallback levels are added to ``T``). Episodes
start at the task's ``random_start`` and reset automatically when they end, so many
environments run side by side under ``vmap`` (Brax style: ``reset(key)`` /
``step(state, action)``). The task's per-step metrics pytree is passed through untouched
(:attr:`Transition.metrics`).

PRNG keys inside :class:`EnvState` are raw ``uint32`` key data, so the state can be
checkpointed as plain arrays.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from alpmbd import mpc, validation
from alpmbd.adaptive.distributions import ScheduleAction
from alpmbd.adaptive.spaces import Space
from alpmbd.tasks.base import SchedulableTask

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
      metrics: the task's metrics pytree of this step (as its ``step`` returned it).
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
    metrics: Any


@dataclasses.dataclass(frozen=True)
class SchedulerEnv:
    """MPC on ``task`` with the schedule chosen by the agent.

    Attributes:
      task: the task (a :class:`~alpmbd.tasks.base.SchedulableTask`; episodes start at
        its ``random_start``).
      mpc_config: horizon and sampler of every solve.
      space: the action space (ALP or AVP).
      w_T: compute-penalty weight ``w_T >= 0``.
      guard: an optional :class:`~alpmbd.mpc.Guard` applied after every solve
        (:func:`alpmbd.mpc.guard_step`), so that the agent learns with the safety net it is run with;
        its fallback levels count in the compute penalty, ``w_T (T + extra_T) / T_max``.
    """

    task: SchedulableTask
    mpc_config: mpc.MPCConfig
    space: Space
    w_T: float = 0.02
    guard: mpc.Guard | None = None

    def __post_init__(self) -> None:
        if not (self.w_T >= 0):
            raise validation.InputError(f"w_T must be >= 0, got {self.w_T}.")

    @property
    def obs_dim(self) -> int:
        """Observation length."""
        state = jax.eval_shape(self.task.random_start, jax.ShapeDtypeStruct((2,), jnp.uint32))
        return int(jax.eval_shape(self.task.observation, state).shape[0])

    def reset(self, key: Array) -> EnvState:
        """A new episode at the task's ``random_start``; ``key`` is raw ``(2,)`` uint32 key data."""
        k_start, k_run = jax.random.split(key)
        task_state = self.task.random_start(k_start)
        plan = jnp.zeros((self.mpc_config.horizon, self.task.control_dim), jnp.float32)
        zero = jnp.float32(0.0)
        return EnvState(task_state, plan, k_run, zero, zero, jnp.int32(0))

    def observe(self, state: EnvState) -> Array:
        """The scheduler's observation ``(obs_dim,)``."""
        return self.task.observation(state.task_state)

    def critic_features(self, state: EnvState) -> Array:
        """Training-only critic inputs ``(k,)``: the task's ``critic_features``."""
        return self.task.critic_features(state.task_state)

    def step(self, state: EnvState, action: ScheduleAction) -> tuple[EnvState, Transition]:
        """One control step with the schedule of ``action``; resets when the episode ends."""
        T, schedule, clipped = self.space.to_schedule(action)
        k_solve, k_next, k_reset = jax.random.split(state.key, 3)
        u, full, info = mpc.plan_step(self.task, self.mpc_config, k_solve, state.task_state, state.plan, T, schedule)
        if self.guard is not None:
            u, full, info = mpc.guard_step(
                self.task, self.mpc_config, self.guard, k_solve, state.task_state, state.plan, full, info
            )
        task_state, metrics = self.task.step(state.task_state, u)
        levels = (T + info.extra_T).astype(jnp.float32)
        reward = metrics.reward - self.w_T * levels / self.space.T_max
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
            metrics=metrics,
        )
        return next_state, transition

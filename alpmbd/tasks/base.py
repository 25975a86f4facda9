"""The task protocols: what the MPC loop and the adaptive scheduler need from a problem.

Two structural interfaces (:class:`typing.Protocol`; a task never inherits from them, it
only has the members):

* :class:`MPCTask` -- what :mod:`alpmbd.mpc` drives: a control dimension, ``reset``,
  ``step`` and a planning reward. States and metrics are the task's own pytrees
  (NamedTuples, say) so that episodes run under ``jit``/``vmap``/``lax.scan``; the loop
  only reads ``state.done`` and ``metrics.reward``.
* :class:`SchedulableTask` -- an :class:`MPCTask` the scheduler can be trained on
  (:class:`alpmbd.adaptive.SchedulerEnv`, :mod:`alpmbd.adaptive.ppo`) and deployed on
  (:class:`alpmbd.adaptive.AdaptiveController`): the scheduler's observation and its
  normalization scale, random training starts, and the critic's training-only inputs.

The training code passes the task's metrics pytree through untouched (as
:attr:`alpmbd.adaptive.env.Transition.metrics`, like Brax's ``State.metrics``), so no
generic code names a task-specific metric; an experiment that knows its task reads its
fields (the vehicle's ``metrics.collision``).

``alpmbd/tasks/vehicle.py`` (kinematic vehicle on a track) and
``alpmbd/tasks/point_gate.py`` (a 2-D point mass through a moving gate) implement both.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import jax

Array = jax.Array

RewardFn = Callable[[Array], Array]
"""A batched planning reward: control sequences ``(N, H, nu)`` in ``[-1, 1]`` -> ``(N,)``, higher is better."""


@runtime_checkable
class TaskState(Protocol):
    """What the loops read from a task state (a pytree): ``done``, a bool scalar."""

    @property
    def done(self) -> Array: ...


@runtime_checkable
class TaskMetrics(Protocol):
    """What the loops read from a step's metrics (a pytree): ``reward``, a float scalar."""

    @property
    def reward(self) -> Array: ...


@runtime_checkable
class MPCTask(Protocol):
    """A problem :mod:`alpmbd.mpc` can control.

    Attributes:
      control_dim: ``nu``, controls per step (normalized to ``[-1, 1]`` by the task).

    Methods:
      reset(...): an initial state (arguments are the task's own; no arguments gives
        its default start).
      step(state, u): apply ``u`` ``(nu,)``; returns ``(state, metrics)`` with
        ``metrics.reward`` the step reward and ``state.done`` whether the episode is
        over. A done state must stay as it is (the loops keep stepping it with zeros).
      plan_reward(state): the planner's reward at ``state``, a :data:`RewardFn`
        ``(N, H, nu) -> (N,)``.
    """

    control_dim: int

    def reset(self, *args: Any, **kwargs: Any) -> Any: ...

    def step(self, state: Any, u: Array) -> tuple[Any, Any]: ...

    def plan_reward(self, state: Any) -> RewardFn: ...


@runtime_checkable
class SchedulableTask(MPCTask, Protocol):
    """An :class:`MPCTask` whose schedule a learned scheduler can pick at every step.

    Attributes:
      observation_scale: per-component divisor of :meth:`observation` for the policy's
        input normalization (length ``obs_dim``, each > 0; roughly each component's
        typical magnitude).

    Methods:
      observation(state): the scheduler's input ``(obs_dim,)`` float32 (what the
        deployed policy sees).
      random_start(key): a training start state from raw ``(2,)`` uint32 key data
        (pure and traceable: it runs under ``vmap`` inside the compiled training step).
      critic_features(state): training-only inputs of the critic ``(k,)`` float32
        (progress, elapsed time...); ``k`` may be 0.
    """

    observation_scale: tuple[float, ...]

    def observation(self, state: Any) -> Array: ...

    def random_start(self, key: Array) -> Any: ...

    def critic_features(self, state: Any) -> Array: ...

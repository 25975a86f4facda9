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

``alpmbd/tasks/vehicle/task.py`` (kinematic vehicle on a track) and
``alpmbd/tasks/point_gate.py`` (a 2-D point mass through a moving gate) implement both.

A third, :class:`OpenLoopTask`, is what the paper's Table I optimizes: one reset state and
a whole action sequence scored at once (no loop). :class:`alpmbd.tasks.brax_tasks.BraxTask`
(Brax's pipelines) and :class:`alpmbd.tasks.mujoco_rollout.MujocoTask` (MuJoCo's C engine)
implement it; :func:`alpmbd.tasks.brax_tasks.make_task` builds either.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import jax

if TYPE_CHECKING:
    from jax.sharding import Mesh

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

    Optional, for a task whose evaluation drives a fixed set of starts (traffic's scenarios):
    ``num_starts`` (an int) and ``indexed_start(index)`` (the start of entry ``index``, int32,
    traceable); ``alpmbd evaluate --task`` then drives entry ``i % num_starts`` in episode ``i``
    instead of ``random_start``. ``sealed_set`` (a set's name or None) marks a sealed set.
    """

    observation_scale: tuple[float, ...]

    def observation(self, state: Any) -> Array: ...

    def random_start(self, key: Array) -> Any: ...

    def critic_features(self, state: Any) -> Array: ...


@runtime_checkable
class OpenLoopTask(Protocol):
    """A Table I open-loop problem: a reset state and ``H`` actions in ``[-1, 1]``, scored by their mean reward.

    Episode termination is ignored: a rollout always runs its ``H`` steps. States are the
    task's own pytrees (a Brax env state, a ``MujocoState``); every method is traceable
    (``jit``/``vmap``), so the sampler's compiled loop calls :meth:`reward_fn`'s function.

    Attributes:
      name: task name, a key of :data:`alpmbd.tasks.brax_tasks.TASK_SPECS`.
      backend: the physics backend it runs on, one of :data:`alpmbd.tasks.brax_tasks.BACKENDS`.
      temperature: normalized-softmax temperature ``lambda`` (> 0) of the MBD methods and MPPI on it.
      label: display name in tables and plots.
      nu: action dimension.
      dt: seconds of simulated time per action.

    Methods:
      reset(key): the reset state drawn with the JAX key ``key`` (pure).
      state_floats(): floats in one state (for the memory estimate; no compile).
      rollout(state0, U, keep_states=False): roll ``U`` ``(H, nu)`` out from ``state0``;
        ``(rewards (H,), finite)`` with ``finite`` a bool scalar (every state and reward
        finite), and with ``keep_states`` also the states after each action, stacked ``(H, ...)``,
        whose ``q`` is ``(H, nq)`` joint positions.
      score(state0, U): the mean per-step reward of ``U`` ``(H, nu)``, a float32 scalar;
        NaN for a non-finite rollout.
      reward_fn(state0, mesh=None): the batched score ``(N, H, nu) -> (N,)`` from ``state0``
        (a :data:`RewardFn`; NaN rows for non-finite rollouts), its samples sharded over
        ``mesh``'s sample axis where the backend uses devices.
      render_html(state0, states): Brax's HTML viewer of ``state0`` followed by the
        ``keep_states`` states of :meth:`rollout`.
    """

    name: str
    backend: str
    temperature: float

    @property
    def label(self) -> str: ...

    @property
    def nu(self) -> int: ...

    @property
    def dt(self) -> float: ...

    def reset(self, key: Array) -> Any: ...

    def state_floats(self) -> int: ...

    def rollout(self, state0: Any, U: Array, keep_states: bool = False) -> tuple: ...

    def score(self, state0: Any, U: Array) -> Array: ...

    def reward_fn(self, state0: Any, mesh: Mesh | None = None) -> RewardFn: ...

    def render_html(self, state0: Any, states: Any) -> str: ...

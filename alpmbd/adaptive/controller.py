"""ALP-MBD / AVP-MBD as a controller: policy forward pass + MPC solve in one compiled step.

At every control step the scheduler looks at the task's observation, picks ``(T,
schedule)`` (its most likely action by default, or a sample), and the sampler plans
with it. Actions outside the allowed range are clipped and counted in the step info.

Example::

    policy, params, _ = load_policy("policies/alp-s")
    ctrl = AdaptiveController(task, MPCConfig(), policy, params)
    plan = ctrl.initial_plan()
    u, plan, info = ctrl(key, state, plan)       # info.T, info.sigma_max, info.num_clipped
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from alpmbd import mpc
from alpmbd.adaptive import distributions as dist_lib
from alpmbd.adaptive.policy import SchedulerPolicy
from alpmbd.tasks.base import SchedulableTask

Array = jax.Array


class AdaptiveStepInfo(NamedTuple):
    """Diagnostics of one adaptive control step (scalars unless noted).

    Attributes:
      T: noise levels chosen.
      sigma_max: the schedule's top-level std (ALP: its ``sigma_max``).
      params: ``(D,)`` the applied continuous parameters (ALP: ``[sigma_max]``; AVP:
        ``[beta0, beta1]``).
      num_clipped: components of the chosen action that were clipped into range.
      best_reward, mean_reward, plan_reward, extra_T, fallback: as in :class:`alpmbd.mpc.StepInfo`
        (``extra_T`` and ``fallback`` say whether a :class:`~alpmbd.mpc.Guard` fired and was applied).
    """

    T: Array
    sigma_max: Array
    params: Array
    num_clipped: Array
    best_reward: Array
    mean_reward: Array
    plan_reward: Array
    extra_T: Array
    fallback: Array


def choose_schedule(policy: SchedulerPolicy, params: Any, obs: Array, key: Array, deterministic: bool):
    """``(T, schedule, applied params (D,), num_clipped)`` for one observation. Pure."""
    d = policy.dist(params, obs)
    action = dist_lib.mode(d) if deterministic else dist_lib.sample(key, d)
    T, schedule, clipped = policy.space.to_schedule(action)
    applied = jnp.stack([jnp.asarray(leaf, jnp.float32) for leaf in jax.tree_util.tree_leaves(schedule)])
    return T, schedule, applied, clipped


def adaptive_step(
    task: SchedulableTask,
    config: mpc.MPCConfig,
    policy: SchedulerPolicy,
    params: Any,
    key: Array,
    state: Any,
    plan: Array,
    deterministic: bool = True,
    guard: mpc.Guard | None = None,
) -> tuple[Array, Array, AdaptiveStepInfo]:
    """One ALP/AVP control step from a warm start ``plan`` ``(H, nu)``, with an optional
    :class:`~alpmbd.mpc.Guard` (:func:`alpmbd.mpc.guard_step`). Pure.

    Returns ``(u (nu,), next warm-start plan (H, nu) already shifted, info)``.
    """
    k_policy, k_solve = jax.random.split(key)
    T, schedule, applied, clipped = choose_schedule(policy, params, task.observation(state), k_policy, deterministic)
    u, full, info = mpc.plan_step(task, config, k_solve, state, plan, T, schedule)
    if guard is not None:
        u, full, info = mpc.guard_step(task, config, guard, k_solve, state, plan, full, info)
    return u, mpc.shift_plan(full), AdaptiveStepInfo(T, info.sigma_max, applied, clipped, *info[2:])


class AdaptiveController:
    """The per-step (real-time) ALP/AVP controller: one ``jit`` for policy and solve.

    Args:
      task: the task (a :class:`~alpmbd.tasks.base.SchedulableTask`; the policy reads
        its ``observation(state)``).
      config: MPC horizon and sampler.
      policy: the scheduler policy.
      params: its parameters.
      deterministic: use the most likely action (default) instead of sampling one.
      guard: an optional :class:`~alpmbd.mpc.Guard`: a fixed fallback solve when the plan looks bad.
    """

    def __init__(
        self,
        task: SchedulableTask,
        config: mpc.MPCConfig,
        policy: SchedulerPolicy,
        params: Any,
        deterministic: bool = True,
        guard: mpc.Guard | None = None,
    ) -> None:
        self.task, self.config, self.policy, self.params = task, config, policy, params
        self.deterministic, self.guard = deterministic, guard
        self.trace_count = 0

        def step(params, key, state, plan):
            self.trace_count += 1
            return adaptive_step(task, config, policy, params, key, state, plan, deterministic, guard)

        def forward(params, key, state):
            return choose_schedule(policy, params, task.observation(state), key, deterministic)

        self._step = jax.jit(step, compiler_options=mpc.step_compiler_options())
        self._forward = jax.jit(forward)

    def initial_plan(self) -> Array:
        """All-zero plan ``(H, nu)``."""
        return jnp.zeros((self.config.horizon, self.task.control_dim), jnp.float32)

    def __call__(self, key: Array, state: Any, plan: Array) -> tuple[Array, Array, AdaptiveStepInfo]:
        """Plan and return ``(u (nu,), next warm-start plan (H, nu), AdaptiveStepInfo)``."""
        return self._step(self.params, key, state, plan)

    def schedule_only(self, key: Array, state: Any):
        """Only the policy forward pass (observation -> ``(T, schedule, params, clipped)``)."""
        return self._forward(self.params, key, state)

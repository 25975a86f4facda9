"""One MPC solve: the settings, a step's diagnostics, and the plan / warm-start helpers.

:func:`plan_step` plans ``H`` controls with the sampler from a warm start ``(H, nu)``;
:func:`shift_plan` makes the next step's warm start from the solved plan.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from alpmbd import sampler, validation
from alpmbd import schedules as schedules_lib
from alpmbd.tasks.base import MPCTask

Array = jax.Array


@dataclasses.dataclass(frozen=True)
class MPCConfig:
    """Static MPC settings.

    Attributes:
      horizon: ``H``, controls planned per step, >= 1.
      sampler: the sampler settings (samples ``N``, weighting, temperature, noise).
    """

    horizon: int = 50
    sampler: sampler.SamplerConfig = sampler.SamplerConfig(num_samples=100)

    def __post_init__(self) -> None:
        validation.check_int_at_least("H (horizon)", self.horizon, 1)


class StepInfo(NamedTuple):
    """Diagnostics of one control step (scalars).

    Attributes:
      T: number of noise levels used.
      sigma_max: the schedule's top-level std (LP's ``sigma_max``; VP's and constant's
        top std), for reporting.
      best_reward: best sampled (planning) reward.
      mean_reward: mean sampled reward at the last level.
      plan_reward: planning reward of the returned plan.
      extra_T: noise levels of the :class:`~alpmbd.mpc.guard.Guard`'s fallback solve (0 when it did not fire);
        the step's compute is ``T + extra_T``.
      fallback: the fallback's plan was applied (it fired and planned better).
    """

    T: Array
    sigma_max: Array
    best_reward: Array
    mean_reward: Array
    plan_reward: Array
    extra_T: Array
    fallback: Array


def top_std(schedule: schedules_lib.Schedule, T: Array) -> Array:
    """The std a schedule uses at its top level ``T - 1`` (a traced scalar)."""
    return schedule.step(schedule.start(T), T - 1, T)[0]


def shift_plan(plan: Array) -> Array:
    """Warm start: drop the applied control, repeat the last one. ``(H, nu) -> (H, nu)``."""
    return jnp.concatenate([plan[1:], plan[-1:]], axis=0)


def plan_step(
    task: MPCTask,
    config: MPCConfig,
    key: Array,
    state: Any,
    plan: Array,
    T: Array | int,
    schedule: schedules_lib.Schedule,
) -> tuple[Array, Array, StepInfo]:
    """Plan from ``plan`` (warm start, ``(H, nu)``) at ``state``. Pure.

    Returns ``(u, optimized_plan, info)``: the control to apply ``(nu,)``, the full plan
    ``(H, nu)`` (shift it for the next step) and the step's diagnostics.
    """
    T = jnp.asarray(T, jnp.int32)
    result = sampler.sample(task.plan_reward(state), key, plan, T, schedule, config.sampler)
    info = StepInfo(
        T=T,
        sigma_max=top_std(schedule, T),
        best_reward=result.info.best_reward,
        mean_reward=result.info.mean_reward,
        plan_reward=result.info.final_reward,
        extra_T=jnp.int32(0),
        fallback=jnp.bool_(False),
    )
    return result.mean[0], result.mean, info

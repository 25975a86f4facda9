"""The safety net of a scheduler's solve: :class:`Guard` and the step that applies it."""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import schedules as schedules_lib
from alpmbd import validation
from alpmbd.mpc.step import MPCConfig, StepInfo, plan_step
from alpmbd.tasks.base import MPCTask

Array = jax.Array


@dataclasses.dataclass(frozen=True)
class Guard:
    """A safety net for a scheduler's solve: a fixed, robust fallback schedule.

    When the planning reward of the scheduler's plan is below ``threshold`` (or not
    finite), the step solves again from the same warm start with ``T`` levels of
    ``schedule`` and a fresh key, and applies whichever of the two plans has the higher
    planning reward. For the vehicle task a plan predicting one collision step costs
    ``w_col = 100``, so a threshold near ``-100`` fires when the plan predicts a collision.
    The fallback's levels count in the step's compute (:attr:`StepInfo.extra_T`).

    Attributes:
      threshold: planning reward (the task's units) below which the fallback fires; finite.
      T: noise levels of the fallback solve, >= 2.
      schedule: its schedule (e.g. ``LPSchedule(0.3)``).
    """

    threshold: float
    T: int
    schedule: schedules_lib.Schedule

    def __post_init__(self) -> None:
        if not np.isfinite(self.threshold):
            raise validation.InputError(f"the guard's threshold must be a finite reward, got {self.threshold!r}.")
        validation.check_int_at_least("the guard's T", self.T, 2)
        self.schedule.validate()

    @classmethod
    def lp(cls, threshold: float, T: int, sigma_max: float) -> Guard:
        """The guard whose fallback is LP-MBD at ``T`` levels and top std ``sigma_max > 0`` (the commands' guard)."""
        validation.check_positive("guard sigma_max", sigma_max)
        return cls(float(threshold), T, schedules_lib.LPSchedule(float(sigma_max)))

    def describe(self) -> dict:
        """JSON-able: threshold, ``T``, schedule kind and parameters."""
        params = {k: float(v) for k, v in dataclasses.asdict(self.schedule).items()}
        return {"threshold": float(self.threshold), "T": int(self.T), "schedule": self.schedule.name, **params}


GUARD_KEY = 0x6A7D
"""Folded into a step's solve key for the guard's fallback solve."""


def guard_step(
    task: MPCTask,
    config: MPCConfig,
    guard: Guard,
    key: Array,
    state: Any,
    plan: Array,
    full: Array,
    info: StepInfo,
) -> tuple[Array, Array, StepInfo]:
    """Apply ``guard`` to a solved step (``full`` ``(H, nu)`` and its ``info``, from ``plan`` with ``key``). Pure.

    Returns ``(u (nu,), plan (H, nu), info)``: the scheduler's plan, or the fallback's when
    it fired and planned better; ``info`` then carries the applied plan's reward,
    ``extra_T = guard.T`` and ``fallback``. A step where it does not fire runs no fallback
    solve (``lax.cond``); under ``vmap`` both branches run, but the fallback's sampler loop runs
    ``guard.T - 1`` levels only for the episodes where it fired (one level for the others), so a
    batch pays for the fallback only at steps where some episode needs it.
    """

    fire = ~(info.plan_reward >= guard.threshold)

    def fallback(_):
        k = jax.random.fold_in(key, GUARD_KEY)
        T = jnp.where(fire, jnp.int32(guard.T), jnp.int32(2))  # guard.T whenever this branch is taken alone
        _, g_full, g_info = plan_step(task, config, k, state, plan, T, guard.schedule)
        better = g_info.plan_reward > info.plan_reward
        return jnp.where(better, g_full, full), jnp.where(better, g_info.plan_reward, info.plan_reward), better

    def keep(_):
        return full, info.plan_reward, jnp.bool_(False)

    full, reward, used = jax.lax.cond(fire, fallback, keep, None)
    extra = jnp.where(fire, jnp.int32(guard.T), jnp.int32(0))
    return full[0], full, info._replace(plan_reward=reward, extra_T=extra, fallback=used)

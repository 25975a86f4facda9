"""One compiled control step for real-time use (:class:`Controller`) and its XLA options."""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import sampler, validation
from alpmbd import schedules as schedules_lib
from alpmbd.mpc.step import MPCConfig, StepInfo, plan_step, shift_plan
from alpmbd.tasks.base import MPCTask

Array = jax.Array


def step_compiler_options() -> dict:
    """XLA options for the compiled per-step controllers (:class:`Controller`, ALP's).

    On a CPU, XLA (jax 0.10) hands small dots and reductions to YNNPACK "library
    fusions"; at MPC sizes (``N = 100, H = 50``) their call overhead outweighs the
    kernels, so they are turned off (``xla_cpu_experimental_ynn_fusion_type=""``);
    ``benchmarks/vehicle_mpc.py`` times a vehicle control step with and without them
    (the measured ratio is in ``docs/conventions.md``).
    Other platforms: no options.
    """
    if jax.default_backend() != "cpu":
        return {}
    return {"xla_cpu_experimental_ynn_fusion_type": ""}


class Controller:
    """One compiled control step, for real-time use.

    Example::

        ctrl = Controller(task, MPCConfig())
        plan = ctrl.initial_plan()
        u, plan, info = ctrl(key, state, plan, T=17, schedule=LPSchedule(1.8))
        state, metrics = task.step(state, u)

    ``plan`` returned is already shifted for the next call (warm start). ``T`` and the
    schedule parameters can change per call without recompiling; an unchanged ``(T,
    schedule)`` pair (the same schedule object) is checked and converted only once.
    For the lowest latency, make the per-step keys ahead of time
    (``list(jax.random.split(key, steps))``): making ``jax.random.key(i)`` inside the
    loop adds its own dispatch to every call.

    Args:
      task: the task (an :class:`~alpmbd.tasks.base.MPCTask`: ``control_dim``, ``step``, ``plan_reward``).
      config: horizon and sampler.
      compiler_options: XLA options of the compiled step (default:
        :func:`step_compiler_options`; ``{}`` for XLA's defaults).
    """

    def __init__(self, task: MPCTask, config: MPCConfig = MPCConfig(), compiler_options: dict | None = None) -> None:
        self.task = task
        self.config = config
        self.trace_count = 0

        def step(key, state, plan, T, schedule):
            self.trace_count += 1
            u, full, info = plan_step(task, config, key, state, plan, T, schedule)
            return u, shift_plan(full), info

        options = step_compiler_options() if compiler_options is None else compiler_options
        self._step = jax.jit(step, compiler_options=options)
        self._checked: tuple = ()  # the last (schedule, T) that passed the input checks
        self._converted: tuple = ()  # ... and their int32 / float32 forms

    def initial_plan(self) -> Array:
        """All-zero plan ``(H, nu)`` (mid-range controls)."""
        return jnp.zeros((self.config.horizon, self.task.control_dim), jnp.float32)

    def __call__(
        self, key: Array, state: Any, plan: Array, T: Array | int, schedule: schedules_lib.Schedule
    ) -> tuple[Array, Array, StepInfo]:
        """Plan and return ``(u (nu,), next warm-start plan (H, nu), StepInfo)``."""
        shape = (self.config.horizon, self.task.control_dim)
        checked = self._checked
        if checked and checked[0] is schedule and isinstance(T, int | np.integer) and checked[1] == T:
            validation.check_shape("plan", tuple(np.shape(plan)), shape)  # (T, schedule) checked before
        else:  # checked and converted once per new (T, schedule): a real-time loop usually keeps them
            sampler.check_inputs(plan, T, schedule, shape=shape)
            self._checked, self._converted = (schedule, T), (sampler.as_i32(T), sampler.as_f32_tree(schedule))
        return self._step(key, state, plan, *self._converted)

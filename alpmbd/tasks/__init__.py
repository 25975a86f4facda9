"""Problems as pure JAX reward functions: numerical studies, vehicle tracking, a point mass, Brax.

:mod:`alpmbd.tasks.base` holds the task protocols: :class:`MPCTask` (what
:mod:`alpmbd.mpc` controls), :class:`SchedulableTask` (what the adaptive scheduler
trains and runs on) and :class:`OpenLoopTask` (a Table I problem:
:mod:`alpmbd.tasks.brax_tasks`, :mod:`alpmbd.tasks.mujoco_rollout`, :mod:`alpmbd.tasks.physics`).
"""

from alpmbd.tasks.base import MPCTask, OpenLoopTask, RewardFn, SchedulableTask, TaskMetrics, TaskState

__all__ = ["MPCTask", "OpenLoopTask", "RewardFn", "SchedulableTask", "TaskMetrics", "TaskState"]

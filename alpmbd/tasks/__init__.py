"""Problems as pure JAX reward functions: numerical studies, vehicle tracking, a point mass, Brax.

:mod:`alpmbd.tasks.base` holds the task protocols: :class:`MPCTask` (what
:mod:`alpmbd.mpc` controls) and :class:`SchedulableTask` (what the adaptive scheduler
trains and runs on).
"""

from alpmbd.tasks.base import MPCTask, RewardFn, SchedulableTask, TaskMetrics, TaskState

__all__ = ["MPCTask", "RewardFn", "SchedulableTask", "TaskMetrics", "TaskState"]

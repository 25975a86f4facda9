"""The Table I physics tasks' definitions: their specs and registry, Brax environments, MuJoCo rewards and resets.

One :class:`~alpmbd.tasks.physics.specs.BraxTaskSpec` per task is all a Table I task is
(:func:`~alpmbd.tasks.physics.specs.register_task_spec` adds one); the task classes that
run them are :class:`alpmbd.tasks.brax_tasks.BraxTask` (Brax's pipelines) and
:class:`alpmbd.tasks.mujoco_rollout.MujocoTask` (MuJoCo's C engine), both
:class:`alpmbd.tasks.base.OpenLoopTask`.

Modules (each imports only those above it in this list, and nothing outside ``alpmbd.tasks.physics``
except :mod:`alpmbd.validation`):

* :mod:`~alpmbd.tasks.physics.brax_envs` -- Brax imported on first use; our ``TorsoEnv``,
  ``Hopper`` and ``Walker2d``; the environment factories of the specs.
* :mod:`~alpmbd.tasks.physics.rewards` -- the ``mujoco`` backend's reward formulas
  (:class:`~alpmbd.tasks.physics.rewards.RewardKind`) and their parameters
  (:class:`~alpmbd.tasks.physics.rewards.RewardSpec`).
* :mod:`~alpmbd.tasks.physics.resets` -- the ``mujoco`` backend's reset distributions (JAX).
* :mod:`~alpmbd.tasks.physics.specs` -- :class:`~alpmbd.tasks.physics.specs.BraxTaskSpec`,
  :class:`~alpmbd.tasks.physics.specs.MujocoSpec`, the registry and the six built-in tasks.
* :mod:`~alpmbd.tasks.physics.mujoco_model` -- a task's MuJoCo physics settings read from
  Brax's environment on ``mjx``, and the ``MjModel`` built from them.
* :mod:`~alpmbd.tasks.physics.mujoco_task` -- :class:`~alpmbd.tasks.physics.mujoco_task.MujocoTask`,
  the open-loop task on the C engine (the engine itself is :mod:`alpmbd.tasks.mujoco_rollout`).

Nothing is imported with this package: importing a module of it imports only what that module needs.
"""

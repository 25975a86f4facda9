"""The Table I tasks: one :class:`BraxTaskSpec` each, in one registry (:data:`TASK_SPECS`).

A spec holds everything a task is: its name, its label in tables and plots, its default
backend, its temperature, its Brax environment factory and (for the ``mujoco`` backend) a
:class:`MujocoSpec`: the MJCF asset, the reward formula and the reset distribution. Table I's
rows and labels, the CLI's task choices, the temperatures and both task classes
(:func:`alpmbd.tasks.brax_tasks.make_task`) read the registry, so a new task is one spec
plus one line::

    from alpmbd.tasks.brax_tasks import TASK_SPECS, register_task_spec
    register_task_spec(dataclasses.replace(TASK_SPECS["hopper"], name="hopper_hot", label="Hopper-1", temperature=1.0))

The six built-in tasks come first, in the paper's row order (ant, hopper, halfcheetah,
walker2d, reacher, pusher): default backend ``positional`` (``generalized`` for pusher),
temperature 1.0 for ant, reacher and pusher, 0.1 for hopper, halfcheetah and walker2d, Brax's own environments
(:class:`~alpmbd.tasks.physics.brax_envs.Hopper` and
:class:`~alpmbd.tasks.physics.brax_envs.Walker2d` are ours on Brax's ``hopper.xml``/``walker2d.xml``).

Backends of ``reacher`` and ``pusher`` (chosen here; the locomotion tasks use ``positional``): both
run and stay finite on ``positional`` and ``generalized``; each uses the faster one on a CPU
(``docs/brax.md`` has the measurement): ``reacher`` ``positional`` (the MBD tasks' backend;
Brax retunes its timestep and gears for it), ``pusher`` ``generalized`` (Brax's default for
it; on ``positional`` Brax needs 50 physics steps of 1 ms per action instead of 5 of 10 ms of
simulated time).
The temperatures were chosen on seeds 100-104, which no table reports, from the grid 0.1, 0.3, 1, 3
at the quick budget on ``mujoco`` (``studies/table1/run_temperature_study.sh``; its records are
``results/table1-temperatures/cells.jsonl``, to which ``tests/test_table1.py`` applies the rule again and holds
these values). The MBD
reference code's own (ant 0.1, halfcheetah 0.4, hopper and walker2d 0.1, else 0.1) are Table I's ``paper``
protocol (:data:`alpmbd.experiments.table1.config.REFERENCE_TEMPERATURES`).

``TABLE_TASKS`` (the registry's order: the six built-ins in the paper's row order, then
registered tasks in the order they were registered) and ``TASKS`` (alphabetical) are
tuples read from the registry each time the module attribute is read (:func:`table_tasks`, :func:`task_names`).
"""

from __future__ import annotations

import dataclasses
import types
from collections.abc import Callable, Mapping
from typing import Any

from alpmbd import validation
from alpmbd.tasks.physics import brax_envs, rewards
from alpmbd.tasks.physics.resets import NoisyReset, ResetFn, pusher_reset, reacher_reset

BACKENDS = ("positional", "generalized", "mjx", "mujoco")
"""Backends accepted as an override: Brax's ``positional``, ``generalized`` and ``mjx`` pipelines, and
``mujoco`` (MuJoCo's C engine on the ``mjx`` backend's model, :mod:`alpmbd.tasks.mujoco_rollout`)."""
TEMPERATURE_SOURCES = ("MBD", "ours")
"""Where a task's temperature comes from: the MBD reference, or measured here (``docs/brax.md``)."""


@dataclasses.dataclass(frozen=True)
class MujocoSpec:
    """What the ``mujoco`` backend needs of a task besides its Brax environment on ``mjx``.

    The C engine runs the model Brax builds for ``mjx`` (its solver options, timestep, gears
    and frame skip are read from that environment, :func:`alpmbd.tasks.mujoco_rollout.physics_of`);
    the reward and the reset are reimplemented outside Brax, and named here.

    Attributes:
      asset: the MJCF file under Brax's ``envs/assets`` the task's environment is built from, e.g. ``"hopper.xml"``.
      reward: its reward formula, a key of :data:`~alpmbd.tasks.physics.rewards.REWARD_KINDS` (which
        brings the sensors and sites the formula reads); the formula's parameters are read from the environment.
      reset: its reset distribution, a :data:`~alpmbd.tasks.physics.resets.ResetFn`
        (:mod:`alpmbd.tasks.physics.resets` has the built-in tasks').
      healthy: add Brax's constant healthy reward (the environment's ``_healthy_reward``) to a
        ``forward`` reward, as ant does. Brax pays it at every step only when the environment
        terminates when unhealthy, so that setting is required (``done`` is ignored in Table I).
      scale_controls: map the actions from ``[-1, 1]`` to the actuators' control range before they
        are applied, as Brax's pusher's ``step`` does (else they are applied as they are).
    """

    asset: str
    reward: str
    reset: ResetFn
    healthy: bool = False
    scale_controls: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.asset, str) or not self.asset.endswith(".xml"):
            raise validation.InputError(f"asset must be an MJCF file name ending in .xml, got {self.asset!r}.")
        validation.check_choice("reward kind", self.reward, tuple(rewards.REWARD_KINDS))
        if not callable(self.reset):
            raise validation.InputError(f"reset must be callable as reset(init_q, nv, key), got {self.reset!r}.")
        if self.healthy and self.reward != "forward":
            raise validation.InputError(f"healthy needs the forward reward kind, got reward kind {self.reward!r}.")


@dataclasses.dataclass(frozen=True)
class BraxTaskSpec:
    """One Table I task: what the table, the CLI, the sweep and both backends need to know about it.

    Attributes:
      name: identifier (CLI choice, file names, result keys), e.g. ``"hopper"``.
      label: display name in tables and plots, e.g. ``"Hopper"``.
      backend: the Brax physics pipeline it runs on unless overridden (one of :data:`BACKENDS`).
      temperature: normalized-softmax temperature ``lambda`` of the MBD methods and MPPI on it (> 0).
      make_env: ``make_env(backend) -> PipelineEnv``, the Brax environment on that backend.
      temperature_source: ``"MBD"`` (the MBD reference's value) or ``"ours"`` (chosen by measurement; the six
        built-in tasks': on seeds 100-104, ``docs/brax.md``).
      mujoco: what the ``mujoco`` backend needs (:class:`MujocoSpec`); None: the task has no ``mujoco`` backend.
    """

    name: str
    label: str
    backend: str
    temperature: float
    make_env: Callable[[str], Any]
    temperature_source: str = "MBD"
    mujoco: MujocoSpec | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name or not self.name.replace("_", "").isalnum():
            raise validation.InputError(f"task name must be letters, digits or '_', got {self.name!r}.")
        validation.check_choice("backend", self.backend, BACKENDS)
        validation.check_positive("temperature", self.temperature)
        if not callable(self.make_env):
            raise validation.InputError(f"make_env must be callable as make_env(backend), got {self.make_env!r}.")
        validation.check_choice("temperature source", self.temperature_source, TEMPERATURE_SOURCES)
        if self.mujoco is not None and not isinstance(self.mujoco, MujocoSpec):
            raise validation.InputError(f"mujoco must be a MujocoSpec or None, got {type(self.mujoco).__name__}.")
        if self.backend == "mujoco" and self.mujoco is None:
            raise validation.InputError(f"task {self.name!r} runs on mujoco by default, so it needs a MujocoSpec.")


_TORSO_RESET = NoisyReset(5e-3, 5e-3)  # our TorsoEnv's
_BRAX_RESET = NoisyReset(0.1, 0.1, qd_normal=True)  # Brax's ant and halfcheetah: uniform q, normal qd noise
_BUILTIN_SPECS = (
    BraxTaskSpec(
        "ant", "Ant", "positional", 1.0, brax_envs.brax_env("ant"), "ours",
        mujoco=MujocoSpec("ant.xml", "forward", _BRAX_RESET, healthy=True),
    ),
    BraxTaskSpec(
        "hopper", "Hopper", "positional", 0.1, brax_envs.hopper, "ours",
        mujoco=MujocoSpec("hopper.xml", "torso", _TORSO_RESET),
    ),
    BraxTaskSpec(
        "halfcheetah", "HalfCheetah", "positional", 0.1, brax_envs.brax_env("halfcheetah"), "ours",
        mujoco=MujocoSpec("half_cheetah.xml", "forward", _BRAX_RESET),
    ),
    BraxTaskSpec(
        "walker2d", "Walker2D", "positional", 0.1, brax_envs.walker2d, "ours",
        mujoco=MujocoSpec("walker2d.xml", "torso", _TORSO_RESET),
    ),
    BraxTaskSpec(
        "reacher", "Reacher", "positional", 1.0, brax_envs.brax_env("reacher"), "ours",
        mujoco=MujocoSpec("reacher.xml", "reacher", reacher_reset),
    ),
    BraxTaskSpec(
        "pusher", "Pusher", "generalized", 1.0, brax_envs.brax_env("pusher"), "ours",
        mujoco=MujocoSpec("pusher.xml", "pusher", pusher_reset, scale_controls=True),
    ),
)  # fmt: skip
BUILTIN_TASKS: tuple[str, ...] = tuple(spec.name for spec in _BUILTIN_SPECS)
"""The six tasks of the paper's Table I, in its row order."""

_SPECS: dict[str, BraxTaskSpec] = {spec.name: spec for spec in _BUILTIN_SPECS}
TASK_SPECS: Mapping[str, BraxTaskSpec] = types.MappingProxyType(_SPECS)
"""The registry, ``name -> BraxTaskSpec``, in :func:`table_tasks` order (a read-only view that follows
:func:`register_task_spec` and :func:`unregister_task_spec`)."""


def register_task_spec(spec: BraxTaskSpec) -> BraxTaskSpec:
    """Add ``spec`` to :data:`TASK_SPECS` (a new row of Table I, after the others); returns it.

    Raises:
      InputError: for something that is not a :class:`BraxTaskSpec`, or a name already registered.
    """
    if not isinstance(spec, BraxTaskSpec):
        raise validation.InputError(f"a task spec must be a BraxTaskSpec, got {type(spec).__name__}.")
    if spec.name in _SPECS:
        raise validation.InputError(
            f"task {spec.name!r} is already registered; register the new spec under a name other than "
            f"{', '.join(_SPECS)}."
        )
    _SPECS[spec.name] = spec
    return spec


def unregister_task_spec(name: str) -> None:
    """Remove a registered task (for tests and notebooks); unknown names are ignored.

    Raises:
      InputError: for one of :data:`BUILTIN_TASKS` (the paper's rows stay).
    """
    if name in BUILTIN_TASKS:
        raise validation.InputError(f"task {name!r} is one of Table I's built-in rows and cannot be unregistered.")
    _SPECS.pop(name, None)


def table_tasks() -> tuple[str, ...]:
    """Registered task names in Table I's row order: the paper's six, then the others as registered."""
    return tuple(_SPECS)


def task_names() -> tuple[str, ...]:
    """Registered task names in alphabetical order (the CLI's choices and error messages)."""
    return tuple(sorted(_SPECS))


def get_task_spec(name: str) -> BraxTaskSpec:
    """The spec of task ``name``; one sentence listing the tasks if unknown."""
    validation.check_choice("task", name, task_names())
    return _SPECS[name]


def get_mujoco_spec(name: str) -> MujocoSpec:
    """The :class:`MujocoSpec` of task ``name``; one sentence if the task is unknown or has none."""
    spec = get_task_spec(name)
    if spec.mujoco is None:
        others = ", ".join(b for b in BACKENDS if b != "mujoco")
        raise validation.InputError(f"task {name!r} has no mujoco backend (no MujocoSpec); use one of {others}.")
    return spec.mujoco


def __getattr__(name: str) -> Any:  # TABLE_TASKS and TASKS, read from the registry at each access
    if name == "TABLE_TASKS":
        return table_tasks()
    if name == "TASKS":
        return task_names()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

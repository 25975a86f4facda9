"""Table I's settings: the budgets (``quick``, ``paper``), the sweep's configuration, the method of a column.

The columns are the methods of :data:`alpmbd.methods.METHOD_SPECS` (its order is the
table's), the rows the tasks of :data:`alpmbd.tasks.brax_tasks.TASK_SPECS`. A method's
parameters are its registered defaults, except where :class:`Table1Config` overrides a
parameter of that name (``sigma_max``, ``beta0``, ``beta1``, ``sigma``, ``elite_fraction``).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from alpmbd import methods as methods_lib
from alpmbd import validation
from alpmbd.experiments import method_args
from alpmbd.tasks import brax_tasks

SCALES = ("quick", "paper")
RENDER_FORMATS = ("gif", "html", "both")
"""Formats of the renders: ``gif`` (MuJoCo's offscreen renderer; views offline), ``html`` (Brax's
viewer; loads its script from a CDN) or ``both``."""


@dataclasses.dataclass(frozen=True)
class Budget:
    """Samples per level ``N``, noise levels ``T`` (``T - 1`` iterations) and horizon ``H``."""

    num_samples: int
    T: int
    horizon: int

    def __post_init__(self) -> None:
        validation.check_int_at_least("samples (N)", self.num_samples, 1)
        validation.check_int_at_least("T", self.T, 2)
        validation.check_int_at_least("horizon (H)", self.horizon, 1)

    @property
    def env_steps(self) -> int:
        """Environment steps of one solve: ``N H (T - 1)`` samples plus the final sequence's ``H``."""
        return self.num_samples * self.horizon * (self.T - 1) + self.horizon


PAPER = Budget(num_samples=2048, T=100, horizon=50)
QUICK = Budget(num_samples=192, T=12, horizon=50)
"""Quick scale: the whole 6 x 4 x 5 table within 2 hours on a 2-core CPU (``docs/brax.md``)."""
BUDGETS = {"quick": QUICK, "paper": PAPER}

PROTOCOLS = ("ours", "paper")
"""How Table I is run: ``ours`` (this library's baselines, the paper's VP std, the temperatures chosen on seeds
that are not reported) or ``paper`` (as the MBD reference code runs it: its baselines, its VP std, its
temperatures)."""
PROTOCOL_METHODS = {"paper": ("cem-ref", "mppi-ref", "vp-ref", "lp")}
"""The default columns of a protocol other than ``ours`` (``ours``: :func:`alpmbd.methods.default_methods`)."""
REFERENCE_TEMPERATURES = {"ant": 0.1, "halfcheetah": 0.4, "hopper": 0.1, "walker2d": 0.1}
"""The MBD reference code's recommended temperature per task (``temp_recommend`` in ``mbd/planners``)."""
REFERENCE_DEFAULT_TEMPERATURE = 0.1
"""The MBD reference code's temperature of a task it recommends none for (its ``temp_sample`` default)."""

PARAM_OVERRIDES = ("sigma_max", "beta0", "beta1", "sigma", "elite_fraction")
"""Fields of :class:`Table1Config` that override the registered parameter of the same name."""


@dataclasses.dataclass(frozen=True)
class Table1Config:
    """One Table I sweep.

    Attributes:
      scale: ``quick`` or ``paper`` (the budget, unless overridden below).
      tasks: tasks to run (rows), from :data:`alpmbd.tasks.brax_tasks.TASK_SPECS`
        (default: every task registered when the config is made, in Table I's row order:
        the paper's six, then the tasks registered with ``register_task_spec``).
      protocol: one of :data:`PROTOCOLS`: the default columns and temperatures. ``ours``: every method
        registered when the config is made but the MBD reference baselines
        (:func:`alpmbd.methods.default_methods`), each task's own temperature
        (:attr:`~alpmbd.tasks.brax_tasks.BraxTaskSpec.temperature`). ``paper``: the MBD reference code's
        baselines and VP std (:data:`PROTOCOL_METHODS`) and its temperatures (:data:`REFERENCE_TEMPERATURES`,
        else :data:`REFERENCE_DEFAULT_TEMPERATURE`). Recorded in every cell's key; a cell written before
        the field is ``ours``.
      methods: methods to run (columns), from :data:`alpmbd.methods.METHOD_SPECS` (default: the protocol's).
      seeds: how many seeds per (task, method), >= 1: ``first_seed .. first_seed + seeds - 1``.
      first_seed: the first seed, >= 0 (a job of a sweep split over processes or machines runs
        its own seed range into a shared ``--out``; a run over all seeds then assembles).
      devices: devices the sample axis is sharded over (None: all that JAX sees).
      backend: backend for every task (None: each task's default), one of
        :data:`alpmbd.tasks.brax_tasks.BACKENDS`; ``mujoco`` is MuJoCo's C engine.
      threads: threads of the ``mujoco`` backend's rollout pool (None: every usable core);
        results do not depend on it. Ignored by the Brax backends.
      temperature: weighting temperature for every task (None: the protocol's, see ``protocol``).
      temperatures: per-task temperatures, ``(task, value)`` pairs or a mapping, for the tasks they name
        (under ``temperature``, over the protocol's).
      num_samples, T, horizon: overrides of the scale's budget (None: keep).
      sigma_max: LP-MBD's top std (None: the registered default, 1.8).
      beta0, beta1: VP-MBD's schedule (None: the registered defaults, 1e-4 and 1e-2).
      sigma: MPPI's constant std and CEM's initial std (None: the registered default, 0.3).
      elite_fraction: CEM's elite fraction (None: the registered default, 0.1).
        Each of these five overrides the parameter of that name of every selected method
        that has one (:meth:`method_params`).
      params: overrides of other method parameters (of a method registered outside), ``(name, value)``
        pairs or a mapping, applied the same way. Every override must be a parameter of a selected method.
      fast_compile: on a CPU, compile with XLA's ``xla_cpu_use_fusion_emitters=False``
        (about a third less compile time at the same speed; ``docs/brax.md``).
      render: write the renders and the convergence plot.
      render_format: the renders' format, one of :data:`RENDER_FORMATS` (default ``gif``, as
        the CLI's ``--render``). Renders are no results: this is not part of a cell's key or of the sweep's
        identity, and a GIF without an OpenGL backend is skipped with one sentence.
      imports: modules or ``.py`` files imported first (where outside methods register themselves; the
        CLI imports them before it builds its parser, so that ``methods`` defaults to every one registered, the
        MBD reference baselines aside: :func:`alpmbd.methods.default_methods`).
    """

    scale: str = "quick"
    tasks: tuple[str, ...] = dataclasses.field(default_factory=brax_tasks.table_tasks)
    methods: tuple[str, ...] | None = None
    protocol: str = "ours"
    seeds: int = 5
    first_seed: int = 0
    devices: int | None = None
    backend: str | None = None
    threads: int | None = None
    temperature: float | None = None
    temperatures: tuple[tuple[str, float], ...] = ()
    num_samples: int | None = None
    T: int | None = None
    horizon: int | None = None
    sigma_max: float | None = None
    beta0: float | None = None
    beta1: float | None = None
    sigma: float | None = None
    elite_fraction: float | None = None
    fast_compile: bool = True
    render: bool = True
    render_format: str = "gif"
    params: tuple[tuple[str, float], ...] = ()
    imports: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        from alpmbd.tasks import registry

        object.__setattr__(self, "imports", tuple(str(m) for m in self.imports))
        for target in self.imports:
            registry.import_plugin(target)
        object.__setattr__(self, "params", method_args.normalize_pairs(self.params, PARAM_OVERRIDES))
        validation.check_choice("scale", self.scale, SCALES)
        validation.check_choice("protocol", self.protocol, PROTOCOLS)
        if self.methods is None:
            object.__setattr__(self, "methods", PROTOCOL_METHODS.get(self.protocol) or methods_lib.default_methods())
        object.__setattr__(self, "methods", tuple(self.methods))
        object.__setattr__(self, "temperatures", _temperature_pairs(self.temperatures))
        validation.check_choice("render format", self.render_format, RENDER_FORMATS)
        if not self.tasks:
            raise validation.InputError("tasks must name at least one task.")
        for task in self.tasks:
            validation.check_choice("task", task, brax_tasks.TASKS)
        if not self.methods:
            raise validation.InputError("methods must name at least one method.")
        for method in self.methods:
            validation.check_choice("method", method, methods_lib.method_names())
        if len(set(self.tasks)) != len(self.tasks) or len(set(self.methods)) != len(self.methods):
            raise validation.InputError("tasks and methods must not repeat a name.")
        validation.check_int_at_least("seeds", self.seeds, 1)
        validation.check_int_at_least("first seed", self.first_seed, 0)
        if self.devices is not None:
            validation.check_int_at_least("devices", self.devices, 1)
        if self.backend is not None:
            validation.check_choice("backend", self.backend, brax_tasks.BACKENDS)
        if self.threads is not None:
            from alpmbd.tasks import mujoco_rollout

            mujoco_rollout.check_threads(self.threads)
        if self.temperature is not None:
            validation.check_positive("temperature", self.temperature)
        for task, value in self.temperatures:
            validation.check_choice("task of a per-task temperature", task, self.tasks)
            validation.check_positive(f"temperature of {task}", value)
        self.budget  # noqa: B018  (checks N, T, H)
        checks = {
            "sigma_max": validation.check_positive,
            "beta0": lambda name, v: validation.check_open_interval(name, v, 0.0, 1.0),
            "beta1": lambda name, v: validation.check_open_interval(name, v, 0.0, 1.0),
            "sigma": validation.check_positive,
            "elite_fraction": lambda name, v: validation.check_half_open_interval(name, v, 0.0, 1.0),
        }
        method_args.check_params(self.param_overrides(), self.methods, "--methods")
        for name, value in self.param_overrides().items():
            if name in checks:
                checks[name](name, value)
        for method in self.methods:  # a parameter of an outside method: its schedule's own checks
            make_method(method, self.method_params(method), self.budget, 1.0).schedule.validate()

    @property
    def seed_range(self) -> range:
        """The seeds of this sweep: ``first_seed .. first_seed + seeds - 1``."""
        return range(self.first_seed, self.first_seed + self.seeds)

    @property
    def budget(self) -> Budget:
        """The scale's budget with the overrides applied."""
        base = BUDGETS[self.scale]
        return Budget(
            num_samples=base.num_samples if self.num_samples is None else self.num_samples,
            T=base.T if self.T is None else self.T,
            horizon=base.horizon if self.horizon is None else self.horizon,
        )

    def temperature_of(self, task) -> float:
        """The temperature used on ``task`` (a :class:`~alpmbd.tasks.brax_tasks.BraxTask`): ``temperature``, else
        its entry of ``temperatures``, else the protocol's (``ours``: the task's own; ``paper``: the reference's)."""
        if self.temperature is not None:
            return float(self.temperature)
        per_task = dict(self.temperatures)
        if task.name in per_task:
            return per_task[task.name]
        if self.protocol == "paper":
            return REFERENCE_TEMPERATURES.get(task.name, REFERENCE_DEFAULT_TEMPERATURE)
        return task.temperature

    def param_overrides(self) -> dict[str, float]:
        """``{parameter: value}`` of the :data:`PARAM_OVERRIDES` fields that are set (not None), then ``params``."""
        fields = {name: getattr(self, name) for name in PARAM_OVERRIDES if getattr(self, name) is not None}
        return fields | dict(self.params)

    def method_params(self, method: str) -> dict[str, Any]:
        """Schedule/weighting parameters of ``method`` (the same for every task).

        The method's registered parameters (:attr:`alpmbd.methods.MethodSpec.params`, in
        their order) with their defaults, overridden by this config's field of the same name.

        Raises:
          InputError: for a method that is not registered.
        """
        return methods_lib.get_spec(method).pick_params(self.param_overrides())


def _temperature_pairs(value) -> tuple[tuple[str, float], ...]:
    """``temperatures`` as sorted ``(task, float)`` pairs (from pairs or a mapping); one sentence if malformed."""
    items = value.items() if isinstance(value, dict) else value
    try:
        pairs = {str(task): float(v) for task, v in items}
    except (TypeError, ValueError):
        raise validation.InputError(
            f"temperatures must be (task, value) pairs or a mapping of task to a number, got {value!r}."
        ) from None
    return tuple(sorted(pairs.items()))


def make_method(method: str, params: dict, budget: Budget, temperature: float) -> methods_lib.Method:
    """The sampler method of one column: ``N`` samples, ``T - 1`` levels of history, the task's temperature."""
    common = {"num_samples": budget.num_samples, "temperature": temperature, "history": budget.T - 1}
    return methods_lib.get_spec(method).build(params, **common)

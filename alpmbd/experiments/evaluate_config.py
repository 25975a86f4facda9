"""``alpmbd evaluate``'s configuration: which controller (a fixed method, a policy, an oracle, best-of-K), on which
task and episodes, with which sampler; every value checked when the config is made."""

from __future__ import annotations

import dataclasses
from typing import Any

from alpmbd import methods, mpc, validation
from alpmbd import sampler as sampler_lib
from alpmbd.evaluation import lookahead_oracle as lookahead_lib
from alpmbd.evaluation import oracle as oracle_lib
from alpmbd.evaluation import task_evaluation
from alpmbd.evaluation.batched_episodes import (
    DEFAULT_BATCH,
    DEFAULT_T,
    GUARD_SIGMA_MAX,
    GUARD_T,
    GUARD_THRESHOLD,
    MIN_LATENCY_CALLS,
    Scheduler,
    fixed_scheduler,
    policy_scheduler,
)
from alpmbd.evaluation.evaluation_summary import ORACLE_OUTCOMES
from alpmbd.evaluation.track_sets import (
    VALIDATION_GROUP,
    parse_tracks,
)
from alpmbd.experiments import method_args
from alpmbd.tasks import registry, vehicle

ORACLE_METHODS = ("lp", "cem")
"""The look-ahead oracle's solvers (``--oracle-method``)."""
PARAM_FIELDS = ("sigma_max", "beta0", "beta1")
"""Method parameters :class:`EvaluateConfig` keeps as fields of their own (as its ``config.json`` records them);
every other one is in ``params``."""


# -- the experiment -------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class EvaluateConfig:
    """One evaluation.

    Attributes:
      policy: a policy folder (``policy.npz`` + ``policy.json``); exactly one of ``policy``,
        ``method`` and ``oracle``.
      method: a registered method (``vp``, ``lp``, ``mppi``, ``cem``).
      T: the method's noise levels, >= 2 (None: 17); ``method`` only.
      sigma_max: LP's top std > 0 (None: 1.8); ``lp`` only.
      beta0, beta1: VP's betas in (0, 1) (None: 1e-4, 1e-2); ``vp`` only.
      params: the method's other parameters (:attr:`alpmbd.methods.MethodSpec.params`, e.g. ``sigma``
        of MPPI and CEM or a parameter of a method registered outside), ``(name, value)`` pairs or a
        mapping; each must be one of the method's (None of the above and missing here: its default).
      tracks: comma-separated track groups: ``val`` (default), ``dev``, ``test``, ``ood``
        (:mod:`~alpmbd.evaluation.track_sets`; ``test`` and ``ood`` are sealed), ``s``,
        ``oval``, ``eight``, ``gen-<seed>`` or ``*.json``.
      seeds: episodes per track, >= 1.
      seed: base seed, >= 0 (episode ``(i, j)``: ``fold_in(key(seed + j), i)``).
      observation: the task's observation kind (None: the policy's, ``paper`` for a method);
        with a policy it must equal the policy's.
      num_samples, horizon, temperature: the sampler (``N``, ``H``, ``lambda``).
      batch: episodes per compiled batch, >= 1.
      latency_calls: timed calls per ``T``, >= 20.
      guard: the :class:`~alpmbd.mpc.Guard` of a ``policy`` (or, on a non-vehicle ``task``, of a
        ``method``): when the plan has a planning reward below ``guard_threshold``, re-solve with
        LP-MBD at ``guard_T`` and ``guard_sigma_max`` and apply the better plan.
      guard_threshold, guard_T, guard_sigma_max: the guard's settings (defaults: the ones
        chosen on ``val``, :data:`~alpmbd.evaluation.batched_episodes.GUARD_THRESHOLD`).
      best_of: ``method`` only: ``k >= 2`` solves per step, the best plan applied
        (:class:`~alpmbd.evaluation.oracle.BestOfScheduler`; compute ``k T``); None: one.
      oracle: an oracle scheduler at ``oracle_tolerance`` with ``oracle_probes`` probes per grid point.
      oracle_outcome: what the oracle judges a choice by: ``plan`` (one solve's planning reward,
        :mod:`alpmbd.evaluation.oracle`) or ``lookahead`` (the task reward of ``oracle_window``
        closed-loop steps, a choice per ``oracle_segment`` steps,
        :mod:`alpmbd.evaluation.lookahead_oracle`).
      oracle_segment, oracle_window: the look-ahead oracle's segment and window (steps).
      oracle_sigmas: the LP ``sigma_max`` values the oracle chooses among (each > 0); None: the
        grid's default, :data:`~alpmbd.evaluation.oracle.ORACLE_SIGMAS` (chosen on the vehicle's val).
      oracle_Ts: the ``T`` values the oracle chooses among (each >= 2, increasing); None: the grid's
        default, :data:`~alpmbd.evaluation.oracle.ORACLE_TS`.
      oracle_method: the look-ahead oracle's solver: ``lp`` (LP-MBD, ``oracle_sigmas`` its ``sigma_max``) or
        ``cem`` (CEM with its sampler settings, ``oracle_sigmas`` its initial std; default
        :data:`~alpmbd.methods.DEFAULT_BASELINE_SIGMA`): the oracle over fixed CEM's ``T``. With ``guard``
        (a non-vehicle ``task``), the guard runs after each of the oracle's solves, as for a guarded method.
      against: ``alpmbd evaluate`` folders on the same episodes, each a comparator: the summary
        gets the risk of this controller against it (:func:`alpmbd.evaluation.risk.compare`).
      task: a registered schedulable task (:mod:`alpmbd.tasks.registry`); ``vehicle`` (default) runs on
        ``tracks``; another task on ``episodes`` starts of its own ``random_start``
        (:mod:`alpmbd.evaluation.task_evaluation`), where ``tracks``, ``seeds``, ``observation``
        and ``against`` do not apply.
      task_options: ``(KEY, value)`` options of a non-vehicle task (over a policy's recorded ones).
      imports: modules or ``.py`` files imported first (where outside tasks register themselves).
      episodes: a non-vehicle task's episodes, >= 1.
    """

    policy: str | None = None
    method: str | None = None
    T: int | None = None
    sigma_max: float | None = None
    beta0: float | None = None
    beta1: float | None = None
    params: tuple[tuple[str, float], ...] = ()
    tracks: str = VALIDATION_GROUP
    seeds: int = 1
    seed: int = 0
    observation: str | None = None
    num_samples: int = 100
    horizon: int = 50
    temperature: float = vehicle.TEMPERATURE
    batch: int = DEFAULT_BATCH
    latency_calls: int = MIN_LATENCY_CALLS
    guard: bool = False
    guard_threshold: float = GUARD_THRESHOLD
    guard_T: int = GUARD_T
    guard_sigma_max: float = GUARD_SIGMA_MAX
    best_of: int | None = None
    oracle: bool = False
    oracle_tolerance: float = 0.1
    oracle_probes: int = 1
    oracle_outcome: str = "plan"
    oracle_segment: int = 20
    oracle_window: int = 40
    oracle_sigmas: tuple[float, ...] | None = None
    oracle_Ts: tuple[int, ...] | None = None
    oracle_method: str = "lp"
    against: tuple[str, ...] = ()
    task: str = "vehicle"
    task_options: tuple[tuple[str, Any], ...] = ()
    imports: tuple[str, ...] = ()
    episodes: int = 32

    def __post_init__(self) -> None:
        object.__setattr__(self, "against", tuple(str(p) for p in self.against))
        object.__setattr__(self, "task_options", tuple((str(k), v) for k, v in dict(self.task_options).items()))
        object.__setattr__(self, "imports", tuple(str(m) for m in self.imports))
        if self.oracle_sigmas is not None:
            object.__setattr__(self, "oracle_sigmas", tuple(self.oracle_sigmas))
        if self.oracle_Ts is not None:
            object.__setattr__(self, "oracle_Ts", tuple(self.oracle_Ts))
        object.__setattr__(self, "params", method_args.normalize_pairs(self.params, PARAM_FIELDS))
        for target in self.imports:
            registry.import_plugin(target)
        registry.get_task(self.task)
        validation.check_int_at_least("episodes", self.episodes, 1)
        if self.task != registry.VEHICLE:
            vehicle_only = {
                "--against": bool(self.against),
                "--observation": self.observation is not None,
                "--seeds": self.seeds != 1,
            }
            used = [flag for flag, on in vehicle_only.items() if on]
            if used:
                raise validation.InputError(f"{used[0]} applies to the vehicle task, not to task {self.task!r}.")
        elif self.task_options:
            raise validation.InputError(
                f"--task-option applies to a non-vehicle --task; the vehicle runs on --tracks, got "
                f"{[k for k, _ in self.task_options]}."
            )
        given = [self.policy is not None, self.method is not None, bool(self.oracle)]
        if sum(given) != 1:
            names = "neither" if not any(given) else "more than one"
            raise validation.InputError(
                f"give exactly one of --policy DIR, --method {'|'.join(methods.method_names())} and --oracle, "
                f"got {names}."
            )
        if self.best_of is not None:
            if self.method is None:
                raise validation.InputError("--best-of applies to --method, not to --policy or --oracle.")
            validation.check_int_at_least("best-of k", self.best_of, 2)
        validation.check_choice("oracle outcome", self.oracle_outcome, ORACLE_OUTCOMES)
        validation.check_choice("oracle method", self.oracle_method, ORACLE_METHODS)
        if self.oracle_method != "lp" and not (self.oracle and self.oracle_outcome == "lookahead"):
            raise validation.InputError(
                f"--oracle-method {self.oracle_method} applies to --oracle with --oracle-outcome lookahead."
            )
        if self.oracle:
            self.oracle_grid()  # checks the tolerance and probes
        given = self.method_params()
        if self.method is None and (self.T is not None or given):
            flags = ", ".join(method_args.flag(n) for n in method_args.param_names())
            raise validation.InputError(
                f"--T and the method parameters ({flags}) apply to --method, not --policy or --oracle (the policy "
                "or the oracle picks its schedule)."
            )
        if self.method is not None:
            validation.check_choice("method", self.method, methods.method_names())
            method_args.check_params(given, [self.method])
            if self.T is not None:
                validation.check_int_at_least("T", self.T, 2)
        parse_tracks(self.tracks)
        validation.check_int_at_least("seeds", self.seeds, 1)
        validation.check_int_at_least("seed", self.seed, 0)
        if self.observation is not None:
            validation.check_choice("observation", self.observation, vehicle.OBSERVATIONS)
        validation.check_int_at_least("samples (N)", self.num_samples, 1)
        validation.check_int_at_least("H (horizon)", self.horizon, 1)
        validation.check_positive("temperature", self.temperature)
        validation.check_int_at_least("batch", self.batch, 1)
        validation.check_int_at_least("latency_calls", self.latency_calls, MIN_LATENCY_CALLS)
        if self.guard and self.policy is None:
            if self.task == registry.VEHICLE:
                raise validation.InputError(
                    "--guard applies to --policy on the vehicle task, not to --method or --oracle."
                )
            if self.method is None and self.oracle_outcome != "lookahead":
                raise validation.InputError(
                    f"--guard applies to --policy, --method or the look-ahead --oracle on task {self.task!r}, not "
                    "to the plan oracle."
                )
        if self.guard and self.best_of is not None:
            raise validation.InputError("--guard applies to one solve per step, not to --best-of.")
        self.policy_guard()  # checks the guard's settings
        if self.method is not None:
            self.scheduler()  # checks the schedule parameters

    def method_params(self) -> dict[str, float]:
        """``{parameter: value}`` of the method parameters given: the fields of :data:`PARAM_FIELDS` that are
        set, then ``params``."""
        fields = {name: getattr(self, name) for name in PARAM_FIELDS if getattr(self, name) is not None}
        return fields | dict(self.params)

    def oracle_grid(self) -> oracle_lib.OracleGrid | lookahead_lib.LookaheadGrid:
        """The oracle's grid (default choices) at this config's outcome, tolerance, probes (and segment, window)."""
        sigmas = {} if self.oracle_sigmas is None else {"sigmas": tuple(float(x) for x in self.oracle_sigmas)}
        if self.oracle_Ts is not None:
            sigmas["Ts"] = self.oracle_Ts
        if self.oracle_outcome == "lookahead":
            if self.oracle_method == "cem" and self.oracle_sigmas is None:
                sigmas["sigmas"] = (methods.DEFAULT_BASELINE_SIGMA,)
            return lookahead_lib.LookaheadGrid(
                probes=self.oracle_probes,
                segment=self.oracle_segment,
                window=self.oracle_window,
                tolerance=self.oracle_tolerance,
                schedule="constant" if self.oracle_method == "cem" else "lp",
                **sigmas,
            )
        return oracle_lib.OracleGrid(probes=self.oracle_probes, tolerance=self.oracle_tolerance, **sigmas)

    def policy_guard(self) -> mpc.Guard | None:
        """The policy's guard this config names, or None."""
        if not self.guard:
            return None
        return mpc.Guard.lp(self.guard_threshold, self.guard_T, self.guard_sigma_max)

    def scheduler(self) -> Scheduler:
        """The scheduler this config names (a policy is loaded: InputError for a bad folder or observation)."""
        if self.task != registry.VEHICLE and self.policy is not None:
            return task_evaluation.load_task_policy(
                self.policy, self.task, self.num_samples, self.temperature, self.policy_guard()
            )
        if self.policy is not None:
            return policy_scheduler(
                self.policy, self.num_samples, self.temperature, self.observation, self.policy_guard()
            )
        if self.oracle:
            config = sampler_lib.SamplerConfig(num_samples=self.num_samples, temperature=self.temperature)
            if self.oracle_outcome == "lookahead":
                if self.oracle_method == "cem":  # CEM's elites and std update, as the fixed method runs
                    config = methods.cem(num_samples=self.num_samples, temperature=self.temperature).config
                return lookahead_lib.LookaheadOracleScheduler(self.oracle_grid(), config, self.policy_guard())
            return oracle_lib.OracleScheduler(self.oracle_grid(), config)
        params = self.method_params()
        T = DEFAULT_T if self.T is None else self.T
        if self.best_of is not None:
            return oracle_lib.best_of_scheduler(
                self.method, T, self.best_of, params, self.num_samples, self.temperature
            )
        fixed = fixed_scheduler(self.method, T, params, self.num_samples, self.temperature)
        if self.guard:  # a non-vehicle task only (checked above)
            return task_evaluation.GuardedFixed(fixed, self.policy_guard())
        return fixed

"""The configuration of a scheduler-training run (``alpmbd train``): the task and its options, the action space,
the compute penalty, the MPC solve and the PPO settings; every value checked when the config is made, and
read back from a run's ``config.json`` (also those written before a field existed)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from alpmbd import mpc, validation
from alpmbd.adaptive import ppo
from alpmbd.adaptive.env import SchedulerEnv
from alpmbd.adaptive.policy import PolicyConfig, SchedulerPolicy
from alpmbd.adaptive.spaces import Space, make_space, space_kinds
from alpmbd.evaluation.episode_schedulers import GUARD_SIGMA_MAX, GUARD_T, GUARD_THRESHOLD
from alpmbd.tasks import registry, vehicle
from alpmbd.tasks.vehicle import track_files

SIGMA_SPACES: tuple[str, ...] = ("alp", "acem")
"""The spaces whose continuous part is one std on a squashed range: ``--sigma-*`` sets it."""

RANDOM_TRACKS = registry.RANDOM_TRACKS
"""The ``track`` value that trains on the distribution of generated tracks."""
VEHICLE_FIELDS = tuple(f.name for f in dataclasses.fields(registry.VehicleOptions))
"""The vehicle's options, kept as fields of :class:`TrainConfig` (``--track``, ``--observation``, ...)."""


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """One scheduler-training run.

    Attributes:
      task: a registered schedulable task (:func:`alpmbd.tasks.registry.task_names`), ``vehicle`` by default;
        the fields from ``track`` to ``start_speed_min`` are the vehicle's options (left at their
        defaults for another task), ``task_options`` those of another task.
      task_options: ``(KEY, value)`` pairs of a non-vehicle task's options (text values are converted
        by the option's type).
      imports: modules or ``.py`` files imported before the task is looked up (where outside tasks
        register themselves; a resumed run imports them again).
      scheduler: a registered scheduler space (:func:`alpmbd.adaptive.spaces.space_kinds`):
        ``alp`` (learns ``T, sigma_max``), ``avp`` (learns ``T, beta0, beta1``) or ``acem`` (learns ``T`` and
        CEM's initial std ``sigma``, solved by CEM).
      track: ``random`` (default): every episode drives a track drawn from a bank of
        ``train_tracks`` generated training tracks (:func:`alpmbd.tasks.vehicle.seed_sets.training_bank`,
        seeds disjoint from every evaluation set); or one fixed track, a registered name
        (``s``, ``oval``, ``eight``) or a ``.json`` track file.
      train_tracks: size of the bank of generated tracks (with ``track = random``), >= 1.
      sigma_param: ALP's ``sigma_max`` parameterization, ``squash`` (a bijection onto its range,
        no clipping) or ``clip`` (the clipped Gaussian of runs made before it existed).
      sigma_init: ALP's initial ``sigma_max`` (``acem``: CEM's initial std; the centre of the policy's first
        distribution over it), strictly inside the space's range ``(0.05, 3.0)`` with ``squash``; the
        default 1.8 is the paper's fixed LP-MBD value (fixed CEM's std is 0.3). Ignored by ``avp``.
      sigma_low, sigma_high: the range of ``sigma_max`` (``acem``: of CEM's std) the policy may apply,
        ``0 < sigma_low < sigma_high`` (default ``(0.05, 3.0)``); a floor above 0.05 keeps a policy off the
        small values that collide. Ignored by ``avp``.
      observation: what the scheduler sees, ``paper`` (the paper's 5 inputs) or ``preview``
        (:meth:`alpmbd.tasks.vehicle.VehicleTask.observation`).
      w_T: compute-penalty weight of ``r - w_T T / T_max``, >= 0.
      T_min, T_max: range of ``T``.
      start_lateral: training starts shifted sideways by up to this many metres.
      start_heading: and rotated by up to this many radians.
      start_span: episodes start anywhere in the first ``start_span`` fraction of the track.
      start_speed_min: at a speed between ``start_speed_min * v_ref`` and ``v_ref``
        (the four make the task's :class:`~alpmbd.tasks.vehicle.StartDistribution`).
      num_samples: ``N`` of every MPC solve.
      horizon: ``H`` of every MPC solve.
      temperature: the sampler's weighting temperature.
      hidden: hidden widths of the actor and critic MLPs.
      checkpoint_every: iterations between checkpoints, >= 1.
      guard: train with the :class:`~alpmbd.mpc.Guard` of ``guard_threshold``, ``guard_T`` and
        ``guard_sigma_max`` (LP-MBD) after every solve, as ``alpmbd evaluate --guard`` runs it; its
        fallback levels count in the compute penalty. Off by default.
      guard_threshold, guard_T, guard_sigma_max: the guard's settings (defaults: ``evaluate``'s).
      ppo: the PPO hyperparameters (``ppo.seed`` is the run's seed).
    """

    task: str = registry.VEHICLE
    task_options: tuple[tuple[str, Any], ...] = ()
    imports: tuple[str, ...] = ()
    scheduler: str = "alp"
    track: str = "random"
    train_tracks: int = 2048
    observation: str = "paper"
    sigma_param: str = "squash"
    sigma_init: float = 1.8
    sigma_low: float = 0.05
    sigma_high: float = 3.0
    w_T: float = 0.02
    T_min: int = 2
    T_max: int = 30
    start_lateral: float = 0.3
    start_heading: float = 0.1
    start_span: float = 0.7
    start_speed_min: float = 0.2
    num_samples: int = 100
    horizon: int = 50
    temperature: float = vehicle.TEMPERATURE
    hidden: tuple[int, ...] = (64, 64)
    checkpoint_every: int = 5
    guard: bool = False
    guard_threshold: float = GUARD_THRESHOLD
    guard_T: int = GUARD_T
    guard_sigma_max: float = GUARD_SIGMA_MAX
    ppo: ppo.PPOConfig = ppo.PPOConfig()

    def __post_init__(self) -> None:
        object.__setattr__(self, "task_options", tuple((str(k), v) for k, v in dict(self.task_options).items()))
        object.__setattr__(self, "imports", tuple(str(m) for m in self.imports))
        for target in self.imports:
            registry.import_plugin(target)
        registry.get_task(self.task)
        if self.task == registry.VEHICLE:
            if self.task_options:
                raise validation.InputError(
                    "the vehicle's options are --track, --train-tracks, --observation (fields of the config), "
                    f"not --task-option; got {[k for k, _ in self.task_options]}."
                )
        else:
            base = registry.VehicleOptions()
            for name in VEHICLE_FIELDS:
                if getattr(self, name) != getattr(base, name):
                    raise validation.InputError(
                        f"{name} is an option of the vehicle task, not of task {self.task!r} "
                        f"(its options: {', '.join(registry.option_names(self.task)) or 'none'})."
                    )
            typed = registry.task_options(self.task, dict(self.task_options))  # text values by the option's type
            if getattr(typed, "sealed_set", None):
                raise validation.InputError(
                    f"{typed.sealed_set} is a sealed set: train on train (and choose on val), "
                    f"never on {typed.sealed_set}."
                )
            object.__setattr__(self, "task_options", tuple((k, getattr(typed, k)) for k, _ in self.task_options))
        validation.check_choice("scheduler", self.scheduler, space_kinds())
        if self.track != RANDOM_TRACKS:
            track_files.resolve_track(self.track)  # one sentence for an unknown name or a malformed file
        validation.check_int_at_least("train_tracks", self.train_tracks, 1)
        validation.check_choice("observation", self.observation, vehicle.OBSERVATIONS)
        validation.check_int_at_least("num_samples", self.num_samples, 1)
        validation.check_positive("temperature", self.temperature)
        validation.check_int_at_least("checkpoint_every", self.checkpoint_every, 1)
        if not self.w_T >= 0:
            raise validation.InputError(f"w_T must be >= 0, got {self.w_T}.")
        self.space()  # range checks of T_min/T_max
        self.training_guard()  # checks the guard's settings
        self.start_distribution()
        PolicyConfig(hidden=tuple(self.hidden), obs_scale=vehicle.PAPER_SCALE)  # checks the widths

    def space(self) -> Space:
        """The action space this run learns over."""
        extra = (
            {
                "sigma_param": self.sigma_param,
                "sigma_init": self.sigma_init,
                "sigma_low": self.sigma_low,
                "sigma_high": self.sigma_high,
            }
            if self.scheduler in SIGMA_SPACES
            else {}
        )
        return make_space(self.scheduler, T_min=self.T_min, T_max=self.T_max, **extra)

    def training_guard(self) -> mpc.Guard | None:
        """The guard every training solve runs with, or None."""
        if not self.guard:
            return None
        return mpc.Guard.lp(self.guard_threshold, self.guard_T, self.guard_sigma_max)

    def start_distribution(self) -> vehicle.StartDistribution:
        """Where training episodes start."""
        return vehicle.StartDistribution(
            lateral=self.start_lateral, heading=self.start_heading, span=self.start_span, speed_min=self.start_speed_min
        )

    def make_task(self):
        """The training task: the vehicle on :attr:`track` (or the bank) starting from :meth:`start_distribution`,
        or the registered :attr:`task` with :attr:`task_options`."""
        if self.task == registry.VEHICLE:
            return registry.make_task(registry.VEHICLE, {name: getattr(self, name) for name in VEHICLE_FIELDS})
        return registry.make_task(self.task, dict(self.task_options))

    def policy_config(self) -> PolicyConfig:
        """The networks' config (the task's observation scale and critic features)."""
        return PolicyConfig.for_task(self.make_task(), hidden=tuple(self.hidden))

    def build(self) -> tuple[SchedulerEnv, SchedulerPolicy]:
        """The training environment and the policy."""
        mpc_config = mpc.MPCConfig(
            horizon=self.horizon,
            sampler=self.space().sampler_config(self.num_samples, self.temperature),
        )
        env = SchedulerEnv(self.make_task(), mpc_config, self.space(), self.w_T, self.training_guard())
        return env, SchedulerPolicy(self.space(), self.policy_config())

    def to_dict(self) -> dict:
        """JSON-ready dict (``task_options`` as a dict)."""
        out = dataclasses.asdict(self)
        out["task_options"] = dict(self.task_options)
        return out

    def task_record(self) -> dict:
        """What a policy records of its task: ``{"task", "task_options", "imports"}``."""
        options = {n: getattr(self, n) for n in VEHICLE_FIELDS} if self.task == registry.VEHICLE else {}
        return {"task": self.task, "task_options": options or dict(self.task_options), "imports": list(self.imports)}

    @classmethod
    def from_dict(cls, payload: dict) -> TrainConfig:
        """Inverse of :meth:`to_dict` (unknown keys are an error)."""
        payload = dict(payload)
        payload.setdefault("sigma_param", "clip")  # configs written before the squash existed clipped
        try:
            ppo_cfg = ppo.PPOConfig(**{"env_solves": "vmap"} | payload.pop("ppo", {}))  # older configs: vmap
            if "hidden" in payload:
                payload["hidden"] = tuple(payload["hidden"])
            payload["task_options"] = tuple(dict(payload.get("task_options", {})).items())
            payload["imports"] = tuple(payload.get("imports", ()))
            return cls(ppo=ppo_cfg, **payload)
        except TypeError as err:
            raise validation.InputError(f"config.json is not a training config of this version ({err}).") from None


def with_total_steps(config: TrainConfig, steps: int) -> TrainConfig:
    """The config with ``iterations`` = enough iterations for ``steps`` environment steps."""
    validation.check_int_at_least("--steps", steps, 1)
    iterations = math.ceil(steps / config.ppo.steps_per_iteration)
    return dataclasses.replace(config, ppo=dataclasses.replace(config.ppo, iterations=iterations))

"""What drives a batch of vehicle episodes: a :class:`FixedScheduler` (a registered method at its ``T`` and
schedule parameters) or a :class:`PolicyScheduler` (a trained scheduler's most likely ``(T, schedule)``), the
defaults of the batched evaluation, and the guard's settings chosen on ``val``."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import jax.numpy as jnp

from alpmbd import methods, mpc, provenance, sampler, validation
from alpmbd.adaptive.policy import SchedulerPolicy
from alpmbd.adaptive.policy_io import load_policy, observation_kind
from alpmbd.adaptive.spaces import SPACE_LABELS
from alpmbd.tasks import vehicle

DEFAULT_T = 17
"""``T`` of a fixed method when none is given."""

DEFAULT_BATCH = 26
"""Episodes per compiled batch (the 50 validation tracks: two batches)."""

GUARD_THRESHOLD = -1.5
"""The guard's planning-reward threshold by default: the vehicle's planning reward is the mean
reward per planned step (about -0.5 on a clear road), and one predicted collision step costs
``w_col / H = 2`` more, so -1.5 fires when the plan predicts a collision. Chosen on ``val``
(``results/evals/val/guard/``, ``docs/adaptive.md``)."""

GUARD_T = 25
"""``T`` of the guard's LP-MBD fallback solve by default (where the fixed schedules stop improving on ``val``)."""

GUARD_SIGMA_MAX = 0.8
"""``sigma_max`` of the guard's LP-MBD fallback solve by default: wider than the best fixed
``sigma_max`` (0.3 on ``val``), so that a fallback can find a way the narrow plan missed.
Chosen on ``val`` (``results/evals/val/guard/``)."""

MIN_LATENCY_CALLS = 20
"""Fewest timed controller calls per ``T`` (after the compile)."""


# -- what drives the episodes -----------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class FixedScheduler:
    """A fixed-schedule method: the same ``(T, schedule)`` at every step.

    Attributes:
      method: the built method (schedule and sampler settings, :func:`alpmbd.methods.make_method`).
      T: noise levels per solve, >= 2.
      params: the method's own parameters by name (for the records), e.g. ``{"sigma_max": 1.8}``.
    """

    method: methods.Method
    T: int
    params: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        validation.check_int_at_least("T", self.T, 2)
        self.method.schedule.validate()

    @property
    def label(self) -> str:
        """Display name, e.g. ``LP-MBD``."""
        return methods.get_spec(self.method.name).label

    def describe(self) -> dict:
        """JSON-able description: kind, method, ``T``, parameters and the schedule's top std."""
        top = float(mpc.top_std(self.method.schedule, jnp.int32(self.T)))
        return {"kind": "fixed", "method": self.method.name, "T": self.T, "params": dict(self.params), "sigma_max": top}


@dataclasses.dataclass(frozen=True)
class PolicyScheduler:
    """A trained scheduler policy choosing its most likely ``(T, schedule)`` at every step.

    Attributes:
      policy: the policy (action space and networks).
      params: its parameters.
      sampler: the sampler settings (``N``, temperature) of every solve.
      observation: the task's observation kind the policy reads (``paper`` or ``preview``).
      meta: the policy file's payload (``policy.json``), for the records.
      path: the policy folder, for the records.
      guard: an optional :class:`~alpmbd.mpc.Guard` (a fixed fallback solve when the plan looks bad).
    """

    policy: SchedulerPolicy
    params: Any
    sampler: sampler.SamplerConfig
    observation: str = "paper"
    meta: dict = dataclasses.field(default_factory=dict)
    path: str = ""
    guard: mpc.Guard | None = None

    @property
    def label(self) -> str:
        """Display name, e.g. ``ALP-MBD``."""
        return SPACE_LABELS[self.policy.space.kind]

    def describe(self) -> dict:
        """JSON-able description: kind, folder, scheduler kind, observation, training seed and iteration."""
        space = self.policy.space
        return {
            "kind": "policy",
            "path": self.path,
            "scheduler": space.kind,
            "T_range": [space.T_min, space.T_max],
            "observation": self.observation,
            "seed": self.meta.get("seed"),
            "iteration": self.meta.get("iteration"),
            "code_revision": self.meta.get("code_revision") or "not recorded",
            "guard": None if self.guard is None else self.guard.describe(),
        }


Scheduler = FixedScheduler | PolicyScheduler


policy_observation = observation_kind


def fixed_scheduler(
    method: str,
    T: int = DEFAULT_T,
    params: dict | None = None,
    num_samples: int = 100,
    temperature: float = vehicle.TEMPERATURE,
) -> FixedScheduler:
    """A registered method with its parameters (defaults where missing) and sampler sizes; checks them all."""
    spec = methods.get_spec(method)
    own = spec.pick_params(params or {})
    built = spec.build(own, num_samples=num_samples, temperature=temperature)
    return FixedScheduler(built, T, own)


def policy_scheduler(
    path: str | Path,
    num_samples: int = 100,
    temperature: float = vehicle.TEMPERATURE,
    observation: str | None = None,
    guard: mpc.Guard | None = None,
) -> PolicyScheduler:
    """Load the policy folder ``path``; ``observation`` (None: the policy's own) must equal the policy's.

    Raises:
      InputError: a missing folder, a bad policy file (also a network whose input count is not
        that of its recorded observation), or ``observation`` differing from the policy's.
    """
    folder = Path(path)
    if not folder.is_dir():
        raise validation.InputError(f"policy folder {folder} does not exist (or is not a folder).")
    policy, params, meta = load_policy(folder, expect_task="vehicle")
    own = policy_observation(meta)
    validation.check_choice(f"observation of the policy in {folder}", own, vehicle.OBSERVATIONS)
    inputs = len(vehicle.make_task("s", observation=own).observation_scale)
    if len(policy.config.obs_scale) != inputs:
        raise validation.InputError(
            f"the policy in {folder} has a network for {len(policy.config.obs_scale)} inputs, but its recorded "
            f"observation {own!r} has {inputs}; the policy file is inconsistent."
        )
    if observation is not None and observation != own:
        raise validation.InputError(
            f"--observation {observation} differs from the observation {own!r} the policy in {folder} was "
            f"trained on; use --observation {own} or leave it out."
        )
    config = policy.space.sampler_config(num_samples, temperature)
    return PolicyScheduler(policy, params, config, own, meta, provenance.portable_path(folder), guard)

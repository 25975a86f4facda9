"""Action spaces of the adaptive schedulers: from a sampled action to ``(T, schedule)``.

* :class:`ALPSpace` -- ALP-MBD: ``T in {T_min..T_max}`` and ``sigma_max`` (``D = 1``), the
  Gaussian sample clipped to ``[sigma_low, sigma_high]`` (positive) before use.
* :class:`AVPSpace` -- AVP-MBD: ``T`` and ``(log beta0, log beta1)`` (``D = 2``), each log
  beta clipped to ``[log beta_low, log beta_high]`` before use.

Clipping is never silent: :meth:`to_schedule` also returns how many components of the
action were outside the allowed range, so that callers can count and report them. The
log-probability used for learning is always that of the sampled (unclipped) action.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import jax
import jax.numpy as jnp

from alpmbd import validation
from alpmbd.adaptive.distributions import ScheduleAction
from alpmbd.schedules import LPSchedule, VPSchedule

Array = jax.Array


def _clip_counted(z: Array, low: float, high: float) -> tuple[Array, Array]:
    outside = jnp.sum((z < low) | (z > high) | ~jnp.isfinite(z), axis=-1).astype(jnp.int32)
    clipped = jnp.clip(jnp.nan_to_num(z, nan=low), low, high)
    return clipped, outside


@dataclasses.dataclass(frozen=True)
class ALPSpace:
    """ALP-MBD's action space.

    Attributes:
      T_min: smallest number of noise levels, >= 2.
      T_max: largest number of noise levels, >= T_min.
      sigma_low: smallest ``sigma_max`` applied, > 0.
      sigma_high: largest ``sigma_max`` applied, > sigma_low.
      sigma_init: initial Gaussian mean of ``sigma_max`` (the fixed-schedule default).
      sigma_init_std: initial Gaussian std of ``sigma_max``.
    """

    T_min: int = 2
    T_max: int = 30
    sigma_low: float = 0.05
    sigma_high: float = 3.0
    sigma_init: float = 1.8
    sigma_init_std: float = 0.5

    kind: ClassVar[str] = "alp"
    continuous_dim: ClassVar[int] = 1

    def __post_init__(self) -> None:
        validation.check_int_at_least("T_min", self.T_min, 2)
        validation.check_int_at_least("T_max", self.T_max, self.T_min)
        validation.check_positive("sigma_low", self.sigma_low)
        if not self.sigma_high > self.sigma_low:
            raise validation.InputError(
                f"sigma_high must be greater than sigma_low={self.sigma_low}, got {self.sigma_high}."
            )
        validation.check_positive("sigma_init_std", self.sigma_init_std)

    @property
    def num_T(self) -> int:
        """``K``, the number of values ``T`` can take."""
        return self.T_max - self.T_min + 1

    def init_mean(self) -> tuple[float, ...]:
        """Initial Gaussian mean over ``z`` (length ``D``)."""
        return (self.sigma_init,)

    def init_log_std(self) -> tuple[float, ...]:
        """Initial Gaussian log-std over ``z`` (length ``D``)."""
        return (math.log(self.sigma_init_std),)

    def T_of(self, t_index: Array) -> Array:
        """``T = T_min + t_index`` (int32), the index clipped into range."""
        return self.T_min + jnp.clip(t_index, 0, self.num_T - 1).astype(jnp.int32)

    def to_schedule(self, action: ScheduleAction) -> tuple[Array, LPSchedule, Array]:
        """``(T, LPSchedule(sigma_max), num_clipped)`` for an unbatched action."""
        z, outside = _clip_counted(action.z, self.sigma_low, self.sigma_high)
        return self.T_of(action.t_index), LPSchedule(sigma_max=z[..., 0]), outside

    def describe(self, action: ScheduleAction) -> dict[str, Array]:
        """The applied parameters by name (for logs): ``T`` and ``sigma_max``."""
        T, schedule, _ = self.to_schedule(action)
        return {"T": T, "sigma_max": schedule.sigma_max}


@dataclasses.dataclass(frozen=True)
class AVPSpace:
    """AVP-MBD's action space: ``T`` and the VP betas, learned in log space.

    Attributes:
      T_min: smallest number of noise levels, >= 2.
      T_max: largest number of noise levels, >= T_min.
      beta_low: smallest beta applied, in (0, 1).
      beta_high: largest beta applied, in (beta_low, 1).
      beta0_init: initial Gaussian mean of beta0 (its log is the mean).
      beta1_init: initial Gaussian mean of beta1.
      log_beta_init_std: initial Gaussian std of each log beta.
    """

    T_min: int = 2
    T_max: int = 30
    beta_low: float = 1e-6
    beta_high: float = 0.9
    beta0_init: float = 1e-4
    beta1_init: float = 1e-2
    log_beta_init_std: float = 0.5

    kind: ClassVar[str] = "avp"
    continuous_dim: ClassVar[int] = 2

    def __post_init__(self) -> None:
        validation.check_int_at_least("T_min", self.T_min, 2)
        validation.check_int_at_least("T_max", self.T_max, self.T_min)
        validation.check_open_interval("beta_low", self.beta_low, 0.0, 1.0)
        validation.check_open_interval("beta_high", self.beta_high, self.beta_low, 1.0)
        validation.check_open_interval("beta0_init", self.beta0_init, 0.0, 1.0)
        validation.check_open_interval("beta1_init", self.beta1_init, 0.0, 1.0)
        validation.check_positive("log_beta_init_std", self.log_beta_init_std)

    @property
    def num_T(self) -> int:
        """``K``, the number of values ``T`` can take."""
        return self.T_max - self.T_min + 1

    def init_mean(self) -> tuple[float, ...]:
        """Initial Gaussian mean over ``z = (log beta0, log beta1)``."""
        return (math.log(self.beta0_init), math.log(self.beta1_init))

    def init_log_std(self) -> tuple[float, ...]:
        """Initial Gaussian log-std over ``z``."""
        return (math.log(self.log_beta_init_std),) * 2

    def T_of(self, t_index: Array) -> Array:
        """``T = T_min + t_index`` (int32), the index clipped into range."""
        return self.T_min + jnp.clip(t_index, 0, self.num_T - 1).astype(jnp.int32)

    def to_schedule(self, action: ScheduleAction) -> tuple[Array, VPSchedule, Array]:
        """``(T, VPSchedule(beta0, beta1), num_clipped)`` for an unbatched action."""
        z, outside = _clip_counted(action.z, math.log(self.beta_low), math.log(self.beta_high))
        beta = jnp.exp(z)
        return self.T_of(action.t_index), VPSchedule(beta0=beta[..., 0], beta1=beta[..., 1]), outside

    def describe(self, action: ScheduleAction) -> dict[str, Array]:
        """The applied parameters by name (for logs): ``T``, ``beta0`` and ``beta1``."""
        T, schedule, _ = self.to_schedule(action)
        return {"T": T, "beta0": schedule.beta0, "beta1": schedule.beta1}


Space = ALPSpace | AVPSpace

SPACES: dict[str, type] = {}
"""The registry of scheduler action spaces: ``kind -> class`` (``alp``, ``avp``); every
config, CLI choice and policy file reads it. Add a space with :func:`register_space`."""

SPACE_LABELS: dict[str, str] = {}
"""Display name of each registered space (``ALP-MBD``, ``AVP-MBD``)."""


def register_space(cls: type, label: str) -> type:
    """Add the action-space class ``cls`` (with a ``kind`` class attribute) to :data:`SPACES`."""
    SPACES[cls.kind] = cls
    SPACE_LABELS[cls.kind] = label
    return cls


def space_kinds() -> tuple[str, ...]:
    """Registered space kinds, in registration order."""
    return tuple(SPACES)


def make_space(kind: str, **params) -> Space:
    """The space ``kind`` with its parameters; one sentence listing the kinds if unknown."""
    validation.check_choice("scheduler", kind, space_kinds())
    return SPACES[kind](**params)


register_space(ALPSpace, "ALP-MBD")
register_space(AVPSpace, "AVP-MBD")


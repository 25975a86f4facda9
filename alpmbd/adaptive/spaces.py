"""Action spaces of the adaptive schedulers: from a sampled action to ``(T, schedule)``.

* :class:`ALPSpace` -- ALP-MBD: ``T in {T_min..T_max}`` and ``sigma_max`` (``D = 1``).
  With ``sigma_param="squash"`` (the default) the Gaussian lives on an unbounded ``z`` and
  ``sigma_max = squash.forward(z, sigma_low, sigma_high)``, a log-space tanh bijection onto
  ``[sigma_low, sigma_high]`` (:mod:`alpmbd.adaptive.squash`): every finite ``z`` is
  applied as it is, nothing is clipped and no probability mass piles up at the ends. With
  ``sigma_param="clip"`` (every policy file written before the squash existed, such as
  ``alpmbd/policies/alp-s``) ``z`` is ``sigma_max`` itself, clipped to the range.
* :class:`AVPSpace` -- AVP-MBD: ``T`` and ``(log beta0, log beta1)`` (``D = 2``), each log
  beta clipped to ``[log beta_low, log beta_high]`` before use.
* :class:`ACEMSpace` -- adaptive CEM (not in the paper): ``T`` and CEM's initial proposal std
  ``sigma`` (``D = 1``, squashed onto its range as ALP's ``sigma_max``), solved with CEM's elite
  weighting and std update (:meth:`ACEMSpace.sampler_config`). The same scheduler over another
  sampler: it asks whether choosing the compute per step pays for CEM as it is meant to for LP-MBD.

Clipping is never silent: :meth:`to_schedule` also returns how many components of the
action were outside the allowed range (for the squash: only non-finite ``z``), so that
callers can count and report them.

Learning works in ``z``: PPO's ratio uses :func:`~alpmbd.adaptive.distributions.log_prob`
of the sampled ``z``. For the squash the density of the applied ``sigma`` is
``log p(sigma) = log N(z; mu, s) - log |d sigma / d z|`` (:meth:`ALPSpace.log_prob_applied`),
and the Jacobian term depends on ``z`` only, not on the policy's parameters, so it cancels
in ``p_new(sigma) / p_old(sigma) = N_new(z) / N_old(z)``: the ratio, and so the whole
clipped surrogate, is the same in either variable. The entropy is not: ``H(sigma) = H(z) +
E[log |d sigma / d z|]`` depends on the parameters, and :meth:`ALPSpace.entropy` (the one
PPO's bonus uses) is that of the applied ``sigma``, so the bonus rewards spread in
``sigma_max``, not in the unbounded ``z``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import jax
import jax.numpy as jnp

from alpmbd import validation
from alpmbd.adaptive import distributions as dist_lib
from alpmbd.adaptive import squash
from alpmbd.adaptive.distributions import ScheduleAction, ScheduleDist
from alpmbd.sampler import SamplerConfig
from alpmbd.schedules import ConstantSchedule, LPSchedule, VPSchedule

Array = jax.Array


def _clip_counted(z: Array, low: float, high: float) -> tuple[Array, Array]:
    outside = jnp.sum((z < low) | (z > high) | ~jnp.isfinite(z), axis=-1).astype(jnp.int32)
    clipped = jnp.clip(jnp.nan_to_num(z, nan=low), low, high)
    return clipped, outside


SIGMA_PARAMS: tuple[str, ...] = ("squash", "clip")
"""How :class:`ALPSpace` maps ``z`` to ``sigma_max``: the bijection, or the legacy clip."""


@dataclasses.dataclass(frozen=True)
class ALPSpace:
    """ALP-MBD's action space.

    Attributes:
      T_min: smallest number of noise levels, >= 2.
      T_max: largest number of noise levels, >= T_min.
      sigma_low: smallest ``sigma_max`` applied, > 0.
      sigma_high: largest ``sigma_max`` applied, > sigma_low.
      sigma_init: initial ``sigma_max`` of the Gaussian's mean (the fixed-schedule
        default); with ``"squash"`` it must lie strictly inside ``(sigma_low, sigma_high)``
        and the initial mean of ``z`` is ``squash.inverse(sigma_init)``.
      sigma_init_std: initial std of the Gaussian over ``z``: with ``"squash"`` a std in
        ``z`` (the default 0.5 in ``z`` puts one std of ``sigma_max`` at about ``0.96 .. 2.45``
        around 1.8), with ``"clip"`` a std of ``sigma_max`` itself.
      sigma_param: ``"squash"`` (default: ``sigma_max = squash.forward(z)``, never clipped)
        or ``"clip"`` (``sigma_max = clip(z)``, the behaviour of policies saved before the
        squash, e.g. ``alpmbd/policies/alp-s``).
    """

    T_min: int = 2
    T_max: int = 30
    sigma_low: float = 0.05
    sigma_high: float = 3.0
    sigma_init: float = 1.8
    sigma_init_std: float = 0.5
    sigma_param: str = "squash"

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
        validation.check_choice("sigma_param", self.sigma_param, SIGMA_PARAMS)
        if self.sigma_param == "squash" and not self.sigma_low < self.sigma_init < self.sigma_high:
            raise validation.InputError(
                f"sigma_init must lie strictly inside (sigma_low, sigma_high) = ({self.sigma_low:g}, "
                f"{self.sigma_high:g}) with sigma_param='squash', got {self.sigma_init:g}."
            )

    @property
    def num_T(self) -> int:
        """``K``, the number of values ``T`` can take."""
        return self.T_max - self.T_min + 1

    def init_mean(self) -> tuple[float, ...]:
        """Initial Gaussian mean over ``z`` (length ``D``): ``squash.inverse(sigma_init)`` or ``sigma_init``."""
        if self.sigma_param == "squash":
            # squash.inverse in float64 Python arithmetic: this runs while the policy is traced
            # under jit, where jnp would stage the constant out instead of computing it
            lo, hi = math.log(self.sigma_low), math.log(self.sigma_high)
            return (math.atanh(2.0 * (math.log(self.sigma_init) - lo) / (hi - lo) - 1.0),)
        return (self.sigma_init,)

    def init_log_std(self) -> tuple[float, ...]:
        """Initial Gaussian log-std over ``z`` (length ``D``): ``log(sigma_init_std)``."""
        return (math.log(self.sigma_init_std),)

    def T_of(self, t_index: Array) -> Array:
        """``T = T_min + t_index`` (int32), the index clipped into range."""
        return self.T_min + jnp.clip(t_index, 0, self.num_T - 1).astype(jnp.int32)

    def sigma_of(self, z: Array) -> tuple[Array, Array]:
        """``(sigma_max (...), num_clipped (...) int32)`` applied for ``z`` ``(..., 1)``.

        Squash: ``squash.forward(z)``, in ``[sigma_low, sigma_high]`` for every ``z``; only a
        non-finite ``z`` counts as clipped (NaN is applied as ``sigma_low``, ``+-inf`` as the
        end it points to). Clip: ``z`` clipped to the range, every ``z`` outside counted.
        """
        if self.sigma_param == "clip":
            clipped, outside = _clip_counted(z, self.sigma_low, self.sigma_high)
            return clipped[..., 0], outside
        outside = jnp.sum(~jnp.isfinite(z), axis=-1).astype(jnp.int32)
        sigma = jnp.where(jnp.isnan(z), self.sigma_low, squash.forward(z, self.sigma_low, self.sigma_high))
        return sigma[..., 0], outside

    def sampler_config(self, num_samples: int, temperature: float) -> SamplerConfig:
        """The sampler this space's schedules run with: MBD's softmax weighting at ``temperature``."""
        return SamplerConfig(num_samples=num_samples, temperature=temperature)

    def to_schedule(self, action: ScheduleAction) -> tuple[Array, LPSchedule, Array]:
        """``(T, LPSchedule(sigma_max), num_clipped)`` for an unbatched action."""
        sigma, outside = self.sigma_of(action.z)
        return self.T_of(action.t_index), LPSchedule(sigma_max=sigma), outside

    def describe(self, action: ScheduleAction) -> dict[str, Array]:
        """The applied parameters by name (for logs): ``T`` and ``sigma_max``."""
        T, schedule, _ = self.to_schedule(action)
        return {"T": T, "sigma_max": schedule.sigma_max}

    def entropy(self, dist: ScheduleDist) -> Array:
        """Joint entropy in nats of ``T`` and the applied ``sigma_max``. ``(...)``.

        Squash: categorical entropy + ``squash.entropy`` of ``sigma_max`` (summed over
        ``D``), the entropy PPO's bonus uses. Clip: that of ``(T, z)``,
        :func:`~alpmbd.adaptive.distributions.entropy`, as before.
        """
        if self.sigma_param == "clip":
            return dist_lib.entropy(dist)
        continuous = squash.entropy(dist.mean, dist.log_std, self.sigma_low, self.sigma_high)
        return dist_lib.categorical_entropy(dist.logits) + jnp.sum(continuous, axis=-1)

    def log_prob_applied(self, dist: ScheduleDist, action: ScheduleAction) -> Array:
        """Joint log-density of ``T`` and the applied ``sigma_max = forward(z)``. ``(...)``.

        Squash: ``log p(t_index) + log N(z) - log |d sigma / d z|``, which is
        ``squash.log_prob(forward(z))`` evaluated at ``z`` directly (no round trip through
        ``inverse``, so it stays finite where ``forward`` saturates in float32); a density
        over ``sigma_max`` in ``1 / (units of sigma_max)``. Clip: the density of ``(T, z)``,
        :func:`~alpmbd.adaptive.distributions.log_prob` (the clipped ends carry point mass
        that no density describes). For reporting and tests; PPO's ratio uses the density
        of ``z`` (the Jacobian cancels in it, see the module docstring).
        """
        if self.sigma_param == "clip":
            return dist_lib.log_prob(dist, action)
        log_jac = squash.log_abs_det_jacobian(action.z, self.sigma_low, self.sigma_high)
        return dist_lib.log_prob(dist, action) - jnp.sum(log_jac, axis=-1)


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

    def sampler_config(self, num_samples: int, temperature: float) -> SamplerConfig:
        """The sampler this space's schedules run with: MBD's softmax weighting at ``temperature``."""
        return SamplerConfig(num_samples=num_samples, temperature=temperature)

    def to_schedule(self, action: ScheduleAction) -> tuple[Array, VPSchedule, Array]:
        """``(T, VPSchedule(beta0, beta1), num_clipped)`` for an unbatched action."""
        z, outside = _clip_counted(action.z, math.log(self.beta_low), math.log(self.beta_high))
        beta = jnp.exp(z)
        return self.T_of(action.t_index), VPSchedule(beta0=beta[..., 0], beta1=beta[..., 1]), outside

    def describe(self, action: ScheduleAction) -> dict[str, Array]:
        """The applied parameters by name (for logs): ``T``, ``beta0`` and ``beta1``."""
        T, schedule, _ = self.to_schedule(action)
        return {"T": T, "beta0": schedule.beta0, "beta1": schedule.beta1}

    def entropy(self, dist: ScheduleDist) -> Array:
        """Joint entropy of ``(T, z)`` in nats, :func:`~alpmbd.adaptive.distributions.entropy`. ``(...)``."""
        return dist_lib.entropy(dist)

    def log_prob_applied(self, dist: ScheduleDist, action: ScheduleAction) -> Array:
        """Joint log-density of ``(T, z)``, :func:`~alpmbd.adaptive.distributions.log_prob`. ``(...)``."""
        return dist_lib.log_prob(dist, action)


@dataclasses.dataclass(frozen=True)
class ACEMSpace(ALPSpace):
    """Adaptive CEM's action space: ``T`` and CEM's initial proposal std ``sigma``.

    The continuous part is ALP's (the same squash onto ``[sigma_low, sigma_high]``, the same
    densities and entropy; see :class:`ALPSpace`), applied as a constant std
    (:class:`~alpmbd.schedules.ConstantSchedule`) that CEM's elites then update level by level,
    as ``alpmbd evaluate --method cem --sigma S`` does with a fixed ``sigma``.

    Attributes:
      T_min, T_max, sigma_low, sigma_high, sigma_init_std, sigma_param: as for :class:`ALPSpace`.
      sigma_init: initial ``sigma`` of the Gaussian's mean (default 0.3, fixed CEM's std).
      elite_fraction: the share of the ``N`` samples CEM averages, in ``(0, 1]`` (default 0.1, fixed CEM's).
    """

    sigma_init: float = 0.3
    elite_fraction: float = 0.1

    kind: ClassVar[str] = "acem"

    def __post_init__(self) -> None:
        super().__post_init__()
        validation.check_half_open_interval("elite_fraction", self.elite_fraction, 0.0, 1.0)

    def sampler_config(self, num_samples: int, temperature: float) -> SamplerConfig:
        """CEM's sampler: the mean of the top ``elite_fraction`` samples and the std from them (``temperature``
        is recorded but unused by elite weighting)."""
        return SamplerConfig(
            num_samples=num_samples,
            temperature=temperature,
            weighting="elite",
            adapt_std=True,
            elite_fraction=self.elite_fraction,
        )

    def to_schedule(self, action: ScheduleAction) -> tuple[Array, ConstantSchedule, Array]:
        """``(T, ConstantSchedule(sigma), num_clipped)`` for an unbatched action."""
        sigma, outside = self.sigma_of(action.z)
        return self.T_of(action.t_index), ConstantSchedule(sigma=sigma), outside

    def describe(self, action: ScheduleAction) -> dict[str, Array]:
        """The applied parameters by name (for logs): ``T`` and ``sigma``."""
        T, schedule, _ = self.to_schedule(action)
        return {"T": T, "sigma": schedule.sigma}


Space = ALPSpace | AVPSpace | ACEMSpace

SPACES: dict[str, type] = {}
"""The registry of scheduler action spaces: ``kind -> class`` (``alp``, ``avp``, ``acem``); every
config, CLI choice and policy file reads it. Add a space with :func:`register_space`."""

SPACE_LABELS: dict[str, str] = {}
"""Display name of each registered space (``ALP-MBD``, ``AVP-MBD``, ``ACEM``)."""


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
register_space(ACEMSpace, "ACEM")

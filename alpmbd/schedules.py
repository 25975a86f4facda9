"""Noise schedules of the MBD sampler family: VP, LP and constant.

A schedule maps a noise *level* ``i`` in ``0 .. T-1`` to the standard deviation
``sigma_i`` of the Gaussian proposal around the current mean. ``T`` counts the levels,
clean level 0 included, so a solve runs ``T - 1`` sampling iterations at levels
``T-1, ..., 1``.

Schedules are small frozen dataclasses registered as pytrees: their parameters are
leaves (traced under ``jit``, so changing them never recompiles) and ``T`` is passed
separately as a traced integer. Each schedule offers two views of the same numbers:

* ``stds(T)`` -- all levels at once, for a concrete Python ``int`` ``T`` (CLI, plots);
* ``start(T)`` / ``step(state, i, T)`` -- one level at a time inside the sampler loop,
  at O(1) cost per level, so a solve's cost follows the ``T`` actually used.

Conventions (the paper's numbers are tests):

* VP ``(beta0, beta1, T)``: ``beta = linspace(beta0, beta1, T)``, ``alphabar = cumprod(1 - beta)``,
  ``sigma_i = sqrt((1 - alphabar_i) / alphabar_i)`` (the paper's Eq. 7; ``std="reference"``: the MBD
  reference code's ``sqrt(1 - alphabar_i)``).
* LP ``(sigma_max, T)``: ``t_max = sigma_max / (1 + sigma_max)``, ``t_i = t_max * i / (T - 1)``,
  ``sigma_i = t_i / (1 - t_i)``; hence ``sigma_{T-1} = sigma_max`` for every ``T``.
* Constant ``sigma``: the same std at every level (MPPI and CEM baselines).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import validation

Array = jax.Array
ArrayLike = jax.Array | np.ndarray | float | int

DEFAULT_BETA0 = 1e-4
DEFAULT_BETA1 = 1e-2
DEFAULT_SIGMA_MAX = 1.8

LP_SIGMA_MAX_LIMIT = 2.0**24
"""LP's ``sigma_max`` must be below this (16777216): from ``2**24`` on, float32 (the
sampler's precision) rounds ``sigma_max / (1 + sigma_max)`` to 1 and the top std to inf."""

VP_NEG_LOG_ALPHABAR_LIMIT = float(np.log(np.finfo(np.float32).max))
"""VP's ``-log(alphabar_{T-1})`` must be at most this (about 88.72): beyond it the top std
``sqrt(expm1(-log alphabar))``, which the sampler computes in float32, overflows."""


def _pytree(cls, static: tuple[str, ...] = ()):
    fields = [f.name for f in dataclasses.fields(cls) if f.name not in static]
    return jax.tree_util.register_dataclass(cls, data_fields=fields, meta_fields=list(static))


VP_STDS = ("paper", "reference")
"""The two VP proposal stds (:attr:`VPSchedule.std`): the paper's Eq. 7 and the MBD reference code's."""


@functools.partial(_pytree, static=("std",))
@dataclasses.dataclass(frozen=True)
class VPSchedule:
    """Variance-preserving schedule of MBD: linear ``beta`` from ``beta0`` to ``beta1``.

    Attributes:
      beta0: first beta, in (0, 1). Scalar (traced under jit).
      beta1: last beta, in (0, 1). Scalar (traced under jit).
      std: the proposal std at level ``i`` (static: another value compiles once more):
        ``"paper"``, the paper's Eq. 7, ``sqrt((1 - alphabar_i) / alphabar_i)``; or ``"reference"``,
        what the MBD reference code samples with, ``sqrt(1 - alphabar_i)`` (0.63 against 0.81 at the
        top level of ``T = 100`` with the default betas).
    """

    beta0: ArrayLike = DEFAULT_BETA0
    beta1: ArrayLike = DEFAULT_BETA1
    std: str = "paper"

    name = "vp"

    def validate(self) -> None:
        """Raise :class:`~alpmbd.validation.InputError` for betas outside (0, 1) or an unknown ``std``."""
        validation.check_open_interval("beta0", self.beta0, 0.0, 1.0)
        validation.check_open_interval("beta1", self.beta1, 0.0, 1.0)
        validation.check_choice("vp std", self.std, VP_STDS)

    def _beta(self, k: ArrayLike, T: ArrayLike) -> Array:
        k = jnp.asarray(k, jnp.float32)
        frac = k / (jnp.asarray(T, jnp.float32) - 1.0)
        return self.beta0 + (self.beta1 - self.beta0) * frac

    def stds(self, T: int) -> np.ndarray:
        """Proposal std at levels ``0 .. T-1`` (shape ``(T,)``) for a concrete ``T >= 2``."""
        validation.check_int_at_least("T", T, 2)
        self.validate()
        beta = np.linspace(float(self.beta0), float(self.beta1), int(T))
        log_abar = np.cumsum(np.log1p(-beta))
        return np.sqrt(-np.expm1(log_abar)) if self.std == "reference" else np.sqrt(np.expm1(-log_abar))

    def start(self, T: ArrayLike) -> Array:
        """Loop state at the top level ``T-1``: ``log(alphabar_{T-1})``, a scalar."""
        T = jnp.asarray(T, jnp.int32)
        return jax.lax.fori_loop(0, T, lambda k, acc: acc + jnp.log1p(-self._beta(k, T)), jnp.float32(0.0))

    def step(self, state: Array, level: ArrayLike, T: ArrayLike) -> tuple[Array, Array]:
        """Std at ``level`` and the state for ``level - 1`` (levels are visited downwards)."""
        sigma = jnp.sqrt(-jnp.expm1(state)) if self.std == "reference" else jnp.sqrt(jnp.expm1(-state))
        return sigma, state - jnp.log1p(-self._beta(level, T))


@_pytree
@dataclasses.dataclass(frozen=True)
class LPSchedule:
    """Linear-probability-path schedule of LP-MBD, truncated at ``sigma_max``.

    Attributes:
      sigma_max: std of the proposal at the top level ``T-1``, > 0 (normalized control
        units). Scalar (traced under jit).
    """

    sigma_max: ArrayLike = DEFAULT_SIGMA_MAX

    name = "lp"

    def validate(self) -> None:
        """Raise :class:`~alpmbd.validation.InputError` for ``sigma_max <= 0`` or ``>= 2**24``.

        From ``2**24`` (:data:`LP_SIGMA_MAX_LIMIT`) on, the schedule overflows float32.
        """
        validation.check_positive("sigma_max", self.sigma_max)
        if validation.is_concrete(self.sigma_max):
            arr = np.asarray(self.sigma_max, np.float32)  # the sampler's precision
            if not np.all(arr < LP_SIGMA_MAX_LIMIT):
                shown = f"{float(np.max(np.asarray(self.sigma_max, float))):.10g}"
                raise validation.InputError(
                    f"sigma_max must be finite, > 0 and below {LP_SIGMA_MAX_LIMIT:g} (2**24: the LP schedule "
                    f"overflows float32 from there on), got {shown}."
                )

    def level_std(self, level: ArrayLike, T: ArrayLike) -> Array:
        """``sigma_i = t_i / (1 - t_i)`` with ``t_i = t_max * i / (T - 1)``; works on arrays."""
        t_max = self.sigma_max / (1.0 + self.sigma_max)
        t = t_max * jnp.asarray(level, jnp.float32) / (jnp.asarray(T, jnp.float32) - 1.0)
        return t / (1.0 - t)

    def stds(self, T: int) -> np.ndarray:
        """Proposal std at levels ``0 .. T-1`` (shape ``(T,)``) for a concrete ``T >= 2``."""
        validation.check_int_at_least("T", T, 2)
        self.validate()
        sigma_max = float(self.sigma_max)
        t = sigma_max / (1.0 + sigma_max) * np.arange(int(T)) / (int(T) - 1)
        return t / (1.0 - t)

    def start(self, T: ArrayLike) -> Array:
        """LP needs no loop state (closed form per level)."""
        return jnp.float32(0.0)

    def step(self, state: Array, level: ArrayLike, T: ArrayLike) -> tuple[Array, Array]:
        """Std at ``level``; the state is unused."""
        return self.level_std(level, T), state


@_pytree
@dataclasses.dataclass(frozen=True)
class ConstantSchedule:
    """The same proposal std ``sigma`` at every level (MPPI, CEM's initial std).

    Attributes:
      sigma: std, > 0 (normalized control units). Scalar (traced under jit).
    """

    sigma: ArrayLike = 0.3

    name = "constant"

    def validate(self) -> None:
        """Raise :class:`~alpmbd.validation.InputError` for ``sigma <= 0``."""
        validation.check_positive("sigma", self.sigma)

    def stds(self, T: int) -> np.ndarray:
        """``sigma`` at levels ``1 .. T-1`` and 0 at the clean level 0 (shape ``(T,)``)."""
        validation.check_int_at_least("T", T, 2)
        self.validate()
        out = np.full(int(T), float(self.sigma))
        out[0] = 0.0
        return out

    def start(self, T: ArrayLike) -> Array:
        """No loop state."""
        return jnp.float32(0.0)

    def step(self, state: Array, level: ArrayLike, T: ArrayLike) -> tuple[Array, Array]:
        """``sigma`` at every sampled level."""
        return jnp.asarray(self.sigma, jnp.float32), state


Schedule = VPSchedule | LPSchedule | ConstantSchedule


def _vp_neg_log_alphabar(beta0: float, beta1: float, T: int) -> float:
    """``-log(alphabar_{T-1}) = -sum_k log(1 - beta_k)`` over the ``T`` linear betas (float64).

    Summed exactly up to ``2**20`` levels; beyond, by the trapezoid rule's closed form
    (``F(b) = (1 - b) log(1 - b) + b`` integrates ``-log(1 - b)``), whose error there is
    far below what the overflow check needs, so no huge array is ever made.
    """
    if T <= 2**20:
        return float(-np.sum(np.log1p(-np.linspace(beta0, beta1, T))))
    ends = -(np.log1p(-beta0) + np.log1p(-beta1)) / 2.0
    if beta0 == beta1:
        return float(-T * np.log1p(-beta0))

    def antiderivative(b: float) -> float:
        return float((1.0 - b) * np.log1p(-b) + b)

    return float((T - 1) * (antiderivative(beta1) - antiderivative(beta0)) / (beta1 - beta0) + ends)


def check_float32(schedule: Schedule, T: Any) -> None:
    """Raise :class:`~alpmbd.validation.InputError` when ``schedule``'s std overflows float32 at some level of ``T``.

    Only the VP schedule's top std depends on ``T``: the paper's ``sqrt(expm1(-log alphabar_{T-1}))``
    is finite in float32 while ``-log(alphabar_{T-1}) <= 88.72``
    (:data:`VP_NEG_LOG_ALPHABAR_LIMIT`); the reference form ``sqrt(1 - alphabar)`` is below 1 always.
    LP's top std is ``sigma_max`` (bounded by
    :meth:`LPSchedule.validate`), the constant one is ``sigma``. Skipped for traced values.
    Checks the parameters (``validate``) and ``T >= 2`` first.
    """
    validation.check_int_at_least("T", T, 2)
    schedule.validate()
    if not isinstance(schedule, VPSchedule) or schedule.std == "reference":
        return
    if not all(validation.is_concrete(v) for v in (schedule.beta0, schedule.beta1, T)):
        return
    beta0, beta1 = np.asarray(schedule.beta0, float), np.asarray(schedule.beta1, float)
    if beta0.size != 1 or beta1.size != 1:
        return
    b0, b1, n = beta0.item(), beta1.item(), int(np.asarray(T).item())
    x = _vp_neg_log_alphabar(b0, b1, n)
    if not x <= VP_NEG_LOG_ALPHABAR_LIMIT:
        raise validation.InputError(
            f"the VP schedule with beta0={b0:g}, beta1={b1:g} and T={n} overflows float32 at its top level: "
            f"-log(alphabar_(T-1)) = {x:.4g} must be at most {VP_NEG_LOG_ALPHABAR_LIMIT:.4g} "
            f"(use a smaller T or smaller betas)."
        )


def make_schedule(kind: str, **params: Any) -> Schedule:
    """Build a schedule by name: ``"vp"`` (beta0, beta1), ``"lp"`` (sigma_max), ``"constant"`` (sigma)."""
    classes = {"vp": VPSchedule, "lp": LPSchedule, "constant": ConstantSchedule}
    validation.check_choice("schedule", kind, tuple(classes))
    schedule = classes[kind](**params)
    schedule.validate()
    return schedule

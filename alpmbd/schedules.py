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
  ``sigma_i = sqrt((1 - alphabar_i) / alphabar_i)``.
* LP ``(sigma_max, T)``: ``t_max = sigma_max / (1 + sigma_max)``, ``t_i = t_max * i / (T - 1)``,
  ``sigma_i = t_i / (1 - t_i)``; hence ``sigma_{T-1} = sigma_max`` for every ``T``.
* Constant ``sigma``: the same std at every level (MPPI and CEM baselines).
"""

from __future__ import annotations

import dataclasses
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


def _pytree(cls):
    fields = [f.name for f in dataclasses.fields(cls)]
    return jax.tree_util.register_dataclass(cls, data_fields=fields, meta_fields=[])


@_pytree
@dataclasses.dataclass(frozen=True)
class VPSchedule:
    """Variance-preserving schedule of MBD: linear ``beta`` from ``beta0`` to ``beta1``.

    Attributes:
      beta0: first beta, in (0, 1). Scalar (traced under jit).
      beta1: last beta, in (0, 1). Scalar (traced under jit).
    """

    beta0: ArrayLike = DEFAULT_BETA0
    beta1: ArrayLike = DEFAULT_BETA1

    name = "vp"

    def validate(self) -> None:
        """Raise :class:`~alpmbd.validation.InputError` for betas outside (0, 1)."""
        validation.check_open_interval("beta0", self.beta0, 0.0, 1.0)
        validation.check_open_interval("beta1", self.beta1, 0.0, 1.0)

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
        return np.sqrt(np.expm1(-log_abar))

    def start(self, T: ArrayLike) -> Array:
        """Loop state at the top level ``T-1``: ``log(alphabar_{T-1})``, a scalar."""
        T = jnp.asarray(T, jnp.int32)
        return jax.lax.fori_loop(0, T, lambda k, acc: acc + jnp.log1p(-self._beta(k, T)), jnp.float32(0.0))

    def step(self, state: Array, level: ArrayLike, T: ArrayLike) -> tuple[Array, Array]:
        """Std at ``level`` and the state for ``level - 1`` (levels are visited downwards)."""
        sigma = jnp.sqrt(jnp.expm1(-state))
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
        """Raise :class:`~alpmbd.validation.InputError` for ``sigma_max <= 0``."""
        validation.check_positive("sigma_max", self.sigma_max)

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


def make_schedule(kind: str, **params: Any) -> Schedule:
    """Build a schedule by name: ``"vp"`` (beta0, beta1), ``"lp"`` (sigma_max), ``"constant"`` (sigma)."""
    classes = {"vp": VPSchedule, "lp": LPSchedule, "constant": ConstantSchedule}
    validation.check_choice("schedule", kind, tuple(classes))
    schedule = classes[kind](**params)
    schedule.validate()
    return schedule

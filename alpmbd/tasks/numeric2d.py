"""The paper's 2-D numerical study (Fig. 2-D): a constrained 2-D Gaussian mixture.

A 2-D Gaussian mixture to minimize over ``x = (x0, x1)`` in the box ``[-1, 1]^2``,
subject to the linear constraint ``3 x0 - x1 >= 2`` (hard: infeasible samples get zero
weight in the sampler). The decision variable is a ``(1, 2)`` "sequence" (``H = 1``,
``nu = 2``) so that the same sampler as for control problems runs unchanged; every solve
starts from ``x = (0, 0)``, which is infeasible (``3 * 0 - 0 = 0 < 2``).

Objective (unnormalized Gaussian wells, minimum ``J* = -1.0002`` at ``(0.7999, -0.6999)``)::

    J(x) = -[ 1.0 exp(-|x - (0.80, -0.70)|^2 / (2 * 0.18^2))      # better mode, feasible
            + 0.8 exp(-|x - (0.40,  0.00)|^2 / (2 * 0.20^2)) ]    # worse mode, infeasible centre

* The **better mode** at ``(0.80, -0.70)`` (depth 1.0, width 0.18) lies inside the
  feasible set (``3 x0 - x1 = 3.1``, 0.35 from the line) at distance 1.06 from the start.
* The **worse mode** at ``(0.40, 0.00)`` (depth 0.8, width 0.20) is nearer the start
  (0.40) and its centre is infeasible (``3 x0 - x1 = 1.2``); its tail reaches across the
  constraint line, so a sampler that creeps up to the line from the start finds a
  feasible *local* optimum on the line (``J = -0.361`` at ``(0.639, -0.083)``, see
  :func:`local_optimum`), a basin of its own: on the straight segment from it to the
  optimum ``J`` rises to about ``-0.16`` before falling to ``-1``.
* The feasible part of the box is the triangle ``(1/3, -1), (1, -1), (1, 1)`` (1/6 of the
  box); it is convex, so a weighted mean of feasible samples is always feasible.

Sampler settings of the study: raw weighting ``exp(-J / lambda)`` with ``lambda = 0.05``
(as the 1-D study), ``N = 64`` samples per level.

Solution quality used as the REINFORCE reward (higher is better)::

    q(x) = -J(x)                        if x is feasible   (q in [0, 1])
    q(x) = -INFEASIBLE_PENALTY - g(x)   otherwise, g(x) = max(0, 2 - (3 x0 - x1))

so any feasible solution beats any infeasible one, and among infeasible ones the less
violating is better.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

Array = jax.Array

DOMAIN = (-1.0, 1.0)
"""The box of both coordinates (normalized units)."""
START = (0.0, 0.0)
"""Every solve starts from this mean (infeasible)."""
TEMPERATURE = 0.05
"""``lambda`` of the raw weighting ``exp(-J / lambda)``."""
NUM_SAMPLES = 64
"""``N``, samples per level."""

CONSTRAINT_A = (3.0, -1.0)
"""Constraint ``a . x >= b`` with ``a = (3, -1)``, ``b = 2``: ``3 x0 - x1 >= 2``."""
CONSTRAINT_B = 2.0

MODES = (
    # (depth, centre x0, centre x1, width)
    (1.0, 0.80, -0.70, 0.18),  # better, feasible
    (0.8, 0.40, 0.00, 0.20),  # worse, centre infeasible, nearer the start
)
"""``(depth, c0, c1, width)`` of each Gaussian well; the first is the better mode."""

INFEASIBLE_PENALTY = 1.0
"""Quality of an infeasible solution is ``-INFEASIBLE_PENALTY - violation``."""


def objective(x: Array) -> Array:
    """``J(x)`` of the mixture. ``(..., 2) -> (...)``; lower is better."""
    x = jnp.asarray(x, jnp.float32)
    total = jnp.zeros(x.shape[:-1], jnp.float32)
    for depth, c0, c1, width in MODES:
        d2 = (x[..., 0] - c0) ** 2 + (x[..., 1] - c1) ** 2
        total = total + depth * jnp.exp(-d2 / (2.0 * width**2))
    return -total


def violation(x: Array) -> Array:
    """Constraint violation ``max(0, 2 - (3 x0 - x1))``, 0 where feasible. ``(..., 2) -> (...)``."""
    x = jnp.asarray(x, jnp.float32)
    lhs = CONSTRAINT_A[0] * x[..., 0] + CONSTRAINT_A[1] * x[..., 1]
    return jnp.maximum(0.0, CONSTRAINT_B - lhs)


def feasible(x: Array) -> Array:
    """``3 x0 - x1 >= 2``. ``(..., 2) -> (...)`` bool."""
    return violation(x) <= 0.0


def quality(x: Array) -> Array:
    """Solution quality ``q(x)`` (module docstring): ``-J`` if feasible, else ``-1 - g``. ``(..., 2) -> (...)``."""
    g = violation(x)
    return jnp.where(g <= 0.0, -objective(x), -INFEASIBLE_PENALTY - g)


def reward(Y: Array) -> Array:
    """Batched sampler reward ``-J``: ``(N, 1, 2) -> (N,)`` (the constraint is :func:`constraint`)."""
    return -objective(Y[:, 0, :])


def constraint(Y: Array) -> Array:
    """Batched sampler constraint violation: ``(N, 1, 2) -> (N,)``, 0 = feasible."""
    return violation(Y[:, 0, :])


def _grid(points: int, center: tuple[float, float] = (0.0, 0.0), half: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    x0 = np.linspace(center[0] - half, center[0] + half, points)
    x1 = np.linspace(center[1] - half, center[1] + half, points)
    X0, X1 = np.meshgrid(x0, x1, indexing="xy")
    return X0, X1


def _feasible_argmin(allowed: Callable[[np.ndarray, np.ndarray], np.ndarray], points: int) -> tuple[float, float]:
    """Minimize ``J`` over the feasible grid points of the box where ``allowed``: coarse, then refined."""
    center, half = (0.0, 0.0), 1.0
    for _ in range(3):  # spacings 2/(points-1), then 50x finer twice
        X0, X1 = _grid(points, center, half)
        inside = (np.abs(X0) <= 1.0) & (np.abs(X1) <= 1.0) & allowed(X0, X1)
        pts = jnp.asarray(np.stack([X0, X1], -1), jnp.float32)
        J = np.where(np.asarray(feasible(pts)) & inside, np.asarray(objective(pts)), np.inf)
        i = np.unravel_index(int(np.argmin(J)), J.shape)
        center = (float(X0[i]), float(X1[i]))
        half = 2.0 * half / (points - 1) * 2.0
    return center


@functools.lru_cache(maxsize=4)
def optimum(points: int = 201) -> tuple[float, float]:
    """The constrained global minimizer of ``J`` on the box (grid search, refined to ~1e-5)."""
    return _feasible_argmin(lambda X0, X1: np.ones(X0.shape, bool), points)


@functools.lru_cache(maxsize=4)
def local_optimum(points: int = 201, radius: float = 0.45) -> tuple[float, float]:
    """The feasible local minimizer of ``J`` near the worse mode (within ``radius`` of its centre)."""
    _, c0, c1, _ = MODES[1]
    return _feasible_argmin(lambda X0, X1: (X0 - c0) ** 2 + (X1 - c1) ** 2 <= radius**2, points)


def objective_grid(points: int = 201) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(X0, X1, J)`` on a ``points x points`` grid of the box (for plots)."""
    X0, X1 = _grid(points)
    J = np.asarray(objective(jnp.asarray(np.stack([X0, X1], -1), jnp.float32)))
    return X0, X1, J

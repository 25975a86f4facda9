"""The paper's 1-D numerical studies (Fig. 1-D): three scalar objectives, (a) to (c).

Each example is an objective ``J(x)`` to minimize over a scalar ``x`` in ``[-1, 1]``;
the sampler maximizes the reward ``-J``. The decision variable is a ``(1, 1)``
"sequence" so that the same sampler as for control problems runs unchanged.

Parameters of (b) and (c) are chosen so that the paper's claims can be checked
honestly: the start ``x = 0`` is far (in VP's proposal stds) from the optimum.

* (a) ``mbd``: ``J = (x^4 - 0.5)^2 + 0.04 sin(20 pi x)`` (the MBD paper's example), ``T = 20``.
* (b) ``gaussian``: ``J = -exp(-(x - 0.8)^2 / (2 * 0.1^2))``, optimum ``x = 0.8``, ``T = 2``.
* (c) ``mixture``: ``J = -[0.6 N(x; -0.3, 0.1) + 1.0 N(x; 0.7, 0.1)]`` (unnormalized
  Gaussians), the better mode at ``x = 0.7`` and a worse one at ``x = -0.3``
  nearer the start, ``T = 5``.

All three use the raw weighting ``exp(-J / lambda)`` with ``lambda = 0.05``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

Array = jax.Array

TEMPERATURE = 0.05
DOMAIN = (-1.0, 1.0)


def mbd_objective(x: Array) -> Array:
    """The MBD paper's 1-D example ``(x^4 - 0.5)^2 + 0.04 sin(20 pi x)``."""
    return (x**4 - 0.5) ** 2 + 0.04 * jnp.sin(20.0 * jnp.pi * x)


def _bump(x: Array, center: float, width: float) -> Array:
    return jnp.exp(-((x - center) ** 2) / (2.0 * width**2))


def gaussian_objective(x: Array) -> Array:
    """A single Gaussian well at ``x = 0.8`` (width 0.1)."""
    return -_bump(x, 0.8, 0.1)


def mixture_objective(x: Array) -> Array:
    """Two Gaussian wells: a worse one (depth 0.6) at -0.3 and a better one (depth 1) at 0.7."""
    return -(0.6 * _bump(x, -0.3, 0.1) + 1.0 * _bump(x, 0.7, 0.1))


@dataclasses.dataclass(frozen=True)
class Example1D:
    """One 1-D example: objective, the paper's ``T`` and the weighting temperature."""

    name: str
    objective: Callable[[Array], Array]
    T: int
    temperature: float = TEMPERATURE

    def reward(self, Y: Array) -> Array:
        """Batched reward ``-J``: ``(N, 1, 1) -> (N,)``."""
        return -self.objective(Y[:, 0, 0])

    def optimum(self, grid_points: int = 200_001) -> float:
        """Global minimizer of ``J`` on ``[-1, 1]`` by a dense grid search."""
        xs = np.linspace(*DOMAIN, grid_points)
        values = np.asarray(self.objective(jnp.asarray(xs, jnp.float32)))
        return float(xs[int(np.argmin(values))])


EXAMPLES = {
    "mbd": Example1D("mbd", mbd_objective, T=20),
    "gaussian": Example1D("gaussian", gaussian_objective, T=2),
    "mixture": Example1D("mixture", mixture_objective, T=5),
}

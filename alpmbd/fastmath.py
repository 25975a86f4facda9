"""Vectorizable ``atan2`` and ``sin``/``cos`` for the planners' hot loops.

On a CPU, XLA evaluates ``jnp.arctan2`` at about 15 ns and ``jnp.cos`` at about 4 ns per
element (measured here on (100, 50) arrays), which is most of a vehicle rollout's cost.
These versions use only multiplies, adds and selects, which XLA vectorizes:

* :func:`atan2`: octant reduction to ``[0, 1]`` and an odd degree-15 polynomial fitted to
  ``atan`` (max error 4e-8 rad in float64; about 2e-7 in float32 arithmetic);
* :func:`sincos`: Cody-Waite reduction by ``pi/2`` and Taylor polynomials on
  ``[-pi/4, pi/4]`` (truncation error below 1e-9): within 1e-6 of the exact values for
  ``|x| <= 100`` rad (headings stay within a few turns);
* :func:`sincos_bounded`: for arguments with a known bound (a heading change over a
  horizon): Taylor polynomials on ``x / 2**d`` and ``d`` double-angle steps, no range
  reduction and no selects (about a third cheaper than :func:`sincos` in the vehicle rollout).

``tests/test_fastmath.py`` checks them against NumPy in float64.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

Array = jax.Array

# least-squares minimax fit of atan(x) = x * P(x^2) on [0, 1] (degree 15, made by numpy)
_ATAN = (
    0.99999934,
    -0.33329862,
    0.19946579,
    -0.13908702,
    0.09642391,
    -0.05591507,
    0.02186492,
    -0.00405513,
)
# pi/2 in three parts (Cephes' sinf constants times 2): k * part is exact for the first two
_PIO2_A = 1.5703125
_PIO2_B = 4.837512969970703125e-4
_PIO2_C = 7.54978995489188216e-8


def _poly(z: Array, coeffs: tuple[float, ...]) -> Array:
    acc = jnp.full_like(z, coeffs[-1])
    for c in coeffs[-2::-1]:
        acc = acc * z + c
    return acc


def atan2(y: Array, x: Array) -> Array:
    """Elementwise ``atan2(y, x)`` in ``[-pi, pi]``; ``atan2(0, 0) = 0``."""
    ax, ay = jnp.abs(x), jnp.abs(y)
    hi = jnp.maximum(ax, ay)
    lo = jnp.minimum(ax, ay)
    t = lo / jnp.where(hi > 0, hi, 1.0)
    r = t * _poly(t * t, _ATAN)
    r = jnp.where(ay > ax, jnp.pi / 2 - r, r)
    r = jnp.where(x < 0, jnp.pi - r, r)
    return jnp.where(y < 0, -r, r)


def _sincos_taylor(r: Array) -> tuple[Array, Array]:
    """``(sin r, cos r)`` by Taylor polynomials, for ``|r| <= 1`` (truncation error below 3e-8)."""
    r2 = r * r
    s = r * (1.0 + r2 * (-1 / 6 + r2 * (1 / 120 + r2 * (-1 / 5040 + r2 * (1 / 362880)))))
    c = 1.0 + r2 * (-0.5 + r2 * (1 / 24 + r2 * (-1 / 720 + r2 * (1 / 40320 + r2 * (-1 / 3628800)))))
    return s, c


def sincos_bounded(x: Array, bound: float) -> tuple[Array, Array]:
    """Elementwise ``(sin x, cos x)`` for ``|x| <= bound`` (a static Python float, rad).

    ``d = ceil(log2(bound))`` halvings bring ``x`` into ``[-1, 1]``; the Taylor
    polynomials there are exact to 3e-8 and each of the ``d`` double-angle steps
    (``sin 2r = 2 sin r cos r``, ``cos 2r = (c - s)(c + s)``) at most doubles the error:
    within 2e-6 of the exact values in float32 for ``bound <= 16``. Outside the bound the
    error grows quickly; use :func:`sincos` for unbounded arguments.
    """
    d = max(0, math.ceil(math.log2(bound))) if bound > 1 else 0
    s, c = _sincos_taylor(x * (0.5**d))
    for _ in range(d):
        s, c = 2.0 * s * c, (c - s) * (c + s)
    return s, c


def sincos(x: Array) -> tuple[Array, Array]:
    """Elementwise ``(sin x, cos x)``."""
    k = jnp.round(x * (2.0 / jnp.pi))
    r = ((x - k * _PIO2_A) - k * _PIO2_B) - k * _PIO2_C
    r2 = r * r
    s = r * (1.0 + r2 * (-1 / 6 + r2 * (1 / 120 + r2 * (-1 / 5040 + r2 * (1 / 362880)))))
    c = 1.0 + r2 * (-0.5 + r2 * (1 / 24 + r2 * (-1 / 720 + r2 * (1 / 40320 + r2 * (-1 / 3628800)))))
    q = k.astype(jnp.int32) & 3
    sin = jnp.where(q == 0, s, jnp.where(q == 1, c, jnp.where(q == 2, -s, -c)))
    cos = jnp.where(q == 0, c, jnp.where(q == 1, -s, jnp.where(q == 2, -c, s)))
    return sin, cos

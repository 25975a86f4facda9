"""A bijection from the real line onto ``[low, high]`` in log space, with its change of variables.

The adaptive scheduler samples an unbounded Gaussian ``z`` and applies

    sigma = exp(log_low + (tanh(z) + 1) / 2 * (log_high - log_low))

so every sampled ``z`` is applied as it is: no clipping, and no probability mass piles up
at the range's ends. The density of the applied ``sigma`` follows from the change of
variables ``log p(sigma) = log N(z; mu, s) - log |d sigma / d z|`` with

    log |d sigma / d z| = log sigma + log((log_high - log_low) / 2) + log(1 - tanh(z)^2),

where ``log(1 - tanh(z)^2) = 2 (log 2 - z - softplus(-2 z))`` is evaluated in that stable
form. The Jacobian term does not depend on the policy's parameters, so a policy-gradient
ratio computed in ``z`` equals the ratio in ``sigma``; the entropy of ``sigma`` is that of
``z`` plus ``E[log |d sigma / d z|]``, computed here by Gauss-Hermite quadrature.

Shapes: every function broadcasts over leading axes; ``low``/``high`` are Python floats.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

Array = jax.Array

_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)
_GH_NODES, _GH_WEIGHTS = np.polynomial.hermite_e.hermegauss(48)  # probabilists' Hermite: weight exp(-x^2/2)
_GH_WEIGHTS = _GH_WEIGHTS / _GH_WEIGHTS.sum()


def _log_one_minus_tanh_sq(z: Array) -> Array:
    return 2.0 * (math.log(2.0) - z - jax.nn.softplus(-2.0 * z))


def forward(z: Array, low: float, high: float) -> Array:
    """``z`` (any real) -> ``sigma`` in ``[low, high]``.

    The open interval in exact arithmetic; the final ``clip`` only absorbs float rounding
    (``exp(log(low))`` can land one ulp below ``low``) and the saturation of ``tanh``.
    """
    lo, hi = math.log(low), math.log(high)
    return jnp.clip(jnp.exp(lo + 0.5 * (jnp.tanh(z) + 1.0) * (hi - lo)), low, high)


def inverse(sigma: Array, low: float, high: float) -> Array:
    """``sigma`` in ``(low, high)`` -> ``z``; the inverse of :func:`forward`."""
    lo, hi = math.log(low), math.log(high)
    u = 2.0 * (jnp.log(sigma) - lo) / (hi - lo) - 1.0
    return jnp.arctanh(u)


def log_abs_det_jacobian(z: Array, low: float, high: float) -> Array:
    """``log |d sigma / d z|`` at ``z``."""
    lo, hi = math.log(low), math.log(high)
    log_sigma = lo + 0.5 * (jnp.tanh(z) + 1.0) * (hi - lo)
    return log_sigma + math.log(0.5 * (hi - lo)) + _log_one_minus_tanh_sq(z)


def log_prob(sigma: Array, mean: Array, log_std: Array, low: float, high: float) -> Array:
    """Log density of the applied ``sigma`` when ``z ~ N(mean, exp(log_std)^2)`` (per element)."""
    z = inverse(sigma, low, high)
    u = (z - mean) * jnp.exp(-log_std)
    return -0.5 * u * u - log_std - _HALF_LOG_2PI - log_abs_det_jacobian(z, low, high)


def entropy(mean: Array, log_std: Array, low: float, high: float) -> Array:
    """Differential entropy (nats) of the applied ``sigma`` (per element), by 48-node Gauss-Hermite."""
    nodes = jnp.asarray(_GH_NODES, jnp.float32)
    weights = jnp.asarray(_GH_WEIGHTS, jnp.float32)
    z = mean[..., None] + jnp.exp(log_std)[..., None] * nodes
    expected_log_jac = jnp.sum(weights * log_abs_det_jacobian(z, low, high), axis=-1)
    return log_std + 0.5 + _HALF_LOG_2PI + expected_log_jac

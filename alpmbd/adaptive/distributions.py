"""The factorized scheduler distribution: Categorical(T) x diagonal Normal(z) (paper Eq. 11).

A *schedule action* is a pair ``(t_index, z)``: ``t_index`` in ``0 .. K-1`` picks
``T = T_min + t_index`` and ``z`` (shape ``(D,)``) holds the continuous schedule
parameters before clipping (ALP: ``sigma_max``, ``D = 1``; AVP: ``log beta0, log beta1``,
``D = 2``). :mod:`alpmbd.adaptive.spaces` maps an action to a schedule.

Everything here is a pure function of arrays and works under ``jit``/``vmap`` with any
leading batch shape ``(...)``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

Array = jax.Array

_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)


class ScheduleDist(NamedTuple):
    """Parameters of the factorized distribution.

    Attributes:
      logits: ``(..., K)`` unnormalized log-probabilities of the ``K`` values of ``T``.
      mean: ``(..., D)`` mean of the Gaussian over the continuous parameters.
      log_std: ``(..., D)`` log standard deviation of that Gaussian.
    """

    logits: Array
    mean: Array
    log_std: Array


class ScheduleAction(NamedTuple):
    """One sampled action.

    Attributes:
      t_index: ``(...)`` int32 index into ``T_min .. T_max``.
      z: ``(..., D)`` continuous parameters as sampled (before any clipping).
    """

    t_index: Array
    z: Array


def categorical_log_prob(logits: Array, index: Array) -> Array:
    """``log p(index)`` under ``softmax(logits)``. ``(..., K), (...) -> (...)``."""
    logp = jax.nn.log_softmax(logits, axis=-1)
    return jnp.take_along_axis(logp, index[..., None].astype(jnp.int32), axis=-1)[..., 0]


def categorical_entropy(logits: Array) -> Array:
    """Entropy in nats of ``softmax(logits)``. ``(..., K) -> (...)``."""
    logp = jax.nn.log_softmax(logits, axis=-1)
    return -jnp.sum(jnp.exp(logp) * logp, axis=-1)


def normal_log_prob(x: Array, mean: Array, log_std: Array) -> Array:
    """Log density of a diagonal Gaussian, summed over the last axis. ``(..., D) -> (...)``."""
    z = (x - mean) * jnp.exp(-log_std)
    return jnp.sum(-0.5 * z * z - log_std - _HALF_LOG_2PI, axis=-1)


def normal_entropy(log_std: Array) -> Array:
    """Entropy in nats of a diagonal Gaussian. ``(..., D) -> (...)``."""
    return jnp.sum(log_std + 0.5 + _HALF_LOG_2PI, axis=-1)


def sample(key: Array, dist: ScheduleDist) -> ScheduleAction:
    """Draw one action per batch element of ``dist``."""
    k_t, k_z = jax.random.split(key)
    t_index = jax.random.categorical(k_t, dist.logits, axis=-1).astype(jnp.int32)
    z = dist.mean + jnp.exp(dist.log_std) * jax.random.normal(k_z, dist.mean.shape, dist.mean.dtype)
    return ScheduleAction(t_index, z)


def mode(dist: ScheduleDist) -> ScheduleAction:
    """The most likely action (argmax ``T``, Gaussian mean): the deterministic policy."""
    return ScheduleAction(jnp.argmax(dist.logits, axis=-1).astype(jnp.int32), dist.mean)


def log_prob(dist: ScheduleDist, action: ScheduleAction) -> Array:
    """Joint log-probability of an action (categorical + Gaussian, factorized). ``(...)``."""
    return categorical_log_prob(dist.logits, action.t_index) + normal_log_prob(action.z, dist.mean, dist.log_std)


def entropy(dist: ScheduleDist) -> Array:
    """Joint entropy (sum of the two factors' entropies). ``(...)``."""
    return categorical_entropy(dist.logits) + normal_entropy(dist.log_std)

"""Sample weightings of the MBD sampler family.

Each weighting maps scores ``R`` (shape ``(N,)``, higher is better) and a validity mask
(shape ``(N,)``: finite and feasible samples) to non-negative weights that sum to one
over the valid samples, and are all zero when no sample is valid. Invalid samples get
exactly zero weight, so a non-finite reward never reaches the weighted mean.
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp

Array = jax.Array


def _masked_softmax(logits: Array, valid: Array) -> Array:
    logits = jnp.where(valid, logits, -jnp.inf)
    top = jnp.max(jnp.where(valid, logits, -jnp.inf))
    top = jnp.where(jnp.isfinite(top), top, 0.0)
    unnorm = jnp.where(valid, jnp.exp(logits - top), 0.0)
    total = unnorm.sum()
    return jnp.where(total > 0, unnorm / jnp.where(total > 0, total, 1.0), 0.0)


def normalized_softmax(scores: Array, valid: Array, temperature: float) -> Array:
    """MBD reference weighting: ``softmax((R - mean R) / std R / temperature)``.

    Mean and std are taken over the valid samples; ``std R`` is replaced by 1 when it
    is below 1e-4 (all scores equal).
    """
    count = jnp.maximum(valid.sum(), 1)
    safe = jnp.where(valid, scores, 0.0)
    mean = safe.sum() / count
    std = jnp.sqrt(jnp.where(valid, (safe - mean) ** 2, 0.0).sum() / count)
    std = jnp.where(std < 1e-4, 1.0, std)
    return _masked_softmax((safe - mean) / std / temperature, valid)


def raw_softmax(scores: Array, valid: Array, temperature: float) -> Array:
    """The paper's form ``w ~ exp(R / temperature)`` (``p_J ~ exp(-J / lambda)``)."""
    return _masked_softmax(jnp.where(valid, scores, 0.0) / temperature, valid)


def elite_mean(scores: Array, valid: Array, num_elites: int) -> Array:
    """CEM: weight ``1/k`` on the ``k = num_elites`` best valid samples (fewer if fewer valid)."""
    ranked = jnp.where(valid, scores, -jnp.inf)
    _, idx = jax.lax.top_k(ranked, num_elites)
    chosen = jnp.zeros(scores.shape, bool).at[idx].set(valid[idx])
    count = chosen.sum()
    return jnp.where(chosen, 1.0 / jnp.maximum(count, 1), 0.0)


Weighting = Callable[[Array, Array, float, int], Array]
"""``(scores (N,), valid (N,), temperature, num_elites) -> weights (N,)``."""

WEIGHTINGS: dict[str, Weighting] = {
    "normalized": lambda scores, valid, temperature, num_elites: normalized_softmax(scores, valid, temperature),
    "raw": lambda scores, valid, temperature, num_elites: raw_softmax(scores, valid, temperature),
    "elite": lambda scores, valid, temperature, num_elites: elite_mean(scores, valid, num_elites),
}
"""The weighting table :class:`~alpmbd.sampler.SamplerConfig` ``weighting`` names; add an entry for a new one."""

"""Gaussian noise for the sampler: a fast counter-based source and the plain ``jax.random`` one.

The sampler draws ``N * H * nu`` standard normals at every level. Two sources
(:data:`NOISE_SOURCES`, the ``noise`` option of :class:`alpmbd.sampler.SamplerConfig`):

* ``"counter"`` (the default) hashes a per-element counter:

  - the solve's key is turned into two 32-bit words once (``key_data``, mixed; any key
    implementation);
  - each level mixes its index into those words (scalar work, no generator call);
  - element ``c`` of the level gets ``bits = fmix32(fmix32(c ^ k0) + k1)``, two rounds of
    MurmurHash3's 32-bit finalizer (a bijective avalanche mix), i.e. a keyed hash of
    the counter: integer multiplies and shifts that XLA vectorizes;
  - pairs of 24-bit uniforms become pairs of normals by the Box-Muller transform (with
    the polynomial ``sincos_bounded`` of :mod:`alpmbd.fastmath`); :func:`bits_to_normal`
    offers the erfinv transform that ``jax.random.normal`` uses, at about twice the cost.

  Streams for different keys or levels differ in at least one hash key word, so they are
  unrelated outputs of the hash.
* ``"jax"``: ``jax.random.normal(fold_in(key, level))`` (:func:`jax_normal`), from
  whichever generator the key carries: ``jax.random.key(seed)`` gives threefry2x32,
  ``jax.random.key(seed, impl="philox4x32" | "rbg" | "unsafe_rbg")`` the others.

The name ``"threefry"`` (what ``"jax"`` was called while threefry was the only generator
in use) is still accepted and means ``"jax"`` (:data:`NOISE_ALIASES`,
:func:`canonical_source`): with a threefry key (what ``jax.random.key(seed)`` makes) it
draws the same numbers as ``"threefry"`` did.

``tests/test_noise.py`` checks moments, normality, and correlations across samples,
levels and calls; ``benchmarks/vehicle_mpc.py`` times both sources (``"jax"`` with a key
of every implementation) and reports their solution quality side by side.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

from alpmbd import fastmath, validation

Array = jax.Array

NOISE_SOURCES = ("counter", "jax")
"""Accepted values of ``SamplerConfig.noise``."""

NOISE_ALIASES = {"threefry": "jax"}
"""Former names of a source: ``"threefry"`` is read as ``"jax"``."""

KEY_IMPLS = ("threefry2x32", "philox4x32", "rbg", "unsafe_rbg")
"""PRNG key implementations of ``jax.random.key(seed, impl=...)``; both sources take any of them."""

_GOLDEN = np.uint32(0x9E3779B9)


def canonical_source(name: str) -> str:
    """The source ``name`` stands for (an alias maps to its source); one sentence if unknown."""
    name = NOISE_ALIASES.get(name, name)
    validation.check_choice("noise", name, NOISE_SOURCES)
    return name


def _fmix32(x: Array) -> Array:
    """MurmurHash3's 32-bit finalizer: a bijection on uint32 with full avalanche."""
    x = x ^ (x >> 16)
    x = x * jnp.uint32(0x85EBCA6B)
    x = x ^ (x >> 13)
    x = x * jnp.uint32(0xC2B2AE35)
    return x ^ (x >> 16)


def key_words(key: Array) -> Array:
    """Two mixed uint32 words from a JAX PRNG key (any implementation); shape ``(2,)``."""
    data = jax.random.key_data(key).reshape(-1).astype(jnp.uint32)
    k0, k1 = jnp.uint32(0x243F6A88), jnp.uint32(0x85A308D3)
    for i in range(data.shape[0]):
        k0 = _fmix32(k0 ^ data[i])
        k1 = _fmix32(k1 + data[i] * _GOLDEN + k0)
    return jnp.stack([k0, k1])


def level_words(words: Array, level: Array) -> Array:
    """Hash keys of one level (any integer index); shape ``(2,)``."""
    level = jnp.asarray(level).astype(jnp.uint32)
    k0 = _fmix32(words[0] ^ _fmix32(level * _GOLDEN + words[1]))
    k1 = _fmix32(words[1] + _fmix32(k0 ^ level))
    return jnp.stack([k0, k1])


def counter_bits(words: Array, shape: tuple[int, ...]) -> Array:
    """``prod(shape) < 2**32`` pseudo-random uint32 words keyed by ``words`` ``(2,)``."""
    size = int(np.prod(shape))
    if size >= 2**32:
        raise ValueError(f"counter noise supports fewer than 2**32 numbers per level, got {size}.")
    counter = lax.iota(jnp.uint32, size).reshape(shape)
    return _fmix32(_fmix32(counter ^ words[0]) + words[1])


def bits_to_normal(bits: Array) -> Array:
    """uint32 words -> standard normals: uniform ``(-1, 1)`` from the top 23 bits, then erfinv."""
    unit = lax.bitcast_convert_type((bits >> 9) | jnp.uint32(0x3F800000), jnp.float32) - 1.0  # [0, 1)
    u = 2.0 * unit - 1.0 + jnp.float32(2.0**-23)  # (-1, 1), symmetric grid
    return jnp.float32(np.sqrt(2.0)) * lax.erf_inv(u)


def counter_normal(words: Array, level: Array, shape: tuple[int, ...]) -> Array:
    """Standard normals of ``shape`` for one level of a solve keyed by ``words``.

    Box-Muller on pairs of hashed uniforms: ``r = sqrt(-2 log u1)`` (``u1`` in ``(0, 1]``,
    24 bits) and ``(r cos phi, r sin phi)`` with ``phi = 2 pi (u2 - 1/2)`` uniform on
    ``[-pi, pi)``; about half the cost of the erfinv transform (:func:`bits_to_normal`) per number on a CPU.
    """
    size = int(np.prod(shape))
    half = (size + 1) // 2
    bits = counter_bits(level_words(words, level), (2, half))
    u1 = ((bits[0] >> 8).astype(jnp.float32) + 1.0) * jnp.float32(2.0**-24)  # (0, 1]
    u2 = (bits[1] >> 8).astype(jnp.float32) * jnp.float32(2.0**-24)  # [0, 1)
    r = jnp.sqrt(-2.0 * jnp.log(u1))
    # the angle 2 pi (u2 - 1/2) is uniform on [-pi, pi): bounded, so no range reduction
    sin, cos = fastmath.sincos_bounded(jnp.float32(2.0 * np.pi) * (u2 - 0.5), np.pi)
    return jnp.concatenate([r * cos, r * sin])[:size].reshape(shape)


def jax_normal(key: Array, level: Array, shape: tuple[int, ...]) -> Array:
    """The plain ``jax.random`` source: ``normal(fold_in(key, level), shape)`` float32.

    Uses the generator ``key`` carries (threefry2x32, philox4x32, rbg or unsafe_rbg).
    """
    return jax.random.normal(jax.random.fold_in(key, level), shape, jnp.float32)

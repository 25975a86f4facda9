"""The fast trig functions agree with NumPy (float64) to float32 accuracy."""

import jax.numpy as jnp
import numpy as np

from alpmbd import fastmath


def test_atan2_matches_numpy_everywhere():
    rng = np.random.default_rng(0)
    y = np.concatenate([rng.normal(size=100_000) * 10 ** rng.uniform(-3, 3, 100_000), [0, 0, 1, -1, 0]])
    x = np.concatenate([rng.normal(size=100_000) * 10 ** rng.uniform(-3, 3, 100_000), [0, 1, 0, 0, -1]])
    got = np.asarray(fastmath.atan2(jnp.asarray(y, jnp.float32), jnp.asarray(x, jnp.float32)), np.float64)
    want = np.arctan2(np.float32(y).astype(np.float64), np.float32(x).astype(np.float64))
    err = np.abs(got - want)
    err = np.minimum(err, 2 * np.pi - err)  # +-pi are the same angle
    assert err.max() < 1e-6
    assert got[-5] == 0.0 and abs(got[-1] - np.pi) < 1e-6


def test_sincos_matches_numpy():
    x = np.linspace(-100, 100, 400_001).astype(np.float32)  # headings stay within a few turns
    s, c = fastmath.sincos(jnp.asarray(x))
    xd = x.astype(np.float64)
    assert np.abs(np.asarray(s, np.float64) - np.sin(xd)).max() < 1e-6
    assert np.abs(np.asarray(c, np.float64) - np.cos(xd)).max() < 1e-6
    small = np.linspace(-3.2, 3.2, 1001).astype(np.float32)
    s, c = fastmath.sincos(jnp.asarray(small))
    assert np.abs(np.asarray(s) ** 2 + np.asarray(c) ** 2 - 1).max() < 1e-6


def test_sincos_bounded_matches_numpy_within_its_bound():
    for bound in (0.5, 1.0, 7.5, 16.0):
        x = np.linspace(-bound, bound, 200_001).astype(np.float32)
        s, c = fastmath.sincos_bounded(jnp.asarray(x), bound)
        xd = x.astype(np.float64)
        assert np.abs(np.asarray(s, np.float64) - np.sin(xd)).max() < 2e-6, bound
        assert np.abs(np.asarray(c, np.float64) - np.cos(xd)).max() < 2e-6, bound

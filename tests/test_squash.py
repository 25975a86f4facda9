"""The log-space tanh bijection: inverse, density and entropy against numerical computations."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd.adaptive import squash

LOW, HIGH = 0.05, 3.0


def test_forward_maps_onto_the_range_and_inverts():
    wide = squash.forward(jnp.linspace(-12.0, 12.0, 241), LOW, HIGH)
    assert float(wide.min()) >= np.float32(LOW) and float(wide.max()) <= np.float32(HIGH)
    assert np.all(np.diff(np.asarray(wide)) >= 0)
    z = jnp.linspace(-4.0, 4.0, 81)  # float32 resolves tanh(z) near +-1 only to ~1e-7
    sigma = squash.forward(z, LOW, HIGH)
    assert np.all(np.diff(np.asarray(sigma)) > 0)
    np.testing.assert_allclose(squash.inverse(sigma, LOW, HIGH), z, atol=2e-3)
    assert float(squash.forward(jnp.float32(0.0), LOW, HIGH)) == pytest.approx(np.sqrt(LOW * HIGH), rel=1e-5)


def test_jacobian_matches_finite_differences():
    z = jnp.linspace(-4.0, 4.0, 41)
    numeric = jax.vmap(jax.grad(lambda x: squash.forward(x, LOW, HIGH)))(z)
    np.testing.assert_allclose(np.exp(squash.log_abs_det_jacobian(z, LOW, HIGH)), numeric, rtol=1e-3)
    assert np.all(np.isfinite(squash.log_abs_det_jacobian(jnp.asarray([-40.0, 40.0]), LOW, HIGH)))


@pytest.mark.parametrize("mean, std", [(0.0, 0.5), (1.2, 0.3), (-0.7, 1.0)])
def test_density_integrates_to_one_and_matches_a_histogram(mean, std):
    grid = np.linspace(LOW, HIGH, 200_001)[1:-1]
    pdf = np.exp(np.asarray(squash.log_prob(jnp.asarray(grid, jnp.float32), mean, np.log(std), LOW, HIGH), np.float64))
    assert np.trapezoid(pdf, grid) == pytest.approx(1.0, abs=2e-3)
    z = mean + std * np.asarray(jax.random.normal(jax.random.key(0), (400_000,)))
    samples = np.asarray(squash.forward(jnp.asarray(z), LOW, HIGH))
    edges = np.linspace(LOW, HIGH, 31)
    counts, _ = np.histogram(samples, edges)
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (pdf[1:] + pdf[:-1]) * np.diff(grid))])
    expected = np.diff(np.interp(edges, grid, cdf))  # probability of each bin from the density
    np.testing.assert_allclose(counts / samples.size, expected, atol=2e-3)


@pytest.mark.parametrize("mean, std", [(0.0, 0.5), (1.2, 0.3), (-0.7, 1.0)])
def test_entropy_matches_numerical_integration(mean, std):
    grid = np.linspace(LOW, HIGH, 400_001)[1:-1]
    logp = np.asarray(squash.log_prob(jnp.asarray(grid, jnp.float32), mean, np.log(std), LOW, HIGH), np.float64)
    numeric = -np.trapezoid(np.exp(logp) * logp, grid)
    assert float(squash.entropy(jnp.float32(mean), jnp.float32(np.log(std)), LOW, HIGH)) == pytest.approx(
        numeric, abs=2e-3
    )

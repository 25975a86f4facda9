"""The counter-based noise is standard normal and independent enough for the sampler; the ``jax`` source
is ``jax.random.normal`` of the key's generator, and ``threefry`` is its former name."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd import noise

SHAPE = (100, 50, 2)  # the vehicle task's (N, H, nu)


def _draw(key, level, shape=SHAPE):
    return np.asarray(jax.jit(noise.counter_normal, static_argnums=2)(noise.key_words(key), level, shape))


def _normal_cdf(x):
    return 0.5 * (1.0 + np.vectorize(math.erf)(x / math.sqrt(2.0)))


def test_moments_and_distribution_are_standard_normal():
    z = np.concatenate([_draw(jax.random.key(s), lvl).ravel() for s in range(5) for lvl in range(10)])
    n = z.size  # 500k
    assert abs(z.mean()) < 4 / math.sqrt(n)
    assert abs(z.var() - 1) < 4 * math.sqrt(2 / n)
    assert abs((z**3).mean()) < 4 * math.sqrt(15 / n)
    assert abs((z**4).mean() - 3) < 4 * math.sqrt(96 / n)
    # Kolmogorov-Smirnov distance on a grid of quantiles
    grid = np.linspace(-3.5, 3.5, 71)
    empirical = np.searchsorted(np.sort(z), grid) / n
    assert np.max(np.abs(empirical - _normal_cdf(grid))) < 1.63 / math.sqrt(n)  # 1% level
    assert np.all(np.isfinite(z))


def test_bits_are_uniform_bytes():
    bits = np.asarray(noise.counter_bits(noise.level_words(noise.key_words(jax.random.key(3)), 0), (256_000,)))
    for shift in (0, 8, 16, 24):
        counts = np.bincount(((bits >> shift) & 0xFF).astype(np.int64), minlength=256)
        expected = bits.size / 256
        chi2 = ((counts - expected) ** 2 / expected).sum()
        assert chi2 < 330  # 255 dof: p ~ 0.001


def _max_abs_corr(a, b):
    a = (a - a.mean(axis=1, keepdims=True)) / a.std(axis=1, keepdims=True)
    b = (b - b.mean(axis=1, keepdims=True)) / b.std(axis=1, keepdims=True)
    return np.abs(a @ b.T / a.shape[1])


def test_samples_within_a_level_are_uncorrelated():
    z = _draw(jax.random.key(0), 0, (200, 5000))
    corr = _max_abs_corr(z, z)
    off = corr[~np.eye(200, dtype=bool)]
    bound = 5 / math.sqrt(5000)  # ~ 5 sigma over 40k pairs
    assert off.max() < bound
    assert abs(off.mean() - math.sqrt(2 / (math.pi * 5000))) < 0.003  # mean |r| of independent pairs


@pytest.mark.parametrize(
    "first, second",
    [
        ((0, 0), (0, 1)),  # consecutive levels of one solve
        ((0, 0), (0, 97)),
        ((0, 0), (1, 0)),  # calls with neighbouring seeds
        ((5, 3), (6, 3)),
    ],
)
def test_levels_and_calls_are_uncorrelated(first, second):
    a = _draw(jax.random.key(first[0]), first[1], (100, 5000))
    b = _draw(jax.random.key(second[0]), second[1], (100, 5000))
    assert not np.array_equal(a, b)
    assert _max_abs_corr(a, b).max() < 5 / math.sqrt(5000)
    # element-wise: the same position in both draws is uncorrelated too
    r = np.corrcoef(a.ravel(), b.ravel())[0, 1]
    assert abs(r) < 5 / math.sqrt(a.size)


def test_split_keys_give_distinct_uncorrelated_streams():
    keys = jax.random.split(jax.random.key(42), 8)
    draws = np.stack([_draw(k, 0).ravel() for k in keys])
    corr = np.corrcoef(draws)
    assert np.abs(corr[~np.eye(8, dtype=bool)]).max() < 5 / math.sqrt(draws.shape[1])


def test_same_key_and_level_is_deterministic():
    np.testing.assert_array_equal(_draw(jax.random.key(9), 4), _draw(jax.random.key(9), 4))


@pytest.mark.parametrize("impl", noise.KEY_IMPLS)
def test_jax_source_is_jax_random_normal_of_the_keys_generator(impl):
    key = jax.random.key(1, impl=impl)
    np.testing.assert_array_equal(
        np.asarray(noise.jax_normal(key, 3, (4, 5))),
        np.asarray(jax.random.normal(jax.random.fold_in(key, 3), (4, 5))),
    )


def test_jax_source_with_a_default_key_is_threefry():
    """``jax.random.key(seed)`` is threefry2x32: the ``"jax"`` source keeps the former ``"threefry"`` stream."""
    key = jax.random.key(1)
    assert str(jax.random.key_impl(key)) == "threefry2x32"
    np.testing.assert_array_equal(
        np.asarray(noise.jax_normal(key, 3, (4, 5))),
        np.asarray(noise.jax_normal(jax.random.key(1, impl="threefry2x32"), 3, (4, 5))),
    )
    other = np.asarray(noise.jax_normal(jax.random.key(1, impl="philox4x32"), 3, (4, 5)))
    assert not np.array_equal(other, np.asarray(noise.jax_normal(key, 3, (4, 5))))


def test_threefry_is_an_alias_of_jax_and_unknown_names_are_one_sentence():
    from alpmbd import SamplerConfig, validation

    assert noise.canonical_source("threefry") == "jax" and noise.canonical_source("counter") == "counter"
    old, new = SamplerConfig(noise="threefry"), SamplerConfig(noise="jax")
    assert old.noise == "jax" and old == new and hash(old) == hash(new)
    with pytest.raises(validation.InputError, match="noise must be one of counter, jax; got 'philox'."):
        SamplerConfig(noise="philox")


def test_sampler_threefry_alias_draws_the_same_solve_as_jax():
    from alpmbd import LPSchedule, SamplerConfig, sample

    def reward(Y):
        return -jnp.sum(Y**2, axis=(1, 2))

    results = [
        sample(reward, jax.random.key(5), jnp.full((4, 2), 0.5), 6, LPSchedule(1.0), SamplerConfig(32, noise=n))
        for n in ("threefry", "jax")
    ]
    np.testing.assert_array_equal(np.asarray(results[0].mean), np.asarray(results[1].mean))


@pytest.mark.parametrize("impl", noise.KEY_IMPLS)
def test_counter_source_takes_keys_of_every_generator(impl):
    z = _draw(jax.random.key(2, impl=impl), 0, (100, 500))
    assert np.all(np.isfinite(z)) and abs(z.mean()) < 4 / math.sqrt(z.size)
    assert abs(z.var() - 1) < 4 * math.sqrt(2 / z.size)


def test_sampler_results_agree_in_quality_for_both_sources():
    from alpmbd import LPSchedule, SamplerConfig, sample

    target = jnp.linspace(-0.5, 0.5, 20).reshape(10, 2)

    def reward(Y):
        return -jnp.sum((Y - target) ** 2, axis=(1, 2))

    finals = {}
    for source in noise.NOISE_SOURCES:
        config = SamplerConfig(num_samples=256, noise=source)
        rewards = [
            float(sample(reward, jax.random.key(s), jnp.zeros((10, 2)), 20, LPSchedule(1.0), config).info.final_reward)
            for s in range(8)
        ]
        finals[source] = np.mean(rewards)
    assert finals["counter"] > -0.1 and finals["jax"] > -0.1
    assert abs(finals["counter"] - finals["jax"]) < 0.05


def test_erfinv_transform_is_standard_normal_too():
    bits = noise.counter_bits(noise.level_words(noise.key_words(jax.random.key(11)), 0), (400_000,))
    z = np.asarray(noise.bits_to_normal(bits))
    n = z.size
    assert abs(z.mean()) < 4 / math.sqrt(n) and abs(z.var() - 1) < 4 * math.sqrt(2 / n)
    assert abs((z**4).mean() - 3) < 4 * math.sqrt(96 / n)

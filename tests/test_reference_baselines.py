"""The MBD reference code's MPPI and CEM (``mppi-ref``, ``cem-ref``) against a NumPy transcription of its update.

The transcription follows ``mbd/planners/path_integral.py`` of the MBD code base, read line by line:

* every iteration draws ``Y0s = clip(mu + sigma * eps, -1, 1)`` with ``sigma = 1.0``, never changed;
* ``logp0 = (rews - rews.mean()) / rews.std() / temp_sample``, ``weights = softmax(logp0)``;
* MPPI (``softmax_update``): ``mu = einsum("n,nij->ij", weights, Y0s)``;
* CEM (``cem_update``): ``idx = argsort(weights)[::-1][:10]``, ``mu = mean(Y0s[idx], axis=0)``.

Each level's samples and rewards come from our sampler's history; the NumPy update of them must give the mean
our sampler moved to, to 1e-6.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd import methods, sampler

N, H, NU, T = 48, 4, 2, 6
TARGET = np.linspace(-0.6, 0.7, H * NU).reshape(H, NU)


def _reward(U):
    return -jnp.sum((U - TARGET) ** 2, axis=(1, 2))


def _softmax(x):
    e = np.exp(x - x.max())
    return e / e.sum()


def _reference_update(name: str, Y0s: np.ndarray, rews: np.ndarray, temp: float) -> np.ndarray:
    logp0 = (rews - rews.mean()) / rews.std() / temp
    weights = _softmax(logp0)
    if name == "mppi-ref":
        return np.einsum("n,nij->ij", weights, Y0s)
    idx = np.argsort(weights)[::-1][:10]
    return np.mean(Y0s[idx], axis=0)


@pytest.mark.parametrize("name", ["mppi-ref", "cem-ref"])
def test_each_levels_update_is_the_reference_codes(name):
    temp = 0.1
    method = methods.make_method(name, num_samples=N, temperature=temp, history=T - 1)
    result = sampler.sample(_reward, jax.random.key(3), jnp.zeros((H, NU)), T, method.schedule, method.config)
    hist = result.info.history
    assert np.all(np.asarray(hist.std) == 1.0)  # the fixed std of every level
    prev = np.zeros((H, NU))
    for j in range(T - 1):
        Y0s = np.asarray(hist.samples[j], np.float64)
        rews = np.asarray(hist.rewards[j], np.float64)
        np.testing.assert_allclose(rews, -np.sum((Y0s - TARGET) ** 2, axis=(1, 2)), rtol=1e-6)
        assert np.all(np.abs(Y0s) <= 1.0) and np.mean(np.abs(Y0s) == 1.0) > 0.1  # std 1: many draws clipped (0.3: few)
        expected = _reference_update(name, Y0s, rews, temp)
        np.testing.assert_allclose(np.asarray(hist.mean[j], np.float64), expected, atol=1e-6)
        prev = expected
    np.testing.assert_allclose(np.asarray(result.mean), prev, atol=1e-6)


def test_the_reference_baselines_differ_from_ours_as_documented():
    ours_mppi, ref_mppi = methods.make_method("mppi"), methods.make_method("mppi-ref")
    assert float(ours_mppi.schedule.sigma) == methods.DEFAULT_BASELINE_SIGMA == 0.3
    assert float(ref_mppi.schedule.sigma) == methods.REFERENCE_SIGMA == 1.0
    assert ref_mppi.config.weighting == ours_mppi.config.weighting == "normalized"
    ours_cem, ref_cem = methods.make_method("cem", num_samples=2048), methods.make_method("cem-ref", num_samples=2048)
    assert (ours_cem.config.num_elites, ours_cem.config.adapt_std) == (205, True)  # the top 10%, std adapted
    assert (ref_cem.config.num_elites, ref_cem.config.adapt_std) == (10, False)  # the top 10, std fixed
    assert methods.get_spec("cem-ref").label == "CEM (MBD reference)"
    assert methods.get_spec("mppi-ref").label == "MPPI (MBD reference)"
    assert "cem-ref" in methods.method_names() and "cem-ref" not in methods.default_methods()
    with pytest.raises(methods.validation.InputError, match="elite_count must be at most num_samples = 8, got 10."):
        methods.make_method("cem-ref", num_samples=8)

"""The schedules reproduce the paper's numbers, and the loop view agrees with the array view."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd import InputError, LPSchedule, VPSchedule, make_schedule


def _loop_stds(schedule, T):
    """Stds at levels T-1 .. 1 as the sampler visits them (jit, traced T)."""

    @jax.jit
    def run(schedule, T):
        def body(j, carry):
            state, out = carry
            sigma, state = schedule.step(state, T - 1 - j, T)
            return state, out.at[j].set(sigma)

        return jax.lax.fori_loop(0, T - 1, body, (schedule.start(T), jnp.zeros(256)))[1]

    return np.asarray(run(schedule, jnp.int32(T)))[: T - 1]


def test_paper_numbers_T2():
    np.testing.assert_allclose(VPSchedule(1e-4, 1e-2).stds(2)[::-1], [0.1, 0.01], rtol=0.02)
    np.testing.assert_allclose(LPSchedule(1.8).stds(2)[::-1], [1.8, 0.0], atol=1e-12)


def test_paper_numbers_T5():
    assert round(float(VPSchedule(1e-4, 1e-2).stds(5).max()), 2) == 0.16
    assert float(LPSchedule(1.8).stds(5).max()) == pytest.approx(1.8)


@pytest.mark.parametrize("T", [2, 3, 5, 17, 100, 1000])
def test_lp_max_is_sigma_max_for_every_T(T):
    for sigma_max in (0.3, 1.8, 5.0):
        std = LPSchedule(sigma_max).stds(T)
        assert std[-1] == pytest.approx(sigma_max)
        assert std[0] == 0.0
        assert np.all(np.diff(std) > 0)


def test_vp_max_grows_with_T():
    maxima = [VPSchedule().stds(T).max() for T in (2, 5, 20, 100)]
    assert np.all(np.diff(maxima) > 0)


@pytest.mark.parametrize("T", [2, 5, 17, 100])
def test_loop_view_matches_array_view(T):
    for schedule in (VPSchedule(1e-4, 1e-2), VPSchedule(3e-5, 0.36), LPSchedule(1.8), LPSchedule(2.11)):
        expected = schedule.stds(T)[1:][::-1]
        np.testing.assert_allclose(_loop_stds(schedule, T), expected, rtol=2e-4)


def test_the_reference_vp_std_is_the_mbd_codes_sqrt_one_minus_alphabar():
    # beta = linspace(1e-4, 1e-2, 100), alphabar = cumprod(1 - beta): the MBD reference samples with
    # sqrt(1 - alphabar), the paper's Eq. 7 is sqrt((1 - alphabar) / alphabar)
    abar = np.cumprod(1.0 - np.linspace(1e-4, 1e-2, 100))
    paper, reference = VPSchedule().stds(100), VPSchedule(std="reference").stds(100)
    np.testing.assert_allclose(reference, np.sqrt(1.0 - abar), rtol=1e-12)
    np.testing.assert_allclose(paper, np.sqrt((1.0 - abar) / abar), rtol=1e-12)
    assert (round(float(reference[-1]), 2), round(float(paper[-1]), 2)) == (0.63, 0.81)
    assert paper[-1] / reference[-1] == pytest.approx(1.288, abs=1e-3)  # +29% at the top level of T = 100
    assert np.all(paper[1:] > reference[1:]) and np.sum(paper) / np.sum(reference) == pytest.approx(1.137, abs=1e-3)
    np.testing.assert_allclose(_loop_stds(VPSchedule(std="reference"), 100), reference[1:][::-1], rtol=2e-4)
    leaves, tree = jax.tree_util.tree_flatten(VPSchedule(std="reference"))
    assert len(leaves) == 2 and jax.tree_util.tree_unflatten(tree, leaves).std == "reference"  # static, not traced
    with pytest.raises(InputError, match="vp std must be one of paper, reference; got 'ref'."):
        make_schedule("vp", std="ref")


@pytest.mark.parametrize(
    "kind, params, T, message",
    [
        ("lp", {"sigma_max": 0.0}, 5, "sigma_max must be finite and > 0, got 0"),
        ("lp", {"sigma_max": -1.0}, 5, "sigma_max must be finite and > 0"),
        ("vp", {"beta0": 0.0}, 5, "beta0 must lie in (0, 1), got 0"),
        ("vp", {"beta1": 1.5}, 5, "beta1 must lie in (0, 1), got 1.5"),
    ],
)
def test_bad_parameters_fail_with_one_sentence(kind, params, T, message):
    with pytest.raises(InputError) as err:
        make_schedule(kind, **params)
    assert message in str(err.value)


@pytest.mark.parametrize("T", [1, 0, -3, 2.5])
def test_bad_T(T):
    with pytest.raises(InputError, match="T must be an integer >= 2"):
        LPSchedule().stds(T)

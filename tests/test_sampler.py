"""The sampler loop: solves problems, honours T exactly, never recompiles, guards bad samples."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd import InputError, LPSchedule, SamplerConfig, Solver, VPSchedule, make_method, sample, weighting

H, NU = 6, 2
TARGET = jnp.asarray(np.linspace(-0.6, 0.6, H * NU).reshape(H, NU), jnp.float32)


def quadratic_reward(Y):
    return -jnp.sum((Y - TARGET) ** 2, axis=(1, 2))


@pytest.mark.parametrize(
    "name, params, max_error, max_regret",
    [
        # tolerances: about twice the worst over keys 0..7 (max |mean - optimum|, optimum reward 0 - reward)
        ("vp", {"beta0": 1e-4, "beta1": 0.2}, 0.08, 0.025),
        ("lp", {"sigma_max": 1.0}, 0.03, 0.002),
        ("mppi", {"sigma": 0.1}, 0.08, 0.025),  # constant noise: its precision floor is ~ sigma / sqrt(ESS)
        ("cem", {"sigma": 0.5, "elite_fraction": 0.1}, 0.01, 1e-4),
    ],
)
def test_every_method_reaches_the_optimum_of_a_quadratic(name, params, max_error, max_regret):
    # the optimum is Y = TARGET (inside the box) with reward 0; the start Y = 0 has reward -1.70
    method = make_method(name, num_samples=512, **params)
    solver = Solver(quadratic_reward, method.config)
    result = solver(jax.random.key(0), jnp.zeros((H, NU)), 30, method.schedule)
    start_reward = float(quadratic_reward(jnp.zeros((1, H, NU)))[0])
    assert start_reward == pytest.approx(-float(np.sum(np.linspace(-0.6, 0.6, H * NU) ** 2)))
    assert float(jnp.max(jnp.abs(result.mean - TARGET))) < max_error
    final = float(result.info.final_reward)
    assert -max_regret < final <= 0.0  # within max_regret of the optimum (<= 1.5% of the start's gap)
    assert final == pytest.approx(
        -float(np.sum((np.asarray(result.mean, np.float64) - np.asarray(TARGET)) ** 2)), rel=1e-5, abs=1e-7
    )
    assert int(result.info.levels) == 29


def test_changing_T_and_sigma_max_does_not_recompile():
    solver = Solver(quadratic_reward, SamplerConfig(num_samples=32))
    for T, sigma_max in [(5, 1.8), (17, 1.0), (2, 0.5), (40, 2.5)]:
        result = solver(jax.random.key(T), jnp.zeros((H, NU)), T, LPSchedule(sigma_max))
        assert int(result.info.levels) == T - 1
    assert solver.trace_count == 1
    solver(jax.random.key(0), jnp.zeros((H, NU)), 9, VPSchedule(1e-4, 1e-2))
    solver(jax.random.key(0), jnp.zeros((H, NU)), 3, VPSchedule(1e-3, 0.3))
    assert solver.trace_count == 2  # one more compile for the new schedule kind, then none


def test_reward_is_evaluated_exactly_T_minus_1_times_plus_the_final_mean():
    calls = []

    def counting_reward(Y):
        jax.debug.callback(lambda: calls.append(1))
        return quadratic_reward(Y)

    solver = Solver(counting_reward, SamplerConfig(num_samples=8))
    for T in (2, 7, 30):
        calls.clear()
        jax.block_until_ready(solver(jax.random.key(0), jnp.zeros((H, NU)), T, LPSchedule()))
        assert len(calls) == T  # T - 1 levels + 1 evaluation of the returned mean
    assert solver.trace_count == 1


def test_history_records_levels_top_down_with_the_schedule_stds():
    T = 6
    config = SamplerConfig(num_samples=16, history=8)
    result = sample(quadratic_reward, jax.random.key(1), jnp.zeros((H, NU)), T, LPSchedule(1.8), config)
    hist = result.info.history
    np.testing.assert_array_equal(np.asarray(hist.level), [5, 4, 3, 2, 1, -1, -1, -1])
    np.testing.assert_allclose(np.asarray(hist.std[: T - 1]), LPSchedule(1.8).stds(T)[1:][::-1], rtol=1e-5)
    assert np.all(np.isnan(np.asarray(hist.std[T - 1 :])))
    np.testing.assert_allclose(np.asarray(hist.mean[T - 2]), np.asarray(result.mean))
    np.testing.assert_allclose(np.asarray(hist.weights[: T - 1]).sum(axis=1), 1.0, rtol=1e-5)
    assert float(jnp.max(jnp.abs(hist.samples[: T - 1]))) <= 1.0


def test_nonfinite_rewards_get_zero_weight_and_never_reach_the_mean():
    def exploding_reward(Y):
        r = quadratic_reward(Y)
        return jnp.where(Y[:, 0, 0] > 0.0, jnp.nan, r)  # half the samples blow up

    config = SamplerConfig(num_samples=64, history=4)
    result = sample(exploding_reward, jax.random.key(2), jnp.zeros((H, NU)), 5, LPSchedule(1.0), config)
    hist = result.info.history
    assert bool(jnp.all(jnp.isfinite(result.mean)))
    assert int(result.info.num_nonfinite) > 0
    blown = np.asarray(hist.samples[:4, :, 0, 0]) > 0.0
    assert np.all(np.asarray(hist.weights[:4])[blown] == 0.0)
    assert float(result.mean[0, 0]) <= 0.0


def test_all_rewards_nonfinite_keeps_the_initial_mean():
    init = jnp.full((H, NU), 0.25)
    result = sample(
        lambda Y: jnp.full(Y.shape[0], jnp.inf), jax.random.key(0), init, 4, LPSchedule(), SamplerConfig(num_samples=8)
    )
    np.testing.assert_allclose(np.asarray(result.mean), 0.25)


def test_hard_constraint_keeps_the_solution_feasible():
    # reward pulls every element to +0.6; the constraint requires the first control <= -0.2
    def violation(Y):
        return jnp.maximum(Y[:, 0, 0] + 0.2, 0.0)

    config = SamplerConfig(num_samples=256)
    reward = lambda Y: -jnp.sum((Y - 0.6) ** 2, axis=(1, 2))  # noqa: E731
    result = sample(reward, jax.random.key(3), jnp.zeros((H, NU)), 15, LPSchedule(1.0), config, violation)
    assert float(result.mean[0, 0]) <= -0.2 + 1e-6
    assert float(result.mean[1, 0]) > 0.45
    assert int(result.info.num_fallback) == 0


def test_infeasible_everywhere_falls_back_to_least_violating_and_reports_it():
    def violation(Y):  # feasible only for Y[0, 0] >= 0.95: the narrow proposal rarely gets there
        return jnp.maximum(0.95 - Y[:, 0, 0], 0.0)

    config = SamplerConfig(num_samples=16)
    result = sample(quadratic_reward, jax.random.key(4), jnp.zeros((H, NU)), 6, VPSchedule(), config, violation)
    assert int(result.info.num_fallback) > 0
    assert float(result.mean[0, 0]) > 0.0  # moved toward feasibility


def test_weightings_match_their_formulas():
    scores = jnp.asarray([1.0, 2.0, 3.0, -5.0, 0.5])
    valid = jnp.asarray([True, True, True, False, True])
    lam = 0.5
    s = np.asarray(scores)[np.asarray(valid)]
    z = (s - s.mean()) / s.std() / lam
    expected = np.zeros(5)
    expected[np.asarray(valid)] = np.exp(z) / np.exp(z).sum()
    np.testing.assert_allclose(np.asarray(weighting.normalized_softmax(scores, valid, lam)), expected, rtol=1e-5)
    raw = np.zeros(5)
    raw[np.asarray(valid)] = np.exp(s / lam) / np.exp(s / lam).sum()
    np.testing.assert_allclose(np.asarray(weighting.raw_softmax(scores, valid, lam)), raw, rtol=1e-5)
    np.testing.assert_allclose(np.asarray(weighting.elite_mean(scores, valid, 2)), [0, 0.5, 0.5, 0, 0])
    # equal scores: std < 1e-4 is replaced by 1, so the weights are uniform
    flat = weighting.normalized_softmax(jnp.ones(4), jnp.ones(4, bool), 0.1)
    np.testing.assert_allclose(np.asarray(flat), 0.25)
    none = weighting.normalized_softmax(scores, jnp.zeros(5, bool), lam)
    np.testing.assert_array_equal(np.asarray(none), 0.0)


def test_cem_std_adapts_to_its_elites():
    method = make_method("cem", sigma=0.5, num_samples=128, history=10)
    result = sample(quadratic_reward, jax.random.key(5), jnp.zeros((H, NU)), 11, method.schedule, method.config)
    std = np.asarray(result.info.history.std)
    assert std[0] == pytest.approx(0.5)
    assert std[-1] < 0.2


def test_sampler_is_vmappable_over_T():
    config = SamplerConfig(num_samples=16)

    def levels(T):
        return sample(quadratic_reward, jax.random.key(0), jnp.zeros((H, NU)), T, LPSchedule(), config).info.levels

    np.testing.assert_array_equal(np.asarray(jax.jit(jax.vmap(levels))(jnp.asarray([2, 5, 9]))), [1, 4, 8])


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda s: s(jax.random.key(0), jnp.zeros((H, NU)), 1, LPSchedule()), "T must be an integer >= 2, got 1"),
        (lambda s: s(jax.random.key(0), jnp.zeros((H, NU)), 5, LPSchedule(0.0)), "sigma_max must be finite and > 0"),
        (lambda s: s(jax.random.key(0), jnp.zeros((H, NU)), 5, VPSchedule(2.0, 0.1)), "beta0 must lie in (0, 1)"),
        (lambda s: s(jax.random.key(0), jnp.zeros(H), 5, LPSchedule()), "init_mean must have shape (any, any)"),
        (
            lambda s: s(jax.random.key(0), jnp.zeros((H, NU)), 2000, VPSchedule(0.1, 0.5)),
            "overflows float32 at its top level",
        ),
    ],
)
def test_bad_solve_inputs(call, message):
    solver = Solver(quadratic_reward, SamplerConfig(num_samples=4))
    with pytest.raises(InputError) as err:
        call(solver)
    assert message in str(err.value)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"num_samples": 0}, "num_samples must be an integer >= 1, got 0"),
        ({"temperature": 0.0}, "temperature must be finite and > 0, got 0"),
        ({"weighting": "softmin"}, "weighting must be one of normalized, raw, elite"),
        ({"low": 1.0, "high": -1.0}, "bounds need low < high"),
        ({"elite_fraction": 0.0}, "elite_fraction must lie in (0, 1]"),
    ],
)
def test_bad_config(kwargs, message):
    with pytest.raises(InputError) as err:
        SamplerConfig(**kwargs)
    assert message in str(err.value)

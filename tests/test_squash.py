"""The log-space tanh bijection: inverse, density and entropy against numerical computations,
and as ALP-MBD's ``sigma_max`` parameterization (``ALPSpace(sigma_param="squash")``)."""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd.adaptive import distributions as D
from alpmbd.adaptive import reinforce, squash
from alpmbd.adaptive.policy import PolicyConfig, SchedulerPolicy
from alpmbd.adaptive.spaces import ALPSpace, AVPSpace
from alpmbd.validation import InputError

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


# -- the squash as ALP-MBD's sigma_max parameterization (alpmbd.adaptive.spaces) ----------
SPACE = ALPSpace(T_min=2, T_max=6)  # sigma_param="squash", sigma in [0.05, 3.0]
LOGITS = jnp.log(jnp.asarray([0.1, 0.3, 0.2, 0.25, 0.15]))


def _dist(mean: float, std: float, batch: tuple[int, ...] = ()) -> D.ScheduleDist:
    dist = D.ScheduleDist(LOGITS, jnp.asarray([mean], jnp.float32), jnp.log(jnp.asarray([std], jnp.float32)))
    return jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, batch + x.shape), dist)


@functools.partial(jax.jit, static_argnums=0)
def _applied(space, actions):
    return jax.vmap(space.to_schedule)(actions)


_log_prob_applied = jax.jit(SPACE.log_prob_applied)


def test_squash_space_applies_every_z_inside_the_range_and_clips_nothing():
    z = 3.0 * jax.random.normal(jax.random.key(1), (20_000, 1))
    z = jnp.concatenate([z, jnp.asarray([[-30.0], [30.0], [-9.0], [9.0], [0.0]])])
    T, schedule, clipped = _applied(SPACE, D.ScheduleAction(jnp.zeros(z.shape[0], jnp.int32), z))
    sigma = np.asarray(schedule.sigma_max)
    assert sigma.shape == (z.shape[0],) and np.all(np.isfinite(sigma))
    assert sigma.min() >= np.float32(SPACE.sigma_low) and sigma.max() <= np.float32(SPACE.sigma_high)
    assert int(jnp.sum(clipped)) == 0 and np.all(np.asarray(T) == 2)
    assert sigma[-5] == np.float32(SPACE.sigma_low) and sigma[-4] == np.float32(SPACE.sigma_high)
    # the map is monotone: the order of z is the order of sigma, up to float32 rounding of
    # XLA's tanh/exp near saturation (measured: at most 1.5e-6 at sigma = 3, a few ulp)
    ordered = sigma[np.argsort(np.asarray(z[:, 0]), kind="stable")]
    assert np.all(np.diff(ordered) >= -1e-6 * ordered[1:])
    # only non-finite z count as clipped: NaN -> sigma_low, +-inf -> the end it points to
    for bad, applied in ((float("nan"), SPACE.sigma_low), (float("inf"), SPACE.sigma_high), (-float("inf"), 0.05)):
        _, schedule, clipped = SPACE.to_schedule(D.ScheduleAction(jnp.int32(0), jnp.asarray([bad])))
        assert float(schedule.sigma_max) == pytest.approx(applied) and int(clipped) == 1


def test_clip_space_is_the_old_behaviour_and_bad_choices_fail_with_one_sentence():
    clip = ALPSpace(sigma_param="clip")
    z = jnp.asarray([[-0.4], [1.2], [9.0], [float("nan")]])
    _, schedule, clipped = _applied(clip, D.ScheduleAction(jnp.zeros(4, jnp.int32), z))
    expected = jnp.clip(jnp.nan_to_num(z, nan=0.05), 0.05, 3.0)[:, 0]  # the pre-squash code path
    np.testing.assert_array_equal(np.asarray(schedule.sigma_max), np.asarray(expected))
    np.testing.assert_array_equal(np.asarray(clipped), [1, 0, 1, 1])
    assert clip.init_mean() == (1.8,) and clip.init_log_std() == (np.log(0.5),)
    with pytest.raises(InputError, match=r"sigma_param must be one of squash, clip; got 'tanh'\."):
        ALPSpace(sigma_param="tanh")
    for bad in (0.05, 3.0, 4.0):
        with pytest.raises(InputError, match="sigma_init must lie strictly inside"):
            ALPSpace(sigma_init=bad)
        ALPSpace(sigma_init=bad, sigma_param="clip")  # the clip keeps accepting it, as before


@pytest.mark.parametrize("mean, std", [(float(SPACE.init_mean()[0]), 0.5), (-0.5, 1.2)])
def test_space_density_of_the_applied_sigma_integrates_to_one_and_matches_samples(mean, std):
    # the continuous part of log_prob_applied, as a function of sigma on a grid
    grid = np.linspace(LOW, HIGH, 100_001)[1:-1]
    n = grid.size
    grid_actions = D.ScheduleAction(jnp.full(n, 3, jnp.int32), squash.inverse(jnp.asarray(grid[:, None]), LOW, HIGH))
    logp = _log_prob_applied(_dist(mean, std, (n,)), grid_actions) - jnp.log(jax.nn.softmax(LOGITS)[3])
    pdf = np.exp(np.asarray(logp, np.float64))
    assert np.trapezoid(pdf, grid) == pytest.approx(1.0, abs=2e-3)
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (pdf[1:] + pdf[:-1]) * np.diff(grid))])
    # samples: the policy's own sampler, then the space's to_schedule
    m = 400_000
    actions = D.sample(jax.random.key(2), _dist(mean, std, (m,)))
    sigma = np.sort(np.asarray(_applied(SPACE, actions)[1].sigma_max))
    x = np.linspace(LOW, HIGH, 61)[1:-1]
    empirical_cdf = np.searchsorted(sigma, x, side="right") / m
    np.testing.assert_allclose(empirical_cdf, np.interp(x, grid, cdf), atol=3e-3)  # KS 99%: 2.6e-3
    # finite-difference density of the samples' CDF against the density at the bin centers
    h = 0.5 * (x[1] - x[0])
    centers = x[1:-1]
    fd = (np.searchsorted(sigma, centers + h) - np.searchsorted(sigma, centers - h)) / (m * 2 * h)
    density = np.interp(centers, grid, pdf)  # ~10^4 samples a bin: about 1% noise
    assert np.all(np.abs(fd - density) <= 0.01 + 0.04 * density), np.max(np.abs(fd - density))
    # at z away from saturation it is squash.log_prob of the applied sigma, plus log p(T)
    z = jnp.linspace(-3.0, 3.0, 13)[:, None]
    a = D.ScheduleAction(jnp.arange(13, dtype=jnp.int32) % 5, z)
    by_sigma = (
        D.categorical_log_prob(jnp.broadcast_to(LOGITS, (13, 5)), a.t_index)
        + squash.log_prob(squash.forward(z, LOW, HIGH), jnp.float32(mean), jnp.log(jnp.float32(std)), LOW, HIGH)[:, 0]
    )
    np.testing.assert_allclose(SPACE.log_prob_applied(_dist(mean, std, (13,)), a), by_sigma, rtol=1e-3, atol=2e-3)


def test_ppo_ratio_in_z_is_the_ratio_of_the_applied_sigma_densities():
    """log |d sigma / d z| depends on z only, so it cancels in p_new / p_old (and in its gradient)."""
    n = 4_000
    old = D.ScheduleDist(LOGITS, jnp.asarray([0.4]), jnp.log(jnp.asarray([0.6])))
    batch = lambda d: jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (n,) + x.shape), d)  # noqa: E731
    actions = D.sample(jax.random.key(3), batch(old))
    actions = actions._replace(z=jnp.clip(actions.z, -3.0, 3.0))  # sigma resolvable in float32 for squash.log_prob
    advantages = jax.random.normal(jax.random.key(4), (n,))

    @jax.jit
    def ratio_z(theta):
        return jnp.exp(D.log_prob(batch(theta), actions) - D.log_prob(batch(old), actions))

    @jax.jit
    def ratio_sigma(theta):
        return jnp.exp(SPACE.log_prob_applied(batch(theta), actions) - SPACE.log_prob_applied(batch(old), actions))

    @jax.jit
    def ratio_from_sigma_alone(theta):
        sigma = _applied(SPACE, actions)[1].sigma_max[:, None]

        def logp(d):
            return (
                D.categorical_log_prob(d.logits, actions.t_index)
                + squash.log_prob(sigma, d.mean, d.log_std, LOW, HIGH)[:, 0]
            )

        return jnp.exp(logp(batch(theta)) - logp(batch(old)))

    new = D.ScheduleDist(LOGITS[::-1], jnp.asarray([0.7]), jnp.log(jnp.asarray([0.45])))
    r = np.asarray(ratio_z(new))
    assert r.std() > 0.1  # the two policies differ
    np.testing.assert_allclose(np.asarray(ratio_sigma(new)), r, rtol=2e-5)
    np.testing.assert_allclose(np.asarray(ratio_from_sigma_alone(new)), r, rtol=5e-3)
    np.testing.assert_allclose(np.asarray(ratio_z(old)), 1.0, rtol=1e-5)
    # the surrogate's gradient with respect to the policy's parameters is the same too
    grads = [jax.jit(jax.grad(lambda t, f=f: jnp.mean(f(t) * advantages)))(new) for f in (ratio_z, ratio_sigma)]
    for u, v in zip(jax.tree_util.tree_leaves(grads[0]), jax.tree_util.tree_leaves(grads[1]), strict=True):
        np.testing.assert_allclose(np.asarray(u), np.asarray(v), rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize("mean, std", [(0.97, 0.5), (-1.0, 1.5), (2.0, 0.2)])
def test_space_entropy_matches_a_monte_carlo_estimate(mean, std):
    m = 400_000
    dist = _dist(mean, std, (m,))
    actions = D.sample(jax.random.key(5), dist)
    logp = np.asarray(_log_prob_applied(dist, actions), np.float64)
    monte_carlo, stderr = -logp.mean(), logp.std() / np.sqrt(m)
    exact = float(SPACE.entropy(_dist(mean, std)))
    assert exact == pytest.approx(monte_carlo, abs=max(5 * stderr, 3e-3))
    # categorical + the squash's entropy; not the entropy of z
    cat = float(D.categorical_entropy(LOGITS))
    sq = float(squash.entropy(jnp.float32(mean), jnp.log(jnp.float32(std)), LOW, HIGH))
    assert exact == pytest.approx(cat + sq, abs=1e-5)
    assert abs(exact - float(D.entropy(_dist(mean, std)))) > 0.1
    # the clip and AVP spaces keep the entropy of (T, z)
    clip = ALPSpace(T_min=2, T_max=6, sigma_param="clip")
    assert float(clip.entropy(_dist(mean, std))) == float(D.entropy(_dist(mean, std)))
    avp = AVPSpace(T_min=2, T_max=6)
    avp_dist = D.ScheduleDist(LOGITS, jnp.asarray([-9.0, -4.0]), jnp.log(jnp.asarray([0.5, std])))
    assert float(avp.entropy(avp_dist)) == float(D.entropy(avp_dist))
    a = D.ScheduleAction(jnp.int32(1), jnp.asarray([-8.0, -3.0]))
    assert float(avp.log_prob_applied(avp_dist, a)) == float(D.log_prob(avp_dist, a))


def test_squash_init_puts_the_mode_at_sigma_init():
    space = ALPSpace()
    assert space.sigma_param == "squash" and space.init_log_std() == (np.log(0.5),)
    assert space.init_mean()[0] == pytest.approx(float(squash.inverse(1.8, LOW, HIGH)), abs=1e-6)
    params = reinforce.init_params(space)
    _, schedule, clipped = space.to_schedule(D.mode(params))
    assert float(schedule.sigma_max) == pytest.approx(1.8, abs=1e-5) and int(clipped) == 0
    # the policy network: at a zero observation the hidden layers are zero, so the mean is its bias
    policy = SchedulerPolicy(space, PolicyConfig(hidden=(8,), obs_scale=(1.0,) * 5))
    d = policy.dist(policy.init(jax.random.key(0)), jnp.zeros(5))
    _, schedule, _ = space.to_schedule(D.mode(d))
    assert float(schedule.sigma_max) == pytest.approx(1.8, abs=1e-5)
    assert float(jnp.exp(d.log_std[0])) == pytest.approx(0.5, rel=1e-6)  # a std of z
    d = policy.dist(policy.init(jax.random.key(0)), jnp.asarray([0.3, -0.1, 0.2, 0.8, 1.0]))
    assert float(space.to_schedule(D.mode(d))[1].sigma_max) == pytest.approx(1.8, abs=0.1)

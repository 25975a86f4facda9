"""The math pinned against independent float64 computations written out in the tests.

Each test recomputes a quantity the library produces (schedule stds, the sampler's
weights and weighted mean, PPO's loss terms) from its formula in NumPy float64, in a
form other than the library's where one exists, so that a wrong convention fails:

* LP: ``sigma_i = i s / (T - 1 + (T - 1 - i) s)``, the closed form of ``t_i / (1 - t_i)``
  with ``t_i = (i / (T - 1)) s / (1 + s)`` (the library computes ``t`` first);
* VP: ``alphabar`` as a running product of ``1 - beta_k`` (the library sums ``log1p``),
  ``sigma_i = sqrt((1 - alphabar_i) / alphabar_i)``;
* the weighted mean from the recorded samples and NumPy weights;
* PPO's clipped surrogate, clipped value loss and the entropy of the applied ``sigma_max``
  (by a dense trapezoid integral, where the library uses Gauss-Hermite).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd import LPSchedule, SamplerConfig, VPSchedule, noise, sample
from alpmbd.adaptive import ppo
from alpmbd.adaptive.distributions import ScheduleAction
from alpmbd.adaptive.policy import PolicyConfig, SchedulerPolicy
from alpmbd.adaptive.spaces import ALPSpace, AVPSpace
from alpmbd.experiments import numerics_2d_config

RTOL = 1e-5


def _sampler_stds(schedule, T: int) -> np.ndarray:
    """The proposal std the sampler used at levels ``1 .. T-1`` (float32, from its history)."""
    config = SamplerConfig(num_samples=2, history=T - 1)
    result = sample(lambda Y: -jnp.sum(Y**2, axis=(1, 2)), jax.random.key(0), jnp.zeros((1, 1)), T, schedule, config)
    return np.asarray(result.info.history.std, np.float64)[::-1]


# -- LP schedule ----------------------------------------------------------------------------
def lp_closed_form(sigma_max: float, T: int) -> np.ndarray:
    """``sigma_i = i s / (T - 1 + (T - 1 - i) s)`` for ``i = 0 .. T-1`` (float64)."""
    i = np.arange(T, dtype=np.float64)
    return i * sigma_max / (T - 1 + (T - 1 - i) * sigma_max)


@pytest.mark.parametrize("T", [2, 3, 5, 17, 30])
@pytest.mark.parametrize("sigma_max", [0.3, 1.8, 2.11, 5.0])
def test_lp_every_level_matches_the_closed_form(T, sigma_max):
    expected = lp_closed_form(sigma_max, T)
    # a hand-computed value, so the closed form itself is pinned too: T=3, s=1.8 -> level 1 = 1.8 / 3.8
    if (T, sigma_max) == (3, 1.8):
        np.testing.assert_allclose(expected, [0.0, 1.8 / 3.8, 1.8], rtol=1e-15)
    np.testing.assert_allclose(LPSchedule(sigma_max).stds(T), expected, rtol=RTOL, atol=0.0)
    # the sampler's own (float32, per-level) view: every sampled level
    np.testing.assert_allclose(_sampler_stds(LPSchedule(sigma_max), T), expected[1:], rtol=RTOL, atol=0.0)
    # the jit view with arrays of levels
    levels = jnp.arange(T)
    np.testing.assert_allclose(
        np.asarray(LPSchedule(sigma_max).level_std(levels, T), np.float64), expected, rtol=RTOL, atol=1e-12
    )
    if T > 2:  # a wrong t_i (here t_i = i / (T - 1), not scaled by t_max) would fail
        wrong = np.minimum(np.arange(T) / (T - 1), 0.999)
        assert not np.allclose(expected[1:-1], wrong[1:-1] / (1 - wrong[1:-1]) * sigma_max, rtol=1e-3)


# -- VP schedule ----------------------------------------------------------------------------
def vp_alphabar(beta0: float, beta1: float, T: int) -> np.ndarray:
    """``alphabar_i = prod_{k <= i} (1 - beta_k)``, ``beta_k = beta0 + (beta1 - beta0) k / (T - 1)`` (float64)."""
    beta = [beta0 + (beta1 - beta0) * k / (T - 1) for k in range(T)]
    out, acc = [], 1.0
    for b in beta:
        acc *= 1.0 - b
        out.append(acc)
    return np.asarray(out, np.float64)


@pytest.mark.parametrize("T", [2, 5, 17, 100])
@pytest.mark.parametrize("betas", [(1e-4, 1e-2), (2.8e-5, 0.361)])
def test_vp_both_ends_and_the_middle_match_the_closed_form(T, betas):
    abar = vp_alphabar(*betas, T)
    expected = np.sqrt((1.0 - abar) / abar)
    variance_form = np.sqrt(1.0 - abar)  # the other convention, sqrt(1 - alphabar)
    pinned = sorted({0, 1, (T - 1) // 2, T - 1})
    stds = VPSchedule(*betas).stds(T)
    np.testing.assert_allclose(stds[pinned], expected[pinned], rtol=RTOL, atol=0.0)
    # the test can tell the two conventions apart at every pinned sampled level (level 0 is never
    # sampled; with beta0 = 2.8e-5 the two differ there by only 1.4e-5)
    for level in [lv for lv in pinned if lv >= 1]:
        assert abs(variance_form[level] / expected[level] - 1.0) > 4 * RTOL, level
        assert stds[level] != pytest.approx(variance_form[level], rel=RTOL)
    # the sampler's float32 loop (a carried log(alphabar)): the top and middle levels tightly;
    # level 1 comes out of a float32 difference of two sums (cancellation), so it gets 5e-4
    loop = _sampler_stds(VPSchedule(*betas), T)  # levels 1 .. T-1
    top_mid = sorted({T - 1, max((T - 1) // 2, 1)})
    np.testing.assert_allclose(loop[[lv - 1 for lv in top_mid]], expected[top_mid], rtol=RTOL, atol=0.0)
    np.testing.assert_allclose(loop[0], expected[1], rtol=5e-4)


def test_vp_T2_by_hand():
    # beta = (1e-4, 1e-2): alphabar = (0.9999, 0.9999 * 0.99)
    a0, a1 = 0.9999, 0.9999 * 0.99
    np.testing.assert_allclose(
        VPSchedule(1e-4, 1e-2).stds(2), [math.sqrt((1 - a0) / a0), math.sqrt((1 - a1) / a1)], rtol=1e-12
    )


def test_numerics_2d_paper_parameters_give_the_closed_form_schedules():
    """The paper's Fig. 2-D learned parameters (written out here) become these exact schedules."""
    T, lp = numerics_2d_config.paper_schedule("alp")
    assert T == 3 and float(lp.sigma_max) == 2.11
    np.testing.assert_allclose(lp.stds(3), [0.0, 2.11 / 4.11, 2.11], rtol=1e-12)
    T, vp = numerics_2d_config.paper_schedule("avp")
    assert T == 3 and (float(vp.beta0), float(vp.beta1)) == (2.8e-5, 0.361)
    abar = vp_alphabar(2.8e-5, 0.361, 3)
    np.testing.assert_allclose(vp.stds(3), np.sqrt((1 - abar) / abar), rtol=1e-12)
    np.testing.assert_allclose(abar[-1], (1 - 2.8e-5) * (1 - (2.8e-5 + 0.361) / 2) * (1 - 0.361), rtol=1e-12)


# -- the weighted mean ----------------------------------------------------------------------
H, NU = 3, 2
TARGET = np.linspace(-0.5, 0.7, H * NU).reshape(H, NU)


def _reward(Y):
    return -jnp.sum((Y - jnp.asarray(TARGET, jnp.float32)) ** 2, axis=(1, 2))


def _np_weights(rewards: np.ndarray, kind: str, lam: float, k: int) -> np.ndarray:
    """The weightings of ``docs/conventions.md`` in float64 over the finite rewards."""
    valid = np.isfinite(rewards)
    w = np.zeros(rewards.shape, np.float64)
    r = rewards[valid].astype(np.float64)
    if kind == "elite":
        top = np.argsort(-np.where(valid, rewards, -np.inf), kind="stable")[:k]
        w[top] = 1.0 / k
        return w
    if kind == "normalized":
        std = r.std()
        logits = (r - r.mean()) / (std if std >= 1e-4 else 1.0) / lam
    else:
        logits = r / lam
    e = np.exp(logits - logits.max())
    w[valid] = e / e.sum()
    return w


@pytest.mark.parametrize("kind", ["normalized", "raw", "elite"])
def test_each_mean_is_the_weighted_sum_of_the_recorded_samples(kind):
    T, N, lam = 6, 24, 0.3 if kind == "raw" else 0.1
    config = SamplerConfig(num_samples=N, temperature=lam, weighting=kind, elite_fraction=0.25, history=T - 1)
    key = jax.random.key(3)
    init = np.full((H, NU), 0.1)
    result = sample(_reward, key, jnp.asarray(init, jnp.float32), T, LPSchedule(1.2), config)
    hist = result.info.history
    samples = np.asarray(hist.samples, np.float64)
    rewards = np.asarray(hist.rewards, np.float64)
    words = noise.key_words(key)
    previous = init
    for j in range(T - 1):
        # the row's samples: clip(previous mean + std eps) with the level's noise
        eps = np.asarray(noise.counter_normal(words, jnp.int32(j), (N, H, NU)), np.float64)
        std = lp_closed_form(1.2, T)[T - 1 - j]
        np.testing.assert_allclose(samples[j], np.clip(previous + std * eps, -1, 1), rtol=0, atol=2e-6)
        np.testing.assert_allclose(rewards[j], -np.sum((samples[j] - TARGET) ** 2, axis=(1, 2)), rtol=1e-5)
        w = _np_weights(rewards[j], kind, lam, config.num_elites)
        np.testing.assert_allclose(np.asarray(hist.weights[j]), w, rtol=1e-4, atol=1e-7)
        mean = np.einsum("n,nhu->hu", w, samples[j])
        np.testing.assert_allclose(np.asarray(hist.mean[j]), mean, rtol=1e-5, atol=1e-6)
        previous = np.asarray(hist.mean[j], np.float64)
    np.testing.assert_allclose(np.asarray(result.mean), previous, rtol=0, atol=0)
    assert float(result.info.final_reward) == pytest.approx(-np.sum((previous - TARGET) ** 2), rel=1e-5)


def test_nonfinite_samples_drop_out_of_the_weights_and_the_mean():
    T, N, lam = 4, 16, 0.1

    def reward(Y):  # every sample whose first element is above its optimum blows up
        return jnp.where(Y[:, 0, 0] > TARGET[0, 0], jnp.nan, _reward(Y))

    config = SamplerConfig(num_samples=N, temperature=lam, history=T - 1)
    result = sample(reward, jax.random.key(8), jnp.zeros((H, NU)), T, LPSchedule(1.0), config)
    hist = result.info.history
    for j in range(T - 1):
        rewards = np.asarray(hist.rewards[j], np.float64)
        assert np.isnan(rewards).any() and np.isfinite(rewards).any(), "the test needs both kinds of sample"
        w = _np_weights(rewards, "normalized", lam, 1)
        np.testing.assert_allclose(np.asarray(hist.weights[j]), w, rtol=1e-4, atol=1e-7)
        mean = np.einsum("n,nhu->hu", w, np.asarray(hist.samples[j], np.float64))
        np.testing.assert_allclose(np.asarray(hist.mean[j]), mean, rtol=1e-5, atol=1e-6)


# -- PPO's loss -----------------------------------------------------------------------------
def _log_softmax(x: np.ndarray) -> np.ndarray:
    x = x - x.max(axis=-1, keepdims=True)
    return x - np.log(np.exp(x).sum(axis=-1, keepdims=True))


def _squash_entropy(mean: float, log_std: float, low: float, high: float) -> float:
    """Entropy (nats) of ``sigma = exp(lo + (tanh z + 1) / 2 (hi - lo))``, ``z ~ N(mean, s^2)``, by trapezoid."""
    s = math.exp(log_std)
    z = np.linspace(mean - 14 * s, mean + 14 * s, 400_001)
    pdf = np.exp(-0.5 * ((z - mean) / s) ** 2) / (s * math.sqrt(2 * math.pi))
    lo, hi = math.log(low), math.log(high)
    log_sigma = lo + 0.5 * (np.tanh(z) + 1.0) * (hi - lo)
    log_jac = log_sigma + math.log(0.5 * (hi - lo)) + np.log(1.0 / np.cosh(z) ** 2)  # log |d sigma / d z|
    gaussian = log_std + 0.5 * math.log(2 * math.pi * math.e)
    return gaussian + float(np.trapezoid(pdf * log_jac, z))


def _np_entropy(space, logits: np.ndarray, mean: np.ndarray, log_std: np.ndarray) -> np.ndarray:
    """Per-row joint entropy of ``T`` and the applied continuous parameters (float64)."""
    lp = _log_softmax(logits)
    categorical = -np.sum(np.exp(lp) * lp, axis=-1)
    if isinstance(space, ALPSpace) and space.sigma_param == "squash":
        cont = np.asarray(
            [_squash_entropy(m[0], s[0], space.sigma_low, space.sigma_high) for m, s in zip(mean, log_std, strict=True)]
        )
    else:
        cont = np.sum(log_std + 0.5 * math.log(2 * math.pi * math.e), axis=-1)
    return categorical + cont


@pytest.mark.parametrize(
    "space",
    [ALPSpace(T_min=2, T_max=6), ALPSpace(T_min=2, T_max=6, sigma_param="clip"), AVPSpace(T_min=3, T_max=5)],
    ids=["alp-squash", "alp-clip", "avp"],
)
def test_ppo_loss_terms_match_numpy(space):
    B, obs_dim, extra = 12, 5, 2
    policy = SchedulerPolicy(space, PolicyConfig(hidden=(8,), obs_scale=(1.0,) * obs_dim, critic_extra_dim=extra))
    params = policy.init(jax.random.key(1))
    # perturb the state-independent log-std so that it is not the initial value
    params["actor"]["log_std"] = params["actor"]["log_std"] + jnp.asarray([0.3, -0.2][: space.continuous_dim])
    config = ppo.PPOConfig(clip_eps=0.2, vf_coef=0.7, ent_coef=0.05, num_envs=4, num_steps=3, minibatches=1)
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(B, obs_dim)).astype(np.float32)
    critic_in = np.concatenate([obs, rng.normal(size=(B, extra)).astype(np.float32)], axis=1)
    d = policy.dist(params, jnp.asarray(obs))
    logits, mu, log_std = (np.asarray(x, np.float64) for x in d)
    t_index = rng.integers(0, space.num_T, size=B).astype(np.int32)
    z = (mu + np.exp(log_std) * rng.normal(size=mu.shape)).astype(np.float32)
    # log-probability of the actions under the current policy, in NumPy
    zz = (z.astype(np.float64) - mu) / np.exp(log_std)
    logp = _log_softmax(logits)[np.arange(B), t_index] + np.sum(
        -0.5 * zz**2 - log_std - 0.5 * math.log(2 * math.pi), axis=-1
    )
    # old log-probabilities so that the ratio exp(delta) spans both sides of the clip range
    delta = np.linspace(-0.6, 0.6, B)
    rng.shuffle(delta)
    old_logp = (logp - delta).astype(np.float32)
    advantage = rng.normal(size=B).astype(np.float32)
    value_np = np.asarray(policy.value(params, jnp.asarray(obs), jnp.asarray(critic_in[:, obs_dim:])), np.float64)
    old_value = (value_np + np.linspace(-0.5, 0.5, B)).astype(np.float32)  # some beyond clip_eps
    target = (value_np + rng.normal(size=B)).astype(np.float32)
    batch = ppo._Batch(
        obs=jnp.asarray(obs),
        critic_in=jnp.asarray(critic_in[:, obs_dim:]),
        action=ScheduleAction(jnp.asarray(t_index), jnp.asarray(z)),
        log_prob=jnp.asarray(old_logp),
        value=jnp.asarray(old_value),
        advantage=jnp.asarray(advantage),
        target=jnp.asarray(target),
    )
    loss, (pl, vl, ent, kl) = ppo.ppo_loss(policy, config, params, batch)

    eps = config.clip_eps
    ratio = np.exp(logp - old_logp.astype(np.float64))
    adv = (advantage - advantage.mean()) / (advantage.std() + 1e-8)
    unclipped = ratio * adv
    clipped = np.clip(ratio, 1 - eps, 1 + eps) * adv
    pl_np = -np.mean(np.minimum(unclipped, clipped))
    assert np.any(np.minimum(unclipped, clipped) != unclipped), "the batch must exercise the ratio clip"
    v_clip = old_value + np.clip(value_np - old_value, -eps, eps)
    vl_np = 0.5 * np.mean(np.maximum((value_np - target) ** 2, (v_clip - target) ** 2))
    assert np.any((v_clip - target) ** 2 > (value_np - target) ** 2), "the batch must exercise the value clip"
    ent_np = np.mean(_np_entropy(space, logits, mu, log_std))
    kl_np = np.mean((ratio - 1.0) - (logp - old_logp))

    np.testing.assert_allclose(float(pl), pl_np, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(float(vl), vl_np, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(float(ent), ent_np, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(float(kl), kl_np, rtol=1e-4, atol=1e-6)
    total = pl_np + config.vf_coef * vl_np - config.ent_coef * ent_np
    np.testing.assert_allclose(float(loss), total, rtol=1e-5, atol=1e-6)
    # the squash's entropy is that of sigma_max, not of z: they differ, and the test sees it
    if isinstance(space, ALPSpace) and space.sigma_param == "squash":
        gaussian_only = np.mean(_np_entropy(AVPSpace(), logits, mu, log_std))
        assert abs(gaussian_only - ent_np) > 1e-2

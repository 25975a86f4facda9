"""``mpc.run_scheduled_episode``: a schedule chosen from the state at every step, under one ``lax.scan``."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd import mpc, sampler, schedules
from alpmbd.tasks.point_gate import PointGateTask

TASK = PointGateTask(max_steps=12)
CONFIG = mpc.MPCConfig(horizon=6, sampler=sampler.SamplerConfig(num_samples=8))
STEPS = 16  # more than the task's step limit: the last steps are idle
PLAN_STEP = jax.jit(lambda k, s, p, T, sch: mpc.plan_step(TASK, CONFIG, k, s, p, T, sch))


def choose(state, key):
    """T alternates 3, 4, 3, ... with the step count; sigma_max depends on the key (0.5 .. 1.5)."""
    T = 3 + state.t % 2
    return T, schedules.LPSchedule(sigma_max=0.5 + jax.random.uniform(key))


def test_matches_a_per_step_loop_with_the_split_step_keys():
    key = jax.random.key(3)
    state0 = TASK.reset()
    result = jax.jit(lambda k, s: mpc.run_scheduled_episode(TASK, CONFIG, k, s, STEPS, choose))(key, state0)

    state, plan = state0, jnp.zeros((CONFIG.horizon, TASK.control_dim), jnp.float32)
    rewards, Ts, sigmas = [], [], []
    for t in range(STEPS):
        if bool(state.done):
            break
        k_choose, k_solve = jax.random.split(jax.random.fold_in(key, t))
        T, schedule = choose(state, k_choose)
        u, full, info = PLAN_STEP(k_solve, state, plan, T, schedule)
        state, metrics = TASK.step(state, u)
        plan = mpc.shift_plan(full)
        rewards.append(float(metrics.reward))
        Ts.append(int(info.T))
        sigmas.append(float(info.sigma_max))

    valid = np.asarray(result.valid)
    n = len(rewards)
    assert n == TASK.max_steps and valid[:n].all() and not valid[n:].any()
    np.testing.assert_allclose(np.asarray(result.metrics.reward)[:n], rewards, rtol=1e-5, atol=1e-6)
    assert np.asarray(result.info.T)[:n].tolist() == Ts == [3, 4] * (n // 2)
    np.testing.assert_allclose(np.asarray(result.info.sigma_max)[:n], sigmas, rtol=1e-6)
    assert np.all(np.asarray(result.metrics.reward)[n:] == 0.0)  # idle steps after the end
    assert np.all(np.isnan(np.asarray(result.info.best_reward)[n:]))


def test_a_constant_choice_differs_from_run_episode_only_through_the_solve_key():
    """run_episode feeds fold_in(key, t) to the solve, the scheduled episode its split half (so run_episode stays)."""
    T, schedule = jnp.int32(4), schedules.LPSchedule(sigma_max=jnp.float32(1.0))
    key = jax.random.key(0)
    state0 = TASK.reset()
    fixed = jax.jit(lambda k: mpc.run_episode(TASK, CONFIG, k, state0, STEPS, T, schedule))(key)
    scheduled = jax.jit(
        lambda k: mpc.run_scheduled_episode(TASK, CONFIG, k, state0, STEPS, lambda s, kk: (T, schedule))
    )(key)
    assert np.all(np.asarray(scheduled.info.T) == 4)
    assert np.asarray(scheduled.valid).sum() == np.asarray(fixed.valid).sum() == TASK.max_steps
    plan0 = jnp.zeros((CONFIG.horizon, TASK.control_dim), jnp.float32)
    step_key = jax.random.fold_in(key, 0)
    u_fixed = PLAN_STEP(step_key, state0, plan0, T, schedule)[0]
    u_sched = PLAN_STEP(jax.random.split(step_key)[1], state0, plan0, T, schedule)[0]
    np.testing.assert_allclose(np.asarray(fixed.controls)[0], np.asarray(u_fixed), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(np.asarray(scheduled.controls)[0], np.asarray(u_sched), rtol=1e-5, atol=1e-6)
    assert not np.allclose(np.asarray(u_fixed), np.asarray(u_sched))


@pytest.mark.parametrize("batch", [3])
def test_vmaps_over_keys(batch):
    keys = jax.random.split(jax.random.key(1), batch)
    run = jax.jit(jax.vmap(lambda k: mpc.run_scheduled_episode(TASK, CONFIG, k, TASK.reset(), STEPS, choose)))
    result = run(keys)
    assert result.info.T.shape == (batch, STEPS) and result.valid.shape == (batch, STEPS)
    assert np.all(np.isfinite(np.asarray(result.metrics.reward)))
    # different keys, different sigma_max choices
    assert len({float(s) for s in np.asarray(result.info.sigma_max)[:, 0]}) == batch

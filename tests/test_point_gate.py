"""The point-mass gate task: dynamics, crossings, the protocols, and a scheduler trained on it."""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd import methods, mpc, sampler
from alpmbd.adaptive import ppo
from alpmbd.adaptive.env import SchedulerEnv
from alpmbd.adaptive.policy import PolicyConfig, SchedulerPolicy
from alpmbd.adaptive.spaces import ACEMSpace, ALPSpace
from alpmbd.experiments import common
from alpmbd.schedules import LPSchedule
from alpmbd.tasks import base
from alpmbd.tasks.point_gate import PointGateMetrics, PointGateTask
from alpmbd.validation import InputError

TASK = PointGateTask()


def test_it_is_a_schedulable_task_and_its_scale_fits_its_observation():
    assert isinstance(TASK, base.MPCTask) and isinstance(TASK, base.SchedulableTask)
    config = PolicyConfig.for_task(TASK)
    assert config.obs_dim == 5 and config.critic_extra_dim == 1


def test_crossing_through_the_gate_pays_the_bonus_and_into_the_wall_the_penalty():
    # x 2.9 -> 3.05 at v_ref (no speed error, no effort): crosses at 2/3 of the step
    gate = math.sin(TASK.omega * TASK.dt * (2.0 / 3.0))
    for y, passed in ((gate - 0.2, True), (gate + 0.3, False)):
        state = TASK.reset(pos=(2.9, y), vel=(TASK.v_ref, 0.0))
        new, m = TASK.step(state, jnp.zeros(2))
        assert bool(m.passed) == passed and bool(m.hit) == (not passed)
        assert float(m.reward) == pytest.approx(TASK.pass_bonus if passed else -TASK.hit_penalty, abs=1e-5)
        assert bool(new.done) and bool(new.passed) == passed
        # a finished episode stays as it is and scores 0
        again, m2 = TASK.step(new, jnp.ones(2))
        np.testing.assert_array_equal(np.asarray(again.pos), np.asarray(new.pos))
        assert float(m2.reward) == 0.0 and int(again.t) == 1


def test_planning_reward_is_the_mean_of_the_step_rewards():
    key = jax.random.PRNGKey(0)
    state = TASK.reset(pos=(1.8, 0.4), vel=(1.2, 0.1), phase=0.7)
    U = jax.random.uniform(key, (10, 2), minval=-1.0, maxval=1.0)
    rewards, s = [], state
    for h in range(10):
        s, m = TASK.step(s, U[h])
        rewards.append(float(m.reward))
    assert bool(s.done), "the sequence should reach the wall within the horizon"
    assert float(TASK.plan_reward(state)(U[None])[0]) == pytest.approx(np.mean(rewards), abs=1e-5)


def test_mpc_passes_the_gate_and_more_levels_help():
    """Receding-horizon LP-MBD over 256 random starts: T = 12 scores clearly above T = 2.

    Measured over key seeds 1-5: T = 12 beat T = 2 by 0.44-0.96 per episode, and at least
    78% of the episodes passed the gate with either.
    """
    config = mpc.MPCConfig(horizon=10, sampler=sampler.SamplerConfig(num_samples=16))

    def episode(key, T):
        start = TASK.random_start(jax.random.key_data(key))
        return mpc.run_episode(TASK, config, key, start, TASK.max_steps, T, LPSchedule(jnp.float32(1.0)))

    run = jax.jit(jax.vmap(episode, in_axes=(0, None)))
    keys = jax.random.split(jax.random.key(1), 256)
    scores = {}
    for T in (2, 12):
        ep = run(keys, T)
        assert isinstance(ep.metrics, PointGateMetrics)
        scores[T] = float(jnp.sum(ep.metrics.reward * ep.valid, axis=1).mean())
        assert float(jnp.mean(jnp.any(ep.metrics.passed, axis=1))) > 0.7
    assert scores[12] > scores[2] + 0.2, scores


def test_the_same_env_and_ppo_train_a_scheduler_on_it():
    """PPO (the vehicle's code, unchanged) with a strong compute penalty on the gate task.

    Measured (seeds 0-3, this config): the fixed-key evaluation's mean augmented reward per
    step rose by 0.195-0.248 and its mean T fell by 0.9-1.9; the asserted margins are about
    half of the smallest of those.
    """
    space = ALPSpace(T_min=2, T_max=8, sigma_init=1.0)
    mpc_config = mpc.MPCConfig(horizon=10, sampler=sampler.SamplerConfig(num_samples=16))
    env = SchedulerEnv(TASK, mpc_config, space, w_T=1.0)
    policy = SchedulerPolicy(space, PolicyConfig.for_task(TASK, hidden=(32, 32)))
    config = ppo.PPOConfig(num_envs=8, num_steps=16, iterations=8, minibatches=4, epochs=4, learning_rate=1e-2)
    state = ppo.init_state(env, policy, config)
    evaluate = jax.jit(lambda p: ppo.evaluate_policy(env, policy, p, jax.random.PRNGKey(7), 8, 48))
    r0, _, T0 = (float(x) for x in evaluate(state.params))
    seen = []
    state = ppo.train(env, policy, config, state=state, on_iteration=lambda s, m: seen.append(m.task_metrics_sum))
    assert len(seen) == config.iterations and all(isinstance(m, PointGateMetrics) for m in seen)
    r1, _, T1 = (float(x) for x in evaluate(state.params))
    assert r1 > r0 + 0.1, (r0, r1)
    assert T1 < T0 - 0.5, (T0, T1)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: PointGateTask(dt=0.0), "dt must be finite and > 0, got 0"),
        (lambda: PointGateTask(start_x=3.0), "start_x must lie in [0, wall_x=3.0), got 3.0"),
        (lambda: PointGateTask(hit_penalty=-1.0), "hit_penalty must be >= 0, got -1.0"),
        (lambda: TASK.reset(pos=(3.5, 0.0)), "start x must be < wall_x=3.0, got 3.5"),
    ],
)
def test_bad_input_fails_with_one_sentence(make, message):
    with pytest.raises(InputError) as err:
        make()
    assert message in str(err.value)


def test_the_common_drive_loop_runs_any_task_until_done():
    method = methods.lp_mbd(sigma_max=1.0, num_samples=16)
    controller = mpc.Controller(TASK, mpc.MPCConfig(horizon=10, sampler=method.config))

    def control(key, state, plan):
        return controller(key, state, plan, 8, method.schedule)

    def record(before, after, metrics, info):
        return {"x": float(after.pos[0]), "reward": float(metrics.reward), "T": int(info.T), "t": int(before.t)}

    plan = controller.initial_plan()
    arrays, final = common.drive(TASK, control, jax.random.key(0), TASK.max_steps, record, plan=plan)
    steps = int(final.t)
    assert bool(final.done) and 0 < steps < TASK.max_steps
    assert all(len(v) == steps for v in arrays.values())
    np.testing.assert_array_equal(arrays["t"], np.arange(steps))  # record sees the state before each step
    assert np.all(arrays["T"] == 8) and np.all(arrays["latency_ms"] > 0)
    assert arrays["x"][-1] >= TASK.wall_x > arrays["x"][-2]
    assert controller.trace_count == 1


def test_a_guard_in_the_training_env_counts_its_fallback_levels_in_the_compute_penalty():
    from alpmbd.adaptive.distributions import ScheduleAction
    from alpmbd.experiments.train_config import TrainConfig

    space = ALPSpace(T_min=2, T_max=8, sigma_init=1.0)
    mpc_config = mpc.MPCConfig(horizon=10, sampler=sampler.SamplerConfig(num_samples=16))
    action = ScheduleAction(jnp.int32(2), jnp.zeros((1,), jnp.float32))  # T = 4
    plain, never, always = (
        SchedulerEnv(TASK, mpc_config, space, w_T=1.0, guard=g)
        for g in (None, mpc.Guard(-1e9, 3, LPSchedule(0.5)), mpc.Guard(1e9, 3, LPSchedule(0.5)))
    )
    state = plain.reset(jax.random.key_data(jax.random.key(3)))
    _, t_plain = plain.step(state, action)
    _, t_never = never.step(state, action)
    _, t_always = always.step(state, action)
    assert int(t_plain.T) == 4
    # a guard that does not fire changes nothing; one that fires pays for T + 3 levels over T_max = 8
    assert float(t_never.reward) == float(t_plain.reward)
    assert float(t_plain.task_reward - t_plain.reward) == pytest.approx(4 / 8, rel=1e-6)
    assert float(t_always.task_reward - t_always.reward) == pytest.approx(7 / 8, rel=1e-6)
    # the training config builds the env with evaluate's guard, and refuses a bad one in one sentence
    env, _ = TrainConfig(task="point-gate", guard=True, guard_T=5, guard_sigma_max=0.4).build()
    assert env.guard == mpc.Guard(-1.5, 5, LPSchedule(0.4))
    assert TrainConfig(task="point-gate").build()[0].guard is None
    with pytest.raises(InputError, match="the guard's T must be an integer >= 2, got 1"):
        TrainConfig(task="point-gate", guard=True, guard_T=1)
    round_trip = TrainConfig.from_dict(TrainConfig(task="point-gate", guard=True).to_dict())
    assert round_trip.training_guard() == mpc.Guard(-1.5, 25, LPSchedule(0.8))


def test_an_acem_step_is_the_fixed_cem_solve_at_the_chosen_T_and_std(tmp_path):
    """Adaptive CEM (``--scheduler acem``): the training env, and a saved policy loaded for evaluate, solve with
    CEM's elites at the action's ``T`` and std; the same action under ALP's space is another (LP-MBD) solve."""
    from alpmbd.adaptive import policy_io
    from alpmbd.adaptive.distributions import ScheduleAction
    from alpmbd.evaluation import task_evaluation
    from alpmbd.experiments.train_config import TrainConfig
    from alpmbd.schedules import ConstantSchedule

    options = dict(task="point-gate", T_min=2, T_max=8, sigma_init=0.3, sigma_low=0.1, sigma_high=1.0)
    options |= dict(num_samples=16, horizon=10)
    env, policy = TrainConfig(scheduler="acem", **options).build()
    lp_env, _ = TrainConfig(scheduler="alp", **options).build()
    action = ScheduleAction(jnp.int32(2), jnp.zeros((1,), jnp.float32))  # T = 4, sigma = sqrt(0.1 * 1.0)
    state = env.reset(jax.random.key_data(jax.random.key(3)))
    _, step = env.step(state, action)
    _, lp_step = lp_env.step(state, action)
    assert int(step.T) == 4 and float(step.sigma_max) == pytest.approx(math.sqrt(0.1), rel=1e-5)

    cem = methods.cem(sigma=float(step.sigma_max), num_samples=16, temperature=env.mpc_config.sampler.temperature)
    fixed = mpc.MPCConfig(horizon=10, sampler=cem.config)
    k_solve = jax.random.split(state.key, 3)[0]
    u, _, _ = mpc.plan_step(TASK, fixed, k_solve, state.task_state, state.plan, 4, ConstantSchedule(step.sigma_max))
    _, metrics = TASK.step(state.task_state, u)
    assert float(step.task_reward) == float(metrics.reward) != float(lp_step.task_reward)

    policy_io.save_policy(tmp_path, policy, policy.init(jax.random.PRNGKey(0)), {"task": "point-gate"})
    loaded = task_evaluation.load_task_policy(tmp_path, "point-gate", 16, 0.1)
    assert loaded.label == "ACEM" and loaded.sampler == dataclasses.replace(cem.config, temperature=0.1)
    described = loaded.describe()  # what an evaluation's summary.json records of the policy
    assert (described["scheduler"], described["T_range"]) == ("acem", [2, 8]) and described["task"] == "point-gate"
    with pytest.raises(InputError, match=r"elite_fraction must lie in \(0, 1\], got 0"):
        ACEMSpace(elite_fraction=0.0)

"""The adaptive scheduler: distributions, action spaces, networks, checkpoints, PPO."""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd import mpc, sampler
from alpmbd.adaptive import checkpoint, policy_io, ppo
from alpmbd.adaptive import distributions as D
from alpmbd.adaptive.controller import AdaptiveController
from alpmbd.adaptive.env import SchedulerEnv
from alpmbd.adaptive.policy import PolicyConfig, SchedulerPolicy
from alpmbd.adaptive.spaces import ALPSpace, AVPSpace
from alpmbd.experiments import train_scheduler as ts
from alpmbd.schedules import LPSchedule, VPSchedule
from alpmbd.tasks import vehicle
from alpmbd.validation import InputError


# -- distributions against hand computations ---------------------------------------------
def test_categorical_log_prob_and_entropy_by_hand():
    logits = jnp.asarray([0.0, 1.0, 2.0])
    p = np.exp([0.0, 1.0, 2.0]) / np.exp([0.0, 1.0, 2.0]).sum()
    assert float(D.categorical_log_prob(logits, jnp.int32(2))) == pytest.approx(math.log(p[2]), rel=1e-6)
    assert float(D.categorical_entropy(logits)) == pytest.approx(-(p * np.log(p)).sum(), rel=1e-6)
    assert float(D.categorical_entropy(jnp.zeros(29))) == pytest.approx(math.log(29), rel=1e-6)


def test_normal_log_prob_and_entropy_by_hand():
    x, mean, log_std = jnp.asarray([1.0, -0.5]), jnp.asarray([0.5, 0.0]), jnp.log(jnp.asarray([2.0, 0.5]))
    by_hand = sum(
        -0.5 * ((xi - mi) / si) ** 2 - math.log(si) - 0.5 * math.log(2 * math.pi)
        for xi, mi, si in ((1.0, 0.5, 2.0), (-0.5, 0.0, 0.5))
    )
    assert float(D.normal_log_prob(x, mean, log_std)) == pytest.approx(by_hand, rel=1e-6)
    by_hand_h = sum(0.5 * math.log(2 * math.pi * math.e * s * s) for s in (2.0, 0.5))
    assert float(D.normal_entropy(log_std)) == pytest.approx(by_hand_h, rel=1e-6)


def test_joint_log_prob_is_the_sum_and_sampling_matches_the_distribution():
    dist = D.ScheduleDist(jnp.log(jnp.asarray([0.2, 0.5, 0.3])), jnp.asarray([1.8]), jnp.log(jnp.asarray([0.3])))
    a = D.ScheduleAction(jnp.int32(1), jnp.asarray([2.1]))
    expect = math.log(0.5) + (-0.5 * 1.0 - math.log(0.3) - 0.5 * math.log(2 * math.pi))
    assert float(D.log_prob(dist, a)) == pytest.approx(expect, rel=1e-5)
    batch = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (40_000,) + x.shape), dist)
    s = D.sample(jax.random.key(0), batch)
    freq = np.bincount(np.asarray(s.t_index), minlength=3) / 40_000
    np.testing.assert_allclose(freq, [0.2, 0.5, 0.3], atol=0.01)
    assert float(jnp.mean(s.z)) == pytest.approx(1.8, abs=0.01)
    assert float(jnp.std(s.z)) == pytest.approx(0.3, abs=0.01)
    m = D.mode(dist)
    assert int(m.t_index) == 1 and float(m.z[0]) == pytest.approx(1.8)


# -- action spaces ------------------------------------------------------------------------
def test_alp_space_maps_and_counts_clipping():
    space = ALPSpace(T_min=3, T_max=20, sigma_low=0.1, sigma_high=2.5, sigma_param="clip")
    T, sched, clipped = space.to_schedule(D.ScheduleAction(jnp.int32(4), jnp.asarray([1.2])))
    assert int(T) == 7 and isinstance(sched, LPSchedule) and float(sched.sigma_max) == pytest.approx(1.2)
    assert int(clipped) == 0
    for z, applied in ((-0.4, 0.1), (9.0, 2.5), (float("nan"), 0.1)):
        _, sched, clipped = space.to_schedule(D.ScheduleAction(jnp.int32(0), jnp.asarray([z])))
        assert float(sched.sigma_max) == pytest.approx(applied) and int(clipped) == 1
    assert space.num_T == 18


def test_avp_space_uses_log_betas():
    space = AVPSpace(T_min=2, T_max=10)
    z = jnp.log(jnp.asarray([2.8e-5, 0.361]))
    T, sched, clipped = space.to_schedule(D.ScheduleAction(jnp.int32(1), z))
    assert int(T) == 3 and isinstance(sched, VPSchedule) and int(clipped) == 0
    assert float(sched.beta0) == pytest.approx(2.8e-5, rel=1e-4) and float(sched.beta1) == pytest.approx(
        0.361, rel=1e-4
    )
    _, sched, clipped = space.to_schedule(D.ScheduleAction(jnp.int32(0), jnp.asarray([0.5, -30.0])))
    assert int(clipped) == 2 and float(sched.beta0) == pytest.approx(0.9) and float(sched.beta1) == pytest.approx(1e-6)


@pytest.mark.parametrize(
    "kwargs, word",
    [({"T_min": 1}, "T_min"), ({"T_min": 5, "T_max": 4}, "T_max"), ({"sigma_low": 0.0}, "sigma_low")],
)
def test_bad_space_fails_with_one_sentence(kwargs, word):
    with pytest.raises(InputError, match=word):
        ALPSpace(**kwargs)


def test_initial_policy_is_near_uniform_T_and_the_default_sigma():
    space = ALPSpace(sigma_param="clip")  # z is sigma_max itself; the squash: tests/test_squash.py
    policy = SchedulerPolicy(space, PolicyConfig.for_task(vehicle.make_task("s")))
    params = policy.init(jax.random.PRNGKey(0))
    d = policy.dist(params, jnp.asarray([0.3, -0.1, 0.2, 8.0, 1.0]))
    np.testing.assert_allclose(np.asarray(jax.nn.softmax(d.logits)), 1 / space.num_T, rtol=0.1)
    assert float(d.mean[0]) == pytest.approx(space.sigma_init, abs=0.05)
    assert float(jnp.exp(d.log_std[0])) == pytest.approx(space.sigma_init_std, rel=1e-5)


# -- checkpoints --------------------------------------------------------------------------
def test_checkpoint_round_trip_is_exact_and_bad_files_fail(tmp_path):
    tree = {"a": jnp.arange(5.0), "b": (jnp.int32(3), jnp.asarray([[True, False]])), "c": jax.random.PRNGKey(4)}
    checkpoint.save_pytree(tmp_path / "x.npz", tree)
    back = checkpoint.load_pytree(tmp_path / "x.npz", tree)
    for u, v in zip(jax.tree_util.tree_leaves(tree), jax.tree_util.tree_leaves(back), strict=True):
        np.testing.assert_array_equal(np.asarray(u), np.asarray(v))
        assert np.asarray(u).dtype == np.asarray(v).dtype
    with pytest.raises(InputError, match="does not exist"):
        checkpoint.load_pytree(tmp_path / "missing.npz", tree)
    with pytest.raises(InputError, match="another config"):
        checkpoint.load_pytree(tmp_path / "x.npz", {"a": jnp.arange(6.0), "b": tree["b"], "c": tree["c"]})
    with pytest.raises(InputError, match="another config"):
        checkpoint.load_pytree(tmp_path / "x.npz", {"a": tree["a"]})
    data = (tmp_path / "x.npz").read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match="unreadable or truncated"):
        checkpoint.load_pytree(tmp_path / "cut.npz", tree)


def test_policy_files_round_trip_and_reject_another_kind(tmp_path):
    policy = SchedulerPolicy(ALPSpace(T_max=12), PolicyConfig(hidden=(8,), obs_scale=vehicle.OBSERVATION_SCALE))
    params = policy.init(jax.random.PRNGKey(1))
    policy_io.save_policy(tmp_path / "p", policy, params, {"seed": 1})
    back, params2, meta = policy_io.load_policy(tmp_path / "p")
    assert back == policy and meta["seed"] == 1
    obs = jnp.asarray([0.1, 0.2, 0.3, 4.0, 5.0])
    np.testing.assert_array_equal(
        np.asarray(policy.dist(params, obs).logits), np.asarray(back.dist(params2, obs).logits)
    )
    with pytest.raises(InputError, match="expected avp"):
        policy_io.load_policy(tmp_path / "p", expect_kind="avp")
    with pytest.raises(InputError, match="does not exist"):
        policy_io.load_policy(tmp_path / "nowhere")


# -- PPO ----------------------------------------------------------------------------------
def test_gae_matches_a_hand_computation():
    r = jnp.asarray([[1.0], [2.0], [3.0]])
    v = jnp.asarray([[0.5], [1.0], [1.5]])
    d = jnp.asarray([[False], [True], [False]])
    last = jnp.asarray([2.0])
    g, lam = 0.9, 0.8
    d2 = 3 + g * 2.0 - 1.5
    d1 = 2 + 0.0 - 1.0  # episode ended after step 1: no bootstrap
    d0 = 1 + g * 1.0 - 0.5
    a2, a1 = d2, d1
    a0 = d0 + g * lam * a1
    adv, ret = ppo.gae(r, v, d, last, g, lam)
    np.testing.assert_allclose(np.asarray(adv)[:, 0], [a0, a1, a2], rtol=1e-6)
    np.testing.assert_allclose(np.asarray(ret), np.asarray(adv + v), rtol=1e-6)


def _easy_setup(w_T: float):
    task = vehicle.make_task("s")
    space = ALPSpace(T_min=2, T_max=10)
    mpc_config = mpc.MPCConfig(horizon=20, sampler=sampler.SamplerConfig(num_samples=32))
    env = SchedulerEnv(task, mpc_config, space, w_T=w_T)
    return env, SchedulerPolicy(space, PolicyConfig.for_task(task, hidden=(32, 32)))


def test_env_cost_follows_the_sampled_T_and_penalty_is_applied():
    env, _ = _easy_setup(w_T=1.0)
    state = env.reset(jax.random.PRNGKey(0))
    step = jax.jit(env.step)
    for t_index in (0, 8):
        _, tr = step(state, D.ScheduleAction(jnp.int32(t_index), jnp.asarray([1.0])))
        T = 2 + t_index
        assert int(tr.T) == T
        assert float(tr.reward) == pytest.approx(float(tr.task_reward) - T / 10, abs=1e-6)


def test_tiny_ppo_improves_the_augmented_return():
    """Easy configuration: a strong compute penalty; PPO must learn to spend fewer levels."""
    env, policy = _easy_setup(w_T=1.0)
    config = ppo.PPOConfig(num_envs=4, num_steps=32, iterations=15, minibatches=4, epochs=8, learning_rate=1e-2)
    state = ppo.init_state(env, policy, config)
    evaluate = jax.jit(lambda p: ppo.evaluate_policy(env, policy, p, jax.random.PRNGKey(7), 4, 64))
    r0, _, T0 = (float(x) for x in evaluate(state.params))
    state = ppo.train(env, policy, config, state=state)
    r1, _, T1 = (float(x) for x in evaluate(state.params))
    assert int(state.iteration) == config.iterations
    assert T1 < T0 - 1.0, (T0, T1)
    assert r1 > r0 + 0.08, (r0, r1)


def _tiny_train_config(**kw) -> ts.TrainConfig:
    base = dict(
        T_max=6,
        train_tracks=4,
        num_samples=16,
        horizon=10,
        hidden=(8,),
        checkpoint_every=1,
        ppo=ppo.PPOConfig(num_envs=2, num_steps=8, iterations=4, minibatches=2, epochs=2),
    )
    base.update(kw)
    return ts.TrainConfig(**base)


def test_resume_reproduces_an_uninterrupted_run_bit_for_bit(tmp_path):
    config = _tiny_train_config()
    full, rows_full = ts.train(config, tmp_path / "full", progress=False)
    part, _ = ts.train(config, tmp_path / "split", progress=False, stop_after=2)
    assert int(part.iteration) == 2
    resumed, rows = ts.train(config, tmp_path / "split", resume=True, progress=False)
    assert int(resumed.iteration) == 4
    for u, v in zip(jax.tree_util.tree_leaves(full), jax.tree_util.tree_leaves(resumed), strict=True):
        np.testing.assert_array_equal(np.asarray(u), np.asarray(v))
    strip = [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]
    assert strip == [{k: v for k, v in r.items() if k != "wall_s"} for r in rows_full]

    def columns_but_wall(path):  # the file, byte for byte, without the wall-clock column
        return [line.split(",")[:2] + line.split(",")[3:] for line in path.read_text().splitlines()]

    assert columns_but_wall(tmp_path / "split" / "curve.csv") == columns_but_wall(tmp_path / "full" / "curve.csv")
    for name in ("config.json", "checkpoint.npz", "curve.csv", "curve.png", "policy.npz", "policy.json"):
        assert (tmp_path / "split" / name).is_file()
    policy, params, meta = policy_io.load_policy(tmp_path / "split")
    assert meta["iteration"] == 4 and meta["train_config"]["T_max"] == 6
    with pytest.raises(InputError, match="already holds a training run"):
        ts.train(config, tmp_path / "full", progress=False)


def test_sequential_env_solves_give_the_vmapped_steps_to_float32_rounding_and_old_configs_keep_vmap():
    # PPO's env_solves: each environment's solve for its own T (lax.map) instead of all to the largest T (vmap);
    # the same steps to float32 rounding (a vmapped solve's batched kernels add in another order; measured on a
    # tiny PPO iteration: poses 5e-7 m apart, warm-start plans 8e-6, parameters 1.2e-7, the same actions)
    from alpmbd.adaptive.distributions import ScheduleAction

    env, _ = _tiny_train_config().build()
    states = jax.vmap(env.reset)(jax.random.split(jax.random.key(5), 3))
    actions = ScheduleAction(jnp.asarray([0, 4, 2], jnp.int32), jnp.asarray([[0.2], [-0.3], [0.0]], jnp.float32))
    side_by_side = jax.jit(jax.vmap(env.step))(states, actions)
    in_turn = jax.jit(lambda s, a: jax.lax.map(lambda pair: env.step(*pair), (s, a)))(states, actions)
    assert np.asarray(in_turn[1].T).tolist() == np.asarray(side_by_side[1].T).tolist() == [2, 6, 4]

    def plain(x):  # key arrays as their words
        return jax.random.key_data(x) if jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key) else x

    for u, v in zip(jax.tree_util.tree_leaves(in_turn), jax.tree_util.tree_leaves(side_by_side), strict=True):
        np.testing.assert_allclose(np.asarray(plain(u), float), np.asarray(plain(v), float), rtol=1e-5, atol=1e-5)
    assert ppo.PPOConfig().env_solves == "sequential"
    old = _tiny_train_config().to_dict()
    del old["ppo"]["env_solves"]  # a config.json written before the field
    assert ts.TrainConfig.from_dict(old).ppo.env_solves == "vmap"
    with pytest.raises(InputError, match="env_solves must be one of sequential, vmap; got 'pmap'."):
        ppo.PPOConfig(env_solves="pmap")


def test_resume_from_a_bad_checkpoint_fails_and_overwrites_nothing(tmp_path):
    config = _tiny_train_config(ppo=ppo.PPOConfig(num_envs=2, num_steps=8, iterations=1, minibatches=2, epochs=1))
    ts.train(config, tmp_path / "r", progress=False)
    path = tmp_path / "r" / "checkpoint.npz"
    data = path.read_bytes()
    path.write_bytes(data[:100])
    before = {p.name: p.read_bytes() for p in (tmp_path / "r").iterdir()}
    with pytest.raises(InputError, match="truncated"):
        ts.train(config, tmp_path / "r", resume=True, progress=False)
    assert {p.name: p.read_bytes() for p in (tmp_path / "r").iterdir()} == before
    other = dataclasses.replace(config, hidden=(4,))
    (tmp_path / "r" / "checkpoint.npz").write_bytes(data)
    checkpoint.save_json(tmp_path / "r" / "config.json", other.to_dict())
    with pytest.raises(InputError, match="another config"):
        ts.train(config, tmp_path / "r", resume=True, progress=False)


def test_adaptive_controller_runs_policy_and_solve_in_one_compile():
    task = vehicle.make_task("s")
    space = ALPSpace(T_min=2, T_max=8)
    policy = SchedulerPolicy(space, PolicyConfig.for_task(task, hidden=(8,)))
    params = policy.init(jax.random.PRNGKey(0))
    ctrl = AdaptiveController(
        task, mpc.MPCConfig(horizon=10, sampler=sampler.SamplerConfig(num_samples=16)), policy, params
    )
    state, plan = task.reset(), ctrl.initial_plan()
    for t in range(3):
        u, plan, info = ctrl(jax.random.key(t), state, plan)
        state, _ = task.step(state, u)
        assert 2 <= int(info.T) <= 8 and int(info.num_clipped) == 0
        assert float(info.sigma_max) == pytest.approx(float(info.params[0]), rel=1e-5)
    assert ctrl.trace_count == 1


def test_avp_scheduler_trains_with_the_same_loop(tmp_path):
    config = _tiny_train_config(
        scheduler="avp", ppo=ppo.PPOConfig(num_envs=2, num_steps=8, iterations=2, minibatches=2, epochs=1)
    )
    state, rows = ts.train(config, tmp_path / "avp", progress=False)
    assert len(rows) == 2 and all(2 <= r["T"] <= 6 for r in rows)
    policy, params, _ = policy_io.load_policy(tmp_path / "avp", expect_kind="avp")
    d = policy.dist(params, jnp.zeros(5))
    assert d.mean.shape == (2,) and d.logits.shape == (5,)
    T, schedule, _ = policy.space.to_schedule(D.mode(d))
    assert isinstance(schedule, VPSchedule) and 2 <= int(T) <= 6


def test_random_training_starts_lie_on_the_track_with_the_right_piece():
    start = vehicle.StartDistribution(lateral=0.3, span=0.7, speed_min=0.2)
    task = vehicle.make_task("s", start_distribution=start)
    env = SchedulerEnv(task, mpc.MPCConfig(horizon=10), ALPSpace())
    states = jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(0), 64))
    obs = jax.vmap(env.observe)(states)
    progress = np.asarray(states.task_state.progress)
    assert progress.min() < 3.0 and progress.max() > 20.0 and progress.max() <= 0.7 * task.track.length + 0.5
    assert np.all(np.abs(np.asarray(obs[:, 0])) <= 0.3 + 1e-4)  # lateral jitter only
    v = np.asarray(states.task_state.pose[:, 3])
    assert v.min() >= 0.2 * 3.0 - 1e-6 and v.max() <= 3.0 + 1e-6 and v.std() > 0.3
    with pytest.raises(InputError, match="start_span"):
        vehicle.StartDistribution(span=1.0)
    # the environment's start is the task's own random start, from the first half of the key
    key = jax.random.PRNGKey(3)
    direct = task.random_start(jax.random.split(key)[0])
    leaves = jax.tree_util.tree_leaves
    for u, w in zip(leaves(env.reset(key).task_state), leaves(direct), strict=True):
        np.testing.assert_array_equal(np.asarray(u), np.asarray(w))


def test_env_and_ppo_pass_the_tasks_metrics_through_untouched():
    env, policy = _easy_setup(w_T=0.0)
    state = env.reset(jax.random.PRNGKey(0))
    _, tr = jax.jit(env.step)(state, D.ScheduleAction(jnp.int32(3), jnp.asarray([1.8])))
    assert isinstance(tr.metrics, vehicle.StepMetrics)
    assert float(tr.metrics.reward) == float(tr.task_reward)
    config = ppo.PPOConfig(num_envs=2, num_steps=4, iterations=1, minibatches=2, epochs=1)
    _, m = jax.jit(ppo.make_iteration(env, policy, config))(ppo.init_state(env, policy, config))
    assert isinstance(m.task_metrics_sum, vehicle.StepMetrics)
    assert float(m.task_metrics_sum.reward) == pytest.approx(float(m.task_reward) * 8, rel=1e-5)
    assert 0 <= int(m.task_metrics_sum.collision) <= 8


def test_policy_config_follows_the_task_and_has_no_vehicle_default():
    config = PolicyConfig.for_task(vehicle.make_task("s"), hidden=(8,))
    assert config.obs_scale == vehicle.OBSERVATION_SCALE and config.critic_extra_dim == 2
    with pytest.raises(TypeError):
        PolicyConfig(hidden=(8,))  # the observation scale is the task's, never a default
    with pytest.raises(InputError, match="obs_scale must be finite and > 0"):
        PolicyConfig(obs_scale=(1.0, 0.0))


def test_train_run_is_the_training_command_and_its_options(tmp_path):
    import argparse

    config = _tiny_train_config(ppo=ppo.PPOConfig(num_envs=2, num_steps=8, iterations=2, minibatches=2, epochs=1))
    payload = ts.run(config, tmp_path / "t", progress=False, stop_after=1)
    assert payload["iteration"] == 1 and payload["env_steps"] == 16 and payload["config"] == config.to_dict()
    resumed = ts.run(ts.TrainConfig(), tmp_path / "t", progress=False, resume=True)
    assert resumed["iteration"] == 2 and resumed["config"]["T_max"] == 6
    text = ts.format_summary(resumed)
    assert text.startswith(f"trained 2 iterations into {tmp_path / 't'}") and "policy.npz" in text
    rows = ts.read_curve(tmp_path / "t" / "curve.csv")
    assert list(rows[0]) == list(ts.CURVE_FIELDS) and "collisions" in ts.CURVE_FIELDS
    assert ts.Config is ts.TrainConfig
    parser = argparse.ArgumentParser()
    ts.add_subcommand(parser.add_subparsers(dest="command"))
    args = vars(parser.parse_args(["train"]))
    args.pop("func")
    assert args == {
        "command": "train",
        "task": None,
        "task_options": None,
        "imports": None,
        "scheduler": None,
        "track": None,
        "train_tracks": None,
        "observation": None,
        "steps": None,
        "w_T": None,
        "sigma_init": None,
        "sigma_range": None,
        "temperature": None,
        "envs": None,
        "rollout": None,
        "seed": None,
        "seeds": None,
        "lr": None,
        "ent_coef": None,
        "gamma": None,
        "reward_scale": None,
        "guard": None,
        "guard_threshold": None,
        "guard_T": None,
        "guard_sigma_max": None,
        "resume": None,
        "executor": "local",
        "address": None,
        "cores_per_unit": 1,
        "quiet": False,
        "out": None,
    }


# -- the squashed sigma_max (ALPSpace(sigma_param="squash")) and the legacy clip ----------
def test_shipped_policy_loads_as_clip_with_unchanged_actions_and_squash_round_trips(tmp_path):
    policy, params, meta = policy_io.load_policy("alpmbd/policies/alp-s", expect_kind="alp")
    assert "sigma_param" not in meta["space"]  # written before the squash existed
    assert policy.space.sigma_param == "clip" and policy.space == ALPSpace(sigma_param="clip")
    obs = jnp.asarray([[0.0, 0.0, 0.0, 10.0, 10.0], [0.3, -0.1, 0.2, 2.0, 0.5], [-1.0, 0.4, -0.8, 0.5, -0.2]])
    d = policy.dist(params, obs)
    for action in (D.mode(d), D.sample(jax.random.key(0), d._replace(log_std=d.log_std + 1.0))):
        T, schedule, clipped = jax.vmap(policy.space.to_schedule)(action)
        z = action.z  # the pre-squash mapping, bit for bit
        np.testing.assert_array_equal(np.asarray(schedule.sigma_max), np.asarray(jnp.clip(z, 0.05, 3.0)[:, 0]))
        np.testing.assert_array_equal(np.asarray(clipped), np.asarray(((z < 0.05) | (z > 3.0))[:, 0]))
        np.testing.assert_array_equal(np.asarray(T), 2 + np.asarray(action.t_index))
    legacy = {k: v for k, v in policy_io.space_to_dict(ALPSpace()).items() if k != "sigma_param"}
    assert policy_io.space_from_dict(legacy).sigma_param == "clip"
    assert policy_io.space_from_dict(policy_io.space_to_dict(AVPSpace(T_max=9))) == AVPSpace(T_max=9)
    squashed = SchedulerPolicy(ALPSpace(T_max=12), PolicyConfig(hidden=(8,), obs_scale=vehicle.OBSERVATION_SCALE))
    policy_io.save_policy(tmp_path / "p", squashed, squashed.init(jax.random.PRNGKey(1)), {"seed": 1})
    assert checkpoint.load_json(tmp_path / "p" / "policy.json")["space"]["sigma_param"] == "squash"
    back, _, _ = policy_io.load_policy(tmp_path / "p")
    assert back == squashed and back.space.sigma_param == "squash"
    with pytest.raises(InputError, match="sigma_param must be one of squash, clip; got 'box'"):
        policy_io.space_from_dict({**legacy, "kind": "alp", "sigma_param": "box"})


def test_tiny_ppo_with_the_squash_clips_nothing_and_its_bonus_is_the_applied_entropy():
    from alpmbd.tasks.point_gate import PointGateTask

    task = PointGateTask()
    space = ALPSpace(T_min=2, T_max=6, sigma_init=1.0, sigma_init_std=3.0)  # wide in z: tanh saturates
    env = SchedulerEnv(task, mpc.MPCConfig(horizon=5, sampler=sampler.SamplerConfig(num_samples=8)), space)
    policy = SchedulerPolicy(space, PolicyConfig.for_task(task, hidden=(8,)))
    config = ppo.PPOConfig(num_envs=4, num_steps=8, iterations=2, minibatches=2, epochs=1)
    state = jax.jit(lambda: ppo.init_state(env, policy, config))()  # one compile beats eager dispatch
    seen = []
    state = ppo.train(env, policy, config, state=state, on_iteration=lambda s, m: seen.append(m))
    assert len(seen) == config.iterations
    for m in seen:
        assert int(m.num_clipped) == 0
        assert 0.05 <= float(m.sigma_max) <= 3.0 and 2.0 <= float(m.T) <= 6.0
        assert all(np.isfinite(float(x)) for x in (m.policy_loss, m.value_loss, m.entropy, m.approx_kl))
    # PPO's entropy is the space's (categorical + entropy of the applied sigma), not that of z
    obs = jax.random.normal(jax.random.key(1), (4, 5))
    d = policy.dist(state.params, obs)
    action = D.sample(jax.random.key(2), d)
    batch = ppo._Batch(
        obs,
        jnp.zeros((4, policy.config.critic_extra_dim)),
        action,
        D.log_prob(d, action),
        jnp.zeros(4),
        jnp.arange(4.0),
        jnp.zeros(4),
    )
    _, (_, _, ent, kl) = ppo.ppo_loss(policy, config, state.params, batch)
    assert float(ent) == pytest.approx(float(jnp.mean(space.entropy(d))), rel=1e-6)
    assert abs(float(ent) - float(jnp.mean(D.entropy(d)))) > 0.5 and abs(float(kl)) < 1e-6


def _gate_setup(iterations: int):
    from alpmbd.tasks.point_gate import PointGateTask

    task = PointGateTask()
    space = ALPSpace(T_min=2, T_max=4, sigma_init=1.0)
    env = SchedulerEnv(task, mpc.MPCConfig(horizon=5, sampler=sampler.SamplerConfig(num_samples=8)), space)
    policy = SchedulerPolicy(space, PolicyConfig.for_task(task, hidden=(8,)))
    config = ppo.PPOConfig(num_envs=2, num_steps=4, iterations=iterations, minibatches=2, epochs=1)
    return env, policy, config


def test_ppo_train_saves_on_schedule_and_a_resumed_run_equals_an_uninterrupted_one():
    env, policy, config = _gate_setup(iterations=3)
    saved = []
    whole = ppo.train(env, policy, config, save=lambda s: saved.append(int(s.iteration)), save_every=2)
    assert saved == [2, 3] and int(whole.iteration) == 3  # every 2 iterations, and after the last
    half = ppo.train(env, policy, config, until=1)
    assert int(half.iteration) == 1
    resumed = ppo.train(env, policy, config, state=half)
    for a, b in zip(jax.tree_util.tree_leaves(whole), jax.tree_util.tree_leaves(resumed), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_ppo_train_saves_what_ran_when_interrupted_and_re_raises():
    env, policy, config = _gate_setup(iterations=4)
    saved = []

    def stop_at_two(state, metrics):
        if int(state.iteration) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        ppo.train(
            env, policy, config, save=lambda s: saved.append(int(s.iteration)), save_every=3, on_iteration=stop_at_two
        )
    assert saved == [2]
    with pytest.raises(InputError, match="save_every"):
        ppo.train(env, policy, config, save_every=0)

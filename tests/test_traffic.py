"""Moving traffic (:mod:`alpmbd.tasks.traffic`): geometry, motion, batching, feasibility, JSON, observation, PPO."""

from __future__ import annotations

import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd import InputError, methods, mpc, sampler
from alpmbd.adaptive import ALPSpace, PolicyConfig, SchedulerEnv, SchedulerPolicy, ppo
from alpmbd.tasks import registry, traffic
from alpmbd.tasks.base import SchedulableTask
from alpmbd.tasks.traffic import observation, scenarios, vehicles
from alpmbd.tasks.traffic.task import TrafficTask

CAR = traffic.OtherVehicle


def _task(*cars: traffic.OtherVehicle, lanes: int = 2, **kw) -> TrafficTask:
    return TrafficTask(traffic.Scenario("hand", "overtake", lanes=lanes, vehicles=tuple(cars), **kw))


def _step_at(task: TrafficTask, pose, t: int = 0):
    """One step from ``pose`` at step ``t`` with the control that keeps heading and speed."""
    state = task.reset()._replace(pose=jnp.asarray(pose, jnp.float32), t=jnp.int32(t))
    return task.step(state, jnp.asarray([0.0, 0.0]))  # a = 0, w = 0 (the bounds are symmetric)


def test_it_is_a_schedulable_task_and_its_scale_fits_its_observation():
    task = _task(CAR(x=4.0, lane=0, v=1.5))
    assert isinstance(task, SchedulableTask)
    assert task.observation(task.reset()).shape == (traffic.OBS_DIM,) == (len(task.observation_scale),)


def test_collisions_with_moving_vehicles_against_hand_cases():
    # the ego (1.0 x 0.6) moves 0.3 m in one step at 3 m/s; a car 1.2 m ahead at rest is then 0.9 m ahead:
    # the footprints' half lengths sum to 1.0, so they overlap; a car in the next lane (1.2 m over) does not
    ahead = _task(CAR(x=1.2, lane=0, v=0.0))
    assert bool(_step_at(ahead, [0.0, 0.0, 0.0, 3.0])[1].collision)
    beside = _task(CAR(x=0.3, lane=1, v=3.0))
    assert not bool(_step_at(beside, [0.0, 0.0, 0.0, 3.0])[1].collision)
    # the same car at the ego's step 10 (t = 1.1 s) sits at x = 0.3 + 3.3 = 3.6; an ego at x = 3.3, y = 1.0
    # (drifted into its lane) overlaps it, at y = 0.4 it does not (0.8 m apart > 0.3 + 0.3)
    assert bool(_step_at(beside, [3.0, 1.0, 0.0, 3.0], t=10)[1].collision)
    assert not bool(_step_at(beside, [3.0, 0.4, 0.0, 3.0], t=10)[1].collision)
    # an oncoming car (v < 0) closes from both sides: 2.0 m ahead, -3 m/s: after the step 1.4 m apart, after
    # the step from 0.9 m ahead (the car at 0.9 - 0.3 = 0.6, the ego at 0.3): overlap
    oncoming = _task(CAR(x=0.9, lane=0, v=-3.0))
    assert bool(_step_at(oncoming, [0.0, 0.0, 0.0, 3.0])[1].collision)
    assert not bool(_step_at(_task(CAR(x=2.0, lane=0, v=-3.0)), [0.0, 0.0, 0.0, 3.0])[1].collision)
    # off the road: lane 0's outer edge is at y = -0.6; the ego's half width is 0.3
    road = _task()
    assert bool(_step_at(road, [0.0, -0.35, 0.0, 3.0])[1].offroad)
    assert not bool(_step_at(road, [0.0, -0.25, 0.0, 3.0])[1].offroad)
    assert float(_step_at(road, [0.0, -0.35, 0.0, 3.0])[1].reward) == pytest.approx(-100.0 - 0.3 * 0.35, rel=1e-6)


def test_true_motion_and_the_planners_constant_velocity_prediction():
    car = CAR(x=2.0, lane=1, v=2.0, to_lane=0, t_change=1.0, change_time=2.0)
    data = _task(car).reset().scenario
    x, y, vx, vy = (np.asarray(a)[0] for a in vehicles.true_state(data.vehicles, jnp.asarray([0.5, 2.0, 3.5])))
    np.testing.assert_allclose(x, [3.0, 6.0, 9.0], rtol=1e-6)
    np.testing.assert_allclose(y, [1.2, 0.6, 0.0], atol=1e-6)  # halfway at the middle of the change
    np.testing.assert_allclose(vy, [0.0, -1.2 * 1.5 / 2.0, 0.0], atol=1e-6)  # peak 6 u (1 - u) = 1.5
    # before the change starts the planner predicts a straight line: wrong by the time the change is under way
    ahead = jnp.asarray([0.5, 2.5])
    predicted = np.asarray(vehicles.predict_rows(data.vehicles, data.mask, jnp.float32(0.5), ahead))
    truth = np.asarray(vehicles.true_rows(data.vehicles, data.mask, 0.5 + ahead))
    np.testing.assert_allclose(predicted[0, 0], truth[0, 0], rtol=1e-6)  # x is right: constant speed
    assert predicted[1, 0, 0] == pytest.approx(truth[1, 0, 0]) and predicted[1, 0, 1] - truth[1, 0, 1] > 0.5
    # a car that keeps its lane is predicted exactly; padding rows sit far away with zero size
    assert predicted[0, 1, 0] == vehicles.FAR and predicted[2, 1, 0] == 0.0


def test_batched_scenarios_equal_unbatched_bit_for_bit():
    bank = traffic.scenario_set("val", 4)
    task = TrafficTask(bank[0])
    data = traffic.stack_scenarios(bank, task.params.max_vehicles, task.params.vehicle.dt)
    U = jax.random.uniform(jax.random.key(1), (8, 12, 2), minval=-1.0, maxval=1.0)
    u = jnp.asarray([0.3, -0.2])

    def one(d):
        state = task.reset(d)
        stepped, metrics = task.step(state, u)
        return task.plan_reward(stepped)(U), metrics.reward, task.observation(stepped)

    batched = jax.jit(jax.vmap(one))(data)
    for i, scenario in enumerate(bank):
        alone = jax.jit(one)(task.data(scenario))
        for b, a in zip(batched, alone, strict=True):
            np.testing.assert_array_equal(np.asarray(b[i]), np.asarray(a))


def test_the_feasibility_checker_fails_on_a_blocked_scenario_and_passes_every_generated_one():
    blocked = traffic.Scenario("blocked", "overtake", vehicles=(CAR(x=1.8, lane=0, v=0.0),))
    assert "is blocked: waiting behind in the ego's lane collides at t = " in traffic.check_feasible(blocked)
    overlapping = traffic.Scenario("start", "overtake", vehicles=(CAR(x=0.5, lane=0, v=3.0),))
    assert "overlaps the ego at the start" in traffic.check_feasible(overlapping)
    # a car far enough ahead to brake for (gap 3 m at 3 m/s, 2.5 m/s^2 needs 1.8 m): waiting works
    assert traffic.check_feasible(traffic.Scenario("ok", "overtake", vehicles=(CAR(x=4.0, lane=0, v=0.0),))) is None
    for name in ("train", "val", "ood"):
        bank = traffic.scenario_set(name, 8)
        assert [s.kind for s in bank] == list(traffic.KINDS) * 2
        assert all(traffic.check_feasible(s) is None for s in bank)
    assert traffic.scenario_set("val", 3) == traffic.scenario_set("val", 3)  # deterministic
    assert traffic.scenario_set("val", 4)[1].vehicles != traffic.scenario_set("test", 4)[1].vehicles
    # the fresh sealed sets: their own seeds (no scenario of test or ood again), ood2 from the shifted ranges
    assert traffic.scenario_set("test2", 4)[1].vehicles != traffic.scenario_set("test", 4)[1].vehicles
    assert traffic.scenario_set("test3", 4)[1].vehicles != traffic.scenario_set("test2", 4)[1].vehicles
    ood2 = traffic.scenario_set("ood2", 4)
    assert ood2[1].vehicles != traffic.scenario_set("ood", 4)[1].vehicles
    assert ood2 == tuple(
        dataclasses.replace(traffic.generate(60_000 + i, shifted=True), name=f"ood2-{i}") for i in range(4)
    )
    assert ood2 != tuple(dataclasses.replace(traffic.generate(60_000 + i), name=f"ood2-{i}") for i in range(4))


def test_the_json_format_round_trips_and_its_errors_are_one_sentence(tmp_path):
    scenario = traffic.scenario_set("val", 4)[3]  # a cut-in: every optional field in use
    path = tmp_path / "cut-in.json"
    traffic.save_scenario(scenario, path)
    assert traffic.load_scenario(path) == scenario
    payload = json.loads(path.read_text())
    cases = [
        ({**payload, "format": "x"}, "is not an alpmbd traffic scenario"),
        ({**payload, "version": 9}, "has version 9; this code reads 1"),
        ({**payload, "lanes": 4}, "lanes must be an integer in [1, 3], got 4"),
        ({**payload, "vehicles": [{"x": 1.0, "lane": 0}]}, "vehicle 0 must be an object with x, lane and v"),
        ({**payload, "vehicles": [{"x": 1.0, "lane": 0, "v": 1.0, "colour": "red"}]}, "unknown field 'colour'"),
        ({**payload, "vehicles": [{"x": 1.0, "lane": 2, "v": 1.0}]}, "vehicle 0 lane must be an integer in [0, 1]"),
        ({**payload, "ego": {"x": 0.0, "lane": 0, "v": float("nan")}}, "ego v must be a finite number"),
    ]
    for bad, message in cases:
        (tmp_path / "bad.json").write_text(json.dumps(bad))
        with pytest.raises(InputError) as err:
            traffic.load_scenario(tmp_path / "bad.json")
        assert message in str(err.value) and "\n" not in str(err.value)
    (tmp_path / "broken.json").write_text("{")
    with pytest.raises(InputError, match="is not valid JSON"):
        traffic.load_scenario(tmp_path / "broken.json")


def test_the_observation_holds_the_nearest_vehicles_per_lane_with_their_time_to_collision():
    # lane 0: a car 5 m ahead at 1 m/s (the ego at 3 m/s closes at 2 m/s over a 4 m gap: TTC 2 s) and one
    # 9 m ahead; lane 1: a car 3 m behind at 4 m/s (closing 1 m/s over 2 m: TTC 2 s); lane 2 does not exist
    task = _task(CAR(x=9.0, lane=0, v=1.0), CAR(x=5.0, lane=0, v=1.0), CAR(x=-3.0, lane=1, v=4.0))
    obs = np.asarray(task.observation(task.reset()))
    ego, lane0, lane1, lane2 = obs[:3], obs[3:10], obs[10:17], obs[17:24]
    np.testing.assert_allclose(ego, [0.0, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(lane0, [1.0, 5.0, -2.0, 2.0, -observation.NO_VEHICLE, 0.0, observation.TTC_CAP])
    np.testing.assert_allclose(lane1, [1.0, observation.NO_VEHICLE, 0.0, observation.TTC_CAP, -3.0, 1.0, 2.0])
    assert lane2[0] == 0.0 and lane2[1] == observation.NO_VEHICLE and lane2[4] == -observation.NO_VEHICLE


def test_lp_mbd_overtakes_a_slow_car_without_a_collision():
    """A slow car 4 m ahead at 1.2 m/s, the passing lane free: the planner passes it within the 12 s episode."""
    task = _task(CAR(x=4.0, lane=0, v=1.2))
    method = methods.lp_mbd(sigma_max=0.3, num_samples=64, temperature=traffic.TEMPERATURE)
    config = mpc.MPCConfig(horizon=30, sampler=method.config)
    result = jax.jit(lambda k: mpc.run_episode(task, config, k, task.reset(), 120, 9, method.schedule))(
        jax.random.key(0)
    )
    assert not bool(jnp.any(result.metrics.collision | result.metrics.offroad))
    assert float(jnp.max(result.metrics.d_lat)) > 0.6  # it went into the passing lane
    final = np.asarray(result.states.pose[-1])
    assert final[0] > 4.0 + 1.2 * 12.0 + 1.0 and abs(final[1]) < 0.3  # ahead of the slow car, back in its lane


def test_the_registry_builds_it_marks_the_sealed_sets_and_train_refuses_them():
    from alpmbd.evaluation import task_evaluation
    from alpmbd.experiments.train_config import TrainConfig

    task = registry.make_task("traffic", {"count": "4", "scenarios": "val"})
    assert isinstance(task, TrafficTask) and [s.name for s in task.train_scenarios] == [f"val-{i}" for i in range(4)]
    assert task.sealed_set is None and task_evaluation.sealed_notice(task) is None
    sealed = registry.make_task("traffic", {"count": "2", "scenarios": "ood"})
    assert sealed.sealed_set == "ood" and [s.name for s in sealed.train_scenarios] == ["ood-0", "ood-1"]
    assert "opens the sealed set ood" in task_evaluation.sealed_notice(sealed)
    with pytest.raises(InputError, match="test is a sealed set: train on train"):
        TrainConfig(task="traffic", task_options=(("scenarios", "test"),))
    assert registry.make_task("traffic", {"count": "1", "scenarios": "ood2"}).sealed_set == "ood2"
    with pytest.raises(InputError, match="test2 is a sealed set: train on train"):
        TrainConfig(task="traffic", task_options=(("scenarios", "test2"),))
    with pytest.raises(
        InputError, match="scenarios must be train, val, test, ood, test2, ood2, test3, ood3 or comma-separated .json"
    ):
        registry.make_task("traffic", {"scenarios": "everything"})


def test_ppo_learns_to_spend_less_compute_on_traffic():
    """PPO with a strong compute penalty on the traffic bank: the augmented reward rises and mean T falls.

    Measured (PPO seeds 0-3, this config): the fixed-key evaluation's mean augmented reward per step
    rose by 0.279-1.026 and its mean T fell by 1.29-2.54; the asserted margins are about half of the
    smallest of those.
    """
    bank = traffic.scenario_set("train", 8)
    short = tuple(dataclasses.replace(s, duration=3.0) for s in bank)
    task = TrafficTask(short[0], train_scenarios=short)
    space = ALPSpace(T_min=2, T_max=8, sigma_init=0.5)
    env = SchedulerEnv(task, mpc.MPCConfig(horizon=10, sampler=sampler.SamplerConfig(num_samples=16)), space, w_T=1.0)
    policy = SchedulerPolicy(space, PolicyConfig.for_task(task, hidden=(32, 32)))
    config = ppo.PPOConfig(num_envs=8, num_steps=16, iterations=8, minibatches=4, epochs=4, learning_rate=1e-2)
    state = ppo.init_state(env, policy, config)
    evaluate = jax.jit(lambda p: ppo.evaluate_policy(env, policy, p, jax.random.PRNGKey(7), 8, 30))
    r0, _, T0 = (float(x) for x in evaluate(state.params))
    state = ppo.train(env, policy, config, state=state)
    r1, _, T1 = (float(x) for x in evaluate(state.params))
    assert r1 > r0 + 0.14, (r0, r1)
    assert T1 < T0 - 0.6, (T0, T1)


def test_scenarios_with_too_many_vehicles_are_refused():
    crowded = traffic.Scenario("crowd", "overtake", vehicles=tuple(CAR(x=3.0 + 2 * i, lane=0, v=1.0) for i in range(7)))
    with pytest.raises(InputError, match="has 7 vehicles, more than the 6 allowed"):
        scenarios.scenario_data(crowded, 6, 0.1)


def test_train_and_evaluate_run_it_from_the_command_line(tmp_path, capsys):
    from alpmbd import cli

    run = str(tmp_path / "run")
    options = ["--task", "traffic", "--task-option", "count=4", "--sigma-range", "0.2,3.0", "--reward-scale", "0.05"]
    assert cli.main(["train", *options, "--envs", "2", "--rollout", "4", "--steps", "8", "--quiet", "--out", run]) == 0
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert (config["sigma_low"], config["sigma_high"], config["ppo"]["reward_scale"]) == (0.2, 3.0, 0.05)
    space = json.loads((tmp_path / "run" / "policy.json").read_text())["space"]
    assert (space["sigma_low"], space["sigma_high"]) == (0.2, 3.0)  # the policy applies sigma_max in [0.2, 3]
    assert cli.main(["train", "--resume", run, "--reward-scale", "1.0", "--quiet"]) == 2  # a resume keeps its config
    out = str(tmp_path / "eval")
    argv = ["evaluate", "--policy", run, "--task", "traffic", "--task-option", "scenarios=val"]
    assert cli.main([*argv, "--task-option", "count=4", "--episodes", "2", "--quiet", "--out", out]) == 0
    summary = json.loads((tmp_path / "eval" / "summary.json").read_text())
    assert summary["summary"]["episodes"] == 2 and "ALP-MBD on task traffic" in capsys.readouterr().out


def test_an_episode_is_recorded_and_drawn_as_a_gif(tmp_path):
    from PIL import Image

    from alpmbd.tasks.traffic import plots

    task = TrafficTask(dataclasses.replace(traffic.scenario_set("val", 2)[1], duration=1.0))
    method = methods.lp_mbd(sigma_max=0.3, num_samples=8, temperature=traffic.TEMPERATURE)
    controller = mpc.Controller(task, mpc.MPCConfig(horizon=6, sampler=method.config))
    step = lambda k, s, p: controller(k, s, p, 3, method.schedule)  # noqa: E731
    frames = plots.record_episode(task, step, controller.initial_plan(), jax.random.key(0))
    assert frames["pose"].shape == (11, 4) and frames["plan_xy"].shape == (10, 6, 2)
    assert frames["others"].shape == (11, 5, task.params.max_vehicles) and set(frames["T"]) == {3}
    np.testing.assert_allclose(frames["sigma_max"], 0.3, rtol=1e-6)
    path = plots.animate(frames, tmp_path / "episode.gif", every=5)
    with Image.open(path) as gif:
        assert gif.format == "GIF" and gif.n_frames == 2


def test_an_evaluation_drives_each_scenario_in_order_and_records_its_kind():
    from alpmbd.evaluation import task_evaluation
    from alpmbd.evaluation.episode_schedulers import fixed_scheduler

    task = registry.make_task("traffic", {"scenarios": "val", "count": "4"})
    short = TrafficTask(
        task.scenario, task.params, tuple(dataclasses.replace(s, duration=0.5) for s in task.train_scenarios)
    )
    result = task_evaluation.evaluate_task(short, fixed_scheduler("lp", 3, {}, 8), 6, 0, 5, 6, progress=False)
    episodes = result["episodes"]
    # 6 episodes over 4 scenarios: each once, then the first two again as the next repeat (seed 1)
    assert [(r["track_index"], r["seed"]) for r in episodes] == [(0, 0), (1, 0), (2, 0), (3, 0), (0, 1), (1, 1)]
    assert [r["tags"]["kind"] for r in episodes] == [0, 1, 2, 3, 0, 1]  # the val set's kinds, KINDS[i % 4]
    # episode 5 is scenario 1 driven with episode 5's keys: the same as driving that scenario alone
    _, keys = task_evaluation.episode_keys(0, 6)
    method = fixed_scheduler("lp", 3, {}, 8).method
    alone = mpc.run_scheduled_episode(
        short, mpc.MPCConfig(horizon=5, sampler=method.config), keys[5], short.indexed_start(jnp.int32(1)),
        short.max_steps, lambda s, k: (3, method.schedule),
    )  # fmt: skip
    assert float(jnp.sum(jnp.where(alone.valid, alone.metrics.reward, 0.0))) == pytest.approx(
        episodes[5]["reward"], rel=1e-5
    )


def test_the_oracle_and_best_of_k_evaluate_on_traffic_with_the_oracles_own_sigmas():
    from alpmbd import sampler
    from alpmbd.evaluation import lookahead_oracle, oracle, task_evaluation
    from alpmbd.experiments.evaluate_config import EvaluateConfig

    task = registry.make_task("traffic", {"scenarios": "val", "count": "2"})
    short = TrafficTask(
        task.scenario, task.params, tuple(dataclasses.replace(s, duration=0.5) for s in task.train_scenarios)
    )
    config = EvaluateConfig(oracle=True, oracle_outcome="lookahead", oracle_sigmas=(0.1, 0.3), task="traffic")
    made = config.scheduler()  # --oracle-sigmas reaches the oracle's grid
    assert isinstance(made, lookahead_oracle.LookaheadOracleScheduler) and made.describe()["sigmas"] == [0.1, 0.3]
    grid = lookahead_oracle.LookaheadGrid(Ts=(2, 3), sigmas=(0.1, 0.3), probes=1, segment=2, window=3)
    scheduler = lookahead_oracle.LookaheadOracleScheduler(grid, sampler.SamplerConfig(num_samples=8))
    result = task_evaluation.evaluate_task(short, scheduler, 2, 0, 4, 2, progress=False)
    assert [r["steps"] for r in result["episodes"]] == [5, 5]
    for r in result["episodes"]:  # choices at steps 0, 2, 4, each 0.1 or 0.3: the 5 steps sum to 0.5 + 0.2 k
        k = (5 * r["mean_sigma_max"] - 0.5) / 0.2
        assert abs(k - round(k)) < 1e-4 and 0 <= round(k) <= 5, r
        assert 2.0 <= r["mean_T"] <= 3.0
    best = oracle.best_of_scheduler("lp", 3, 2, {"sigma_max": 0.3}, 8, traffic.TEMPERATURE)
    out = task_evaluation.evaluate_task(short, best, 2, 0, 4, 2, progress=False)
    assert [r["mean_T"] for r in out["episodes"]] == [6.0, 6.0]  # k T: both solves count, as on the vehicle
    with pytest.raises(InputError, match="oracle sigma_max"):
        EvaluateConfig(oracle=True, oracle_sigmas=(0.1, -1.0), task="traffic")

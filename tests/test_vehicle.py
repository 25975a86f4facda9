"""The vehicle task and the receding-horizon controller."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd import InputError, methods, mpc, schedules
from alpmbd.experiments import common, vehicle_tracking
from alpmbd.tasks import vehicle

TASK = vehicle.make_task("s")


def test_closed_form_rollout_matches_the_euler_recursion():
    U = jax.random.uniform(jax.random.key(0), (3, 50, 2), minval=-1, maxval=1)
    pose0 = TASK.reset().pose
    got = np.asarray(TASK.rollout(pose0, U))
    phys = np.asarray(TASK.to_physical(U), np.float64)
    dt = TASK.params.dt
    for n in range(3):
        x, y, th, v = np.asarray(pose0, np.float64)
        for h in range(50):
            a, w = phys[n, h]
            x, y, th, v = x + v * np.cos(th) * dt, y + v * np.sin(th) * dt, th + w * dt, v + a * dt
            np.testing.assert_allclose(got[n, h], [x, y, th, v], atol=2e-4)


def test_step_agrees_with_the_rollout():
    state = TASK.reset()
    U = jax.random.uniform(jax.random.key(1), (1, 10, 2), minval=-1, maxval=1)
    poses = np.asarray(TASK.rollout(state.pose, U))[0]
    for h in range(10):
        state, _ = TASK.step(state, U[0, h])
        np.testing.assert_allclose(np.asarray(state.pose), poses[h], atol=1e-4)


def test_reward_gets_worse_off_the_track():
    rewards = []
    for offset in (0.0, 0.5, 1.0, 2.0):
        pose = jnp.asarray([2.0, offset, 0.0, TASK.params.v_ref])
        state, m = TASK.step(TASK.reset(pose), jnp.asarray([0.0, 0.0]))  # a = 0, w = 0
        rewards.append(float(m.reward))
    assert all(a > b for a, b in zip(rewards, rewards[1:], strict=False))
    assert rewards[0] > -0.01


def test_collision_with_the_obstacle_costs_w_col():
    o = TASK.track.obstacles[0]
    inside = TASK.collides(jnp.asarray([[o.cx, o.cy, 0.0, 3.0]]))
    far = TASK.collides(jnp.asarray([[o.cx + 3.0, o.cy, 0.0, 3.0]]))
    touching = TASK.collides(jnp.asarray([[o.cx + o.half_width + 0.45, o.cy, 0.0, 3.0]]))  # nose overlaps
    assert bool(inside[0]) and not bool(far[0]) and bool(touching[0])


@pytest.fixture(scope="module")
def episodes():
    out = {}
    for name in ("lp", "vp"):
        method = methods.make_method(name, num_samples=100)
        config = mpc.MPCConfig(horizon=50, sampler=method.config)
        run = jax.jit(
            jax.vmap(
                lambda k, m=method, c=config: mpc.run_episode(TASK, c, k, TASK.reset(), TASK.max_steps, 17, m.schedule)
            )
        )
        out[name] = run(jax.random.split(jax.random.key(0), 2))
    return out


@pytest.mark.parametrize("name", ["lp", "vp"])
def test_mbd_at_T17_finishes_the_s_track_without_collision(episodes, name):
    ep = episodes[name]
    valid = np.asarray(ep.valid)
    for seed in range(2):
        assert not np.asarray(ep.metrics.collision)[seed][valid[seed]].any()
        assert bool(np.asarray(ep.states.reached_goal)[seed][valid[seed]][-1])
        assert valid[seed].sum() < TASK.max_steps


def test_constant_control_scores_clearly_worse_than_mpc(episodes):
    def constant(u):
        state, total = TASK.reset(), 0.0
        step = jax.jit(TASK.step)
        for _ in range(TASK.max_steps):
            state, m = step(state, jnp.asarray(u))
            total += float(m.reward)
            if bool(state.done):
                break
        return total

    mpc_reward = float(np.asarray(episodes["lp"].metrics.reward)[0].sum())
    for u in ([0.0, 0.0], [0.0, 0.3]):
        assert constant(u) < 3 * mpc_reward  # rewards are negative: at least 3x worse


def test_per_step_path_reproduces_the_scanned_episode(episodes):
    method = methods.make_method("lp", num_samples=100)
    controller = mpc.Controller(TASK, mpc.MPCConfig(horizon=50, sampler=method.config))
    key = jax.random.split(jax.random.key(0), 2)[0]
    state, plan = TASK.reset(), controller.initial_plan()
    for t in range(5):
        u, plan, info = controller(jax.random.fold_in(key, t), state, plan, 17, method.schedule)
        state, _ = TASK.step(state, u)
        np.testing.assert_allclose(np.asarray(state.pose), np.asarray(episodes["lp"].states.pose)[0, t], atol=1e-4)
        assert int(info.T) == 17 and float(info.sigma_max) == pytest.approx(1.8)
    controller(jax.random.key(1), state, plan, 9, methods.lp_mbd(1.2).schedule)
    assert controller.trace_count == 1  # T and sigma_max changed, no recompile
    # checks run again whenever T, the schedule or the plan's shape change (only a repeat is cached)
    schedule = methods.lp_mbd(1.2).schedule
    controller(jax.random.key(2), state, plan, 9, schedule)
    with pytest.raises(InputError, match="T must be an integer >= 2, got 1"):
        controller(jax.random.key(3), state, plan, 1, schedule)
    with pytest.raises(InputError, match="sigma_max must be finite and > 0"):
        controller(jax.random.key(3), state, plan, 9, schedules.LPSchedule(0.0))
    with pytest.raises(InputError, match="plan must have shape"):
        controller(jax.random.key(3), state, plan[:10], 9, schedule)
    assert controller.trace_count == 1


def test_nonfinite_episode_is_reported_not_averaged():
    episode = {
        "rewards": np.asarray([-1.0, np.nan]),
        "d_lat": np.zeros(2),
        "collisions": np.zeros(2, bool),
        "latency_ms": np.ones(2),
        "reached_goal": False,
        "nonfinite": True,
        "steps": 2,
    }
    record = vehicle_tracking.summarize(episode)
    assert record["episode_reward"] is None and record["nonfinite"]
    assert common.mean_std([None, -3.0, -5.0]) == {"mean": -4.0, "std": 1.0, "n": 2}


def test_blown_up_state_ends_the_episode_as_nonfinite():
    state = TASK.reset(jnp.asarray([1.0, 0.0, 0.0, 3.0]))
    state = state._replace(pose=state.pose.at[3].set(jnp.inf))
    state, _ = TASK.step(state, jnp.zeros(2))
    assert bool(state.nonfinite) and bool(state.done)


@pytest.mark.parametrize(
    "make, message",
    [
        (
            lambda: vehicle.make_task("moon"),
            "track must be one of s, oval, eight, gen-<seed> or a path ending in .json; got 'moon'",
        ),
        (lambda: vehicle.VehicleParams(dt=0.0), "dt must be finite and > 0, got 0"),
        (lambda: vehicle.VehicleParams(accel_bounds=(1.0, -1.0)), "accel_bounds need low < high"),
        (lambda: TASK.reset(jnp.asarray([500.0, 0.0, 0.0, 1.0])), "initial pose [500.0, 0.0, 0.0, 1.0] is off the map"),
        (lambda: mpc.MPCConfig(horizon=0), "H (horizon) must be an integer >= 1, got 0"),
        (
            lambda: vehicle_tracking.VehicleRunConfig(method="pid"),
            "method must be one of cem, cem-ref, mppi, mppi-ref, vp, vp-ref, lp;",
        ),
    ],
)
def test_bad_input_fails_early(make, message):
    with pytest.raises(InputError) as err:
        make()
    assert message in str(err.value)


def test_vehicle_cli_writes_its_outputs(tmp_path, capsys):
    from alpmbd import cli

    assert cli.main(["vehicle", "--method", "cem", "--seeds", "1", "--T", "5", "--quiet", "--out", str(tmp_path)]) == 0
    import json

    payload = json.loads((tmp_path / "vehicle.json").read_text())
    assert payload["per_seed"][0]["reached_goal"]
    assert payload["per_seed"][0]["latency_median_ms"] > 0
    assert (tmp_path / "vehicle.png").stat().st_size > 10_000
    assert (tmp_path / "vehicle.gif").stat().st_size > 10_000
    assert cli.main(["vehicle", "--track", "moon", "--out", str(tmp_path / "x")]) == 2
    assert cli.main(["vehicle", "--T", "1", "--out", str(tmp_path / "x")]) == 2
    assert "T must be an integer >= 2, got 1." in capsys.readouterr().err


def test_vehicle_subcommand_options_and_the_method_registry():
    import argparse

    parser = argparse.ArgumentParser()
    vehicle_tracking.add_subcommand(parser.add_subparsers(dest="command"))
    args = vars(parser.parse_args(["vehicle"]))
    args.pop("func")
    assert args == {
        "command": "vehicle",
        "method": "lp",
        "track": "s",
        "T": 17,
        "sigma": None,  # the method parameters' flags: None, the registered default (below)
        "elite_fraction": None,
        "beta0": None,
        "beta1": None,
        "sigma_max": None,
        "seeds": 5,
        "samples": 100,
        "horizon": 50,
        "imports": None,
        "quiet": False,
        "out": None,
    }
    # no flag given: the run uses every parameter's registered default, as VehicleRunConfig's own defaults
    defaults = vehicle_tracking.VehicleRunConfig()
    assert (defaults.sigma_max, defaults.beta0, defaults.beta1, defaults.sigma) == (1.8, 1e-4, 1e-2, 0.3)
    assert {p.name: p.default for s in methods.METHOD_SPECS.values() if s.default_column for p in s.params} == {
        "sigma": 0.3,
        "elite_fraction": 0.1,
        "beta0": 1e-4,
        "beta1": 1e-2,
        "sigma_max": 1.8,
    }
    assert vehicle_tracking.Config is vehicle_tracking.VehicleRunConfig
    # every registered method builds through its spec with the config's own parameters
    for name in methods.method_names():
        method = vehicle_tracking.VehicleRunConfig(method=name, sigma_max=1.2, sigma=0.4).make_method()
        spec = methods.get_spec(name)
        own = spec.pick_params({"sigma_max": 1.2, "sigma": 0.4})
        assert method == spec.build(own, num_samples=100, temperature=vehicle.TEMPERATURE)
    assert float(vehicle_tracking.VehicleRunConfig(method="lp", sigma_max=1.2).make_method().schedule.sigma_max) == 1.2

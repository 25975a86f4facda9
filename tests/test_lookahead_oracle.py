"""The closed-loop look-ahead oracle: its probes are closed-loop runs, its choice the cheapest sufficient one, and
what it applies an episode's own solves (so a one-point grid drives the fixed schedule's very episode)."""

from __future__ import annotations

import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd import cli, methods, mpc, sampler, schedules, validation
from alpmbd.evaluation import batched_episodes, oracle
from alpmbd.evaluation import lookahead_oracle as la
from alpmbd.experiments import evaluate
from alpmbd.tasks import vehicle
from alpmbd.tasks.vehicle import track_files, tracks

H = 8
STEPS = 12
CONFIG = mpc.MPCConfig(horizon=H, sampler=sampler.SamplerConfig(num_samples=8, temperature=0.1))
ROAD = tracks.Track(
    name="road",
    start=(0.0, 0.0, 0.0),
    segments=((8.0, 0.0),),
    obstacles=(tracks.Obstacle(3.0, 0.2, 0.4, 0.4, 0.0),),
)


def _scheduled(task, T, sigma, key):
    choose = lambda state, k: (T, schedules.LPSchedule(sigma))  # noqa: E731
    return mpc.run_scheduled_episode(task, CONFIG, key, task.reset(), STEPS, choose)


def test_a_one_point_grid_drives_the_fixed_schedules_own_episode():
    task = vehicle.make_task(ROAD)
    key = jax.random.key(3)
    grid = la.LookaheadGrid(Ts=(4,), sigmas=(0.5,), probes=1, segment=5, window=7)
    got = jax.jit(lambda: la.lookahead_episode(task, CONFIG, grid, key, task.reset(), STEPS))()
    want = jax.jit(lambda: _scheduled(task, 4, 0.5, key))()
    np.testing.assert_array_equal(np.asarray(got.valid), np.asarray(want.valid))
    np.testing.assert_allclose(np.asarray(got.controls), np.asarray(want.controls), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(np.asarray(got.metrics.reward), np.asarray(want.metrics.reward), rtol=1e-5, atol=1e-6)
    assert np.all(np.asarray(got.info.T)[np.asarray(got.valid)] == 4)


def test_a_one_point_cem_grid_with_a_guard_drives_the_guarded_fixed_cems_own_episode():
    task = vehicle.make_task(ROAD)
    key = jax.random.key(6)
    cem = mpc.MPCConfig(horizon=H, sampler=methods.cem(num_samples=8, temperature=0.1).config)
    guard = mpc.Guard.lp(1e9, 3, 0.4)  # fires at every step: every solve is followed by the fallback's
    grid = la.LookaheadGrid(Ts=(4,), sigmas=(0.3,), probes=1, segment=5, window=7, schedule="constant")
    got = jax.jit(lambda: la.lookahead_episode(task, cem, grid, key, task.reset(), STEPS, guard))()
    choose = lambda state, k: (4, schedules.ConstantSchedule(0.3))  # noqa: E731
    want = jax.jit(lambda: mpc.run_scheduled_episode(task, cem, key, task.reset(), STEPS, choose, guard))()
    valid = np.asarray(got.valid)
    np.testing.assert_array_equal(valid, np.asarray(want.valid))
    np.testing.assert_allclose(np.asarray(got.controls), np.asarray(want.controls), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(np.asarray(got.metrics.reward), np.asarray(want.metrics.reward), rtol=1e-5, atol=1e-6)
    assert np.all(np.asarray(got.info.extra_T)[valid] == 3) and np.all(np.asarray(got.info.T)[valid] == 4)
    np.testing.assert_allclose(np.asarray(got.info.sigma_max)[valid], 0.3)
    # the fallback's plan was applied at some steps, so without the guard the episode is another one
    assert np.asarray(got.info.fallback)[valid].any()
    bare = jax.jit(lambda: la.lookahead_episode(task, cem, grid, key, task.reset(), STEPS))()
    assert not np.allclose(np.asarray(bare.controls), np.asarray(got.controls))
    assert np.all(np.asarray(bare.info.extra_T) == 0)


def test_evaluate_builds_the_guarded_cem_oracle_and_refuses_the_method_elsewhere():
    config = evaluate.EvaluateConfig(
        oracle=True, oracle_outcome="lookahead", oracle_method="cem", task="traffic", guard=True
    )
    made = config.scheduler()
    assert made.grid.schedule == "constant" and made.grid.sigmas == (methods.DEFAULT_BASELINE_SIGMA,)
    assert (made.sampler.weighting, made.sampler.adapt_std) == ("elite", True)
    d = made.describe()
    assert d["schedule"] == "constant" and d["weighting"] == "elite" and d["guard"]["T"] == made.guard.T
    lp = evaluate.EvaluateConfig(oracle=True, oracle_outcome="lookahead", task="traffic").scheduler()
    assert lp.guard is None and "schedule" not in lp.describe() and "guard" not in lp.describe()
    with pytest.raises(validation.InputError, match="--oracle-method cem applies to --oracle with --oracle-outcome"):
        evaluate.EvaluateConfig(oracle=True, oracle_method="cem", task="traffic")
    with pytest.raises(validation.InputError, match="oracle method"):
        evaluate.EvaluateConfig(oracle=True, oracle_outcome="lookahead", oracle_method="mppi", task="traffic")
    with pytest.raises(validation.InputError, match="not to the plan oracle"):
        evaluate.EvaluateConfig(oracle=True, task="traffic", guard=True)


def test_everything_suffices_at_a_loose_tolerance_so_the_cheapest_point_drives_every_segment():
    task = vehicle.make_task(ROAD)
    key = jax.random.key(4)
    grid = la.LookaheadGrid(Ts=(3, 9), sigmas=(0.3, 0.8), probes=1, segment=4, window=6, tolerance=0.999)
    got = jax.jit(lambda: la.lookahead_episode(task, CONFIG, grid, key, task.reset(), STEPS))()
    valid = np.asarray(got.valid)
    assert np.all(np.asarray(got.info.T)[valid] == 3)
    # at equal T the better outcome wins, which is one of the two sigmas per segment; the applied rows are
    # that point's own closed-loop steps with the episode's keys
    sigma0 = float(np.asarray(got.info.sigma_max)[0])
    assert sigma0 in (pytest.approx(0.3), pytest.approx(0.8))


def test_the_choice_is_the_cheapest_within_tolerance_of_the_probes_closed_loop_rewards():
    task = vehicle.make_task(ROAD)
    key, t0 = jax.random.key(5), jnp.int32(0)
    state, plan = task.reset(), jnp.zeros((H, 2), jnp.float32)
    grid = la.LookaheadGrid(Ts=(2, 6), sigmas=(0.3, 1.0), probes=2, segment=3, window=5, tolerance=0.05)
    outcome = np.asarray(jax.jit(lambda: la.segment_outcomes(task, CONFIG, grid, key, t0, state, plan))())
    # the probes by hand: ``window`` closed-loop steps per point and probe, the probes' keys shared by the points
    probe_keys = jax.random.split(jax.random.fold_in(jax.random.fold_in(key, la.LOOKAHEAD_PROBE_KEY), t0), 2)
    by_hand = []
    for T in grid.Ts:
        for sigma in grid.sigmas:
            sums = []
            for k in probe_keys:
                _, (_, _, metrics, _, _) = la.drive_steps(
                    task, CONFIG, k, t0, state, plan, grid.window, T, schedules.LPSchedule(sigma)
                )
                sums.append(float(jnp.sum(metrics.reward)))
            by_hand.append(np.mean(sums))
    np.testing.assert_allclose(outcome, by_hand, rtol=1e-4, atol=1e-4)
    T, sigma = jax.jit(lambda: la.lookahead_choice(task, CONFIG, grid, key, t0, state, plan))()
    cost = jnp.repeat(jnp.asarray(grid.Ts), 2)
    pick = int(oracle.cheapest_sufficient(cost, jnp.asarray(by_hand), grid.tolerance))
    assert int(T) == int(cost[pick]) and float(sigma) == pytest.approx([0.3, 1.0][pick % 2])


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"window": 10, "segment": 20}, "window"),
        ({"segment": 0}, "segment"),
        ({"tolerance": 1.0}, "tolerance"),
        ({"Ts": (5, 3)}, "increase"),
        ({"probes": 0}, "probes"),
    ],
)
def test_a_bad_grid_is_refused_in_one_sentence(kwargs, words):
    with pytest.raises(validation.InputError, match=words):
        la.LookaheadGrid(**kwargs)


def test_evaluate_runs_the_lookahead_oracle_and_counts_only_the_applied_levels(tmp_path):
    road = tmp_path / "road.json"
    track_files.save_track(ROAD, road)
    config = evaluate.EvaluateConfig(
        oracle=True,
        oracle_outcome="lookahead",
        oracle_tolerance=0.05,
        oracle_probes=1,
        oracle_segment=5,
        oracle_window=6,
        oracle_sigmas=(0.3,),  # a 2 x 1 grid: a third of the default 6 x 2 grid's compile time, the same code path
        oracle_Ts=(3, 9),
        tracks=str(road),
        num_samples=8,
        horizon=H,
        temperature=0.1,
        latency_calls=batched_episodes.MIN_LATENCY_CALLS,
    )
    summary = evaluate.run(config, tmp_path / "out", progress=False)
    s = summary["scheduler"]
    assert s["kind"] == "oracle" and s["outcome"] == "closed-loop look-ahead" and (s["segment"], s["window"]) == (5, 6)
    assert (s["Ts"], s["sigmas"]) == ([3, 9], [0.3])

    # the same episode by hand (episode (0, 0)'s key), its applied T per step the whole compute
    task = vehicle.make_task(ROAD)
    num_steps = int(task.step_limit(ROAD.length))
    key = jax.random.fold_in(jax.random.key(0), 0)
    episode = jax.jit(lambda: la.lookahead_episode(task, CONFIG, config.oracle_grid(), key, task.reset(), num_steps))()
    valid = np.asarray(episode.valid)
    assert summary["summary"]["mean_T"] == pytest.approx(float(np.mean(np.asarray(episode.info.T)[valid])))
    assert summary["summary"]["reward"]["mean"] == pytest.approx(
        float(np.sum(np.asarray(episode.metrics.reward)[valid])), rel=1e-4
    )
    assert set(summary["latency_ms"]) == {str(T) for T in np.unique(np.asarray(episode.info.T)[valid])}


def test_the_cli_refuses_an_unknown_oracle_outcome():
    with pytest.raises(validation.InputError, match="oracle outcome"):
        evaluate.EvaluateConfig(oracle=True, oracle_outcome="future")


@pytest.mark.parametrize(
    "flag, message",
    [
        ("3,x", "--oracle-Ts must be comma-separated whole numbers, got '3,x'."),
        ("9,3", r"the oracle's Ts must increase, each once, got \(9, 3\)."),
        ("1,3", "oracle T must be an integer >= 2, got 1."),
    ],
)
def test_the_cli_refuses_bad_oracle_Ts_in_one_sentence(flag, message, tmp_path, capsys):
    code = cli.main(["evaluate", "--oracle", "--oracle-Ts", flag, "--out", str(tmp_path / "out")])
    assert code == cli.EXIT_BAD_INPUT and re.search(message, capsys.readouterr().err)
    assert not (tmp_path / "out").exists()

"""The oracle: the cheapest sufficient choice, decided on probe solves and applied to a fresh one; best-of-K."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd import mpc, sampler, schedules, validation
from alpmbd.evaluation import oracle
from alpmbd.experiments import evaluate
from alpmbd.tasks import vehicle
from alpmbd.tasks.vehicle import tracks

H = 8
CONFIG = mpc.MPCConfig(horizon=H, sampler=sampler.SamplerConfig(num_samples=8, temperature=0.1))
ROAD = tracks.Track(
    name="road",
    start=(0.0, 0.0, 0.0),
    segments=((8.0, 0.0),),
    obstacles=(tracks.Obstacle(3.0, 0.2, 0.4, 0.4, 0.0),),
)


def test_cheapest_sufficient_choice_on_a_synthetic_case():
    cost = jnp.asarray([3, 3, 5, 5, 9, 9])
    outcome = jnp.asarray([-10.0, -5.0, -4.6, -4.5, -4.4, jnp.nan])
    # best -4.4; within 10%: >= -4.84 -> choices 2, 3, 4; the cheapest cost is 5; of those the better, 3
    assert int(oracle.cheapest_sufficient(cost, outcome, 0.1)) == 3
    assert int(oracle.cheapest_sufficient(cost, outcome, 0.0)) == 4  # only the best suffices
    assert int(oracle.cheapest_sufficient(cost, outcome, 0.99)) == 1  # everything suffices: cheapest, then better
    positive = jnp.asarray([10.0, 9.5, 8.0])  # |best| scales the tolerance either way
    assert int(oracle.cheapest_sufficient(jnp.asarray([1, 2, 3]), positive, 0.1)) == 0


def test_the_oracle_decides_on_probes_and_applies_a_fresh_solve():
    grid = oracle.OracleGrid(Ts=(2, 4), sigmas=(0.3, 0.8), probes=2, tolerance=0.05)
    task = vehicle.make_task(ROAD)
    state, plan = task.reset(), jnp.zeros((H, 2), jnp.float32)
    k_choose, k_solve = jax.random.split(jax.random.key(1))
    u, full, info = jax.jit(lambda: oracle.oracle_step(task, CONFIG, grid, state, plan, k_choose, k_solve))()

    outcomes, choices = [], []  # the probes by hand, with the keys the oracle folds from k_choose
    for T in grid.Ts:
        keys = jax.random.split(jax.random.fold_in(jax.random.fold_in(k_choose, oracle.PROBE_KEY), T), 4)
        for i, sigma in enumerate(grid.sigmas):
            rewards = [
                float(
                    mpc.plan_step(task, CONFIG, keys[2 * i + j], state, plan, T, schedules.LPSchedule(sigma))[
                        2
                    ].plan_reward
                )
                for j in range(2)
            ]
            outcomes.append(np.mean(rewards))
            choices.append((T, sigma))
    pick = int(oracle.cheapest_sufficient(jnp.asarray([c[0] for c in choices]), jnp.asarray(outcomes), 0.05))
    T, sigma = choices[pick]
    assert int(info.T) == T and float(info.sigma_max) == pytest.approx(sigma)
    _, fresh, _ = mpc.plan_step(task, CONFIG, k_solve, state, plan, T, schedules.LPSchedule(sigma))
    np.testing.assert_allclose(np.asarray(full), np.asarray(fresh), rtol=1e-5, atol=1e-6)  # not a probe's plan
    assert grid.probe_levels == 2 * 2 * (1 + 3)


def test_best_of_k_applies_the_best_of_its_solves_and_counts_them_all():
    task = vehicle.make_task(ROAD)
    state, plan = task.reset(), jnp.zeros((H, 2), jnp.float32)
    k = jax.random.key(2)
    u, full, info = oracle.best_of_k_step(task, CONFIG, 3, schedules.LPSchedule(0.5), 4, state, plan, k, k)
    alone = [
        mpc.plan_step(task, CONFIG, key, state, plan, 3, schedules.LPSchedule(0.5)) for key in jax.random.split(k, 4)
    ]
    rewards = [float(a[2].plan_reward) for a in alone]
    assert float(info.plan_reward) == pytest.approx(max(rewards), rel=1e-5)
    np.testing.assert_allclose(np.asarray(full), np.asarray(alone[int(np.argmax(rewards))][1]), rtol=1e-5, atol=1e-6)
    assert int(info.T) == 3 and int(info.extra_T) == 9


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"Ts": (5, 3)}, "the oracle's Ts must increase, each once, got (5, 3)."),
        ({"Ts": (1, 3)}, "oracle T must be an integer >= 2, got 1."),
        ({"sigmas": ()}, "the oracle's grid needs at least one T and one sigma_max."),
        ({"probes": 0}, "oracle probes must be an integer >= 1, got 0."),
        ({"tolerance": 1.0}, "the oracle's tolerance must lie in [0, 1), got 1.0."),
    ],
)
def test_a_bad_oracle_grid_is_refused_in_one_sentence(kwargs, message):
    with pytest.raises(validation.InputError) as err:
        oracle.OracleGrid(**kwargs)
    assert str(err.value) == message


def test_evaluate_runs_the_oracle_and_best_of_k_as_schedulers():
    grid = oracle.OracleGrid(Ts=(2, 4), sigmas=(0.3,), probes=1)
    scheduler = oracle.OracleScheduler(grid, CONFIG.sampler)
    result = evaluate.evaluate_episodes([ROAD], scheduler, horizon=H, latency_calls=20)
    (record,) = result["episodes"]
    assert 2.0 <= record["mean_T"] <= 4.0 and record["steps"] > 0 and record["guard_fire_rate"] == 0.0
    assert "-1" in result["latency_ms"] and result["latency_ms"]["-1"]["source"].startswith("measured (a whole")
    best = oracle.best_of_scheduler("lp", 3, 2, {"sigma_max": 0.5}, 8, 0.1)
    (b,) = evaluate.evaluate_episodes([ROAD], best, horizon=H)["episodes"]
    assert b["mean_T"] == 6.0 and b["guard_fire_rate"] == 0.0  # compute: both solves
    payload = evaluate.summary_payload(best, {**evaluate.evaluate_episodes([ROAD], best, horizon=H)})
    assert payload["scheduler"] == {"kind": "best_of", "method": "lp", "T": 3, "k": 2, "params": {"sigma_max": 0.5}}
    assert evaluate.describe_point(payload) == "LP-MBD best of 2 (T=3, sigma_max=0.5)"


def test_the_oracle_along_a_policys_episode_gives_its_choice_at_every_state(tmp_path):
    from alpmbd.adaptive.policy import PolicyConfig, SchedulerPolicy
    from alpmbd.adaptive.policy_io import save_policy
    from alpmbd.adaptive.spaces import ALPSpace
    from alpmbd.experiments import compute_map
    from alpmbd.tasks.vehicle import track_files

    task = vehicle.make_task(ROAD)
    policy = SchedulerPolicy(ALPSpace(T_min=2, T_max=4), PolicyConfig.for_task(task, hidden=(8,)))
    save_policy(tmp_path / "p", policy, policy.init(jax.random.key(0)), {"seed": 0, "observation": "paper"})
    track = str(track_files.save_track(ROAD, tmp_path / "road.json"))
    grid = oracle.OracleGrid(Ts=(2, 3), sigmas=(0.3, 0.8))
    along = compute_map.oracle_along(tmp_path / "p", track, num_samples=8, horizon=H, temperature=0.1, grid=grid)
    steps = len(along["T"])
    assert steps > 0 and all(len(along[k]) == steps for k in ("sigma_max", "oracle_T", "oracle_sigma_max", "curvature"))
    assert set(along["oracle_T"]) <= {2.0, 3.0} and set(np.round(along["oracle_sigma_max"], 4)) <= {0.3, 0.8}
    assert along["agreement"]["T"]["n"] == steps and along["agreement"]["mean_T"]["policy"] == pytest.approx(
        float(np.mean(along["T"]))
    )
    compute_map.plot_compute_map(along, tmp_path / "map.png", "tiny")
    assert (tmp_path / "map.png").stat().st_size > 10_000


def test_agreement_is_a_correlation_and_a_mean_absolute_difference():
    a = oracle.agreement([2, 4, 6, 8], [3, 5, 7, 9])
    assert a["corr"] == pytest.approx(1.0) and a["mean_abs_diff"] == 1.0 and a["n"] == 4
    assert oracle.agreement([5, 5, 5], [1, 2, 3])["corr"] is None  # a constant side has no correlation

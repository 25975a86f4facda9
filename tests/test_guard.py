"""``mpc.Guard``: a fixed fallback solve when the scheduler's plan predicts a collision, counted in the compute.

The vehicle's planning reward is the mean reward per planned step, so a plan of ``H`` steps
that predicts one collision step loses ``w_col / H``; a guard at ``-1.5`` fires on such a plan
and not on a plan that only tracks the road.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd import mpc, sampler, schedules, validation
from alpmbd.tasks import vehicle
from alpmbd.tasks.vehicle import tracks

H = 20
CONFIG = mpc.MPCConfig(horizon=H, sampler=sampler.SamplerConfig(num_samples=32, temperature=0.03))
GUARD = mpc.Guard(threshold=-1.5, T=12, schedule=schedules.LPSchedule(0.8))

AHEAD = tracks.Track(
    name="ahead",
    start=(0.0, 0.0, 0.0),
    segments=((30.0, 0.0),),
    obstacles=(tracks.Obstacle(4.0, 0.0, 0.8, 0.6, 0.0),),  # on the reference line, 3 m ahead of the nose
)
"""An obstacle dead ahead on a straight road, with 1.9 m free on either side."""
FREE = tracks.Track(name="free", start=(0.0, 0.0, 0.0), segments=((30.0, 0.0),))
"""The same road without it."""


def _step(track, guard, T=2, sigma=0.05):
    """One step from the track's start: a cheap, narrow solve (``T``, LP ``sigma``) that keeps near straight ahead."""
    task = vehicle.make_task(track)
    state = task.reset()
    plan = jnp.zeros((H, task.control_dim), jnp.float32)
    key = jax.random.key(0)

    @jax.jit
    def step(key, state, plan):
        u, full, info = mpc.plan_step(task, CONFIG, key, state, plan, T, schedules.LPSchedule(sigma))
        if guard is None:
            return u, full, info
        return mpc.guard_step(task, CONFIG, guard, key, state, plan, full, info)

    return step(key, state, plan)


def test_the_guard_fires_with_an_obstacle_dead_ahead_and_applies_the_better_plan():
    _, _, bare = _step(AHEAD, None)
    assert float(bare.plan_reward) < GUARD.threshold  # the narrow solve drives into it
    u, full, info = _step(AHEAD, GUARD)
    assert int(info.extra_T) == GUARD.T and bool(info.fallback)
    assert float(info.plan_reward) > GUARD.threshold > float(bare.plan_reward)  # the fallback steers around
    np.testing.assert_array_equal(np.asarray(u), np.asarray(full[0]))
    assert int(info.T) == 2  # the scheduler's own choice is kept in the record; the fallback's is extra_T


def test_the_guard_stays_quiet_on_a_free_road_and_changes_nothing():
    bare = _step(FREE, None)
    guarded = _step(FREE, GUARD)
    assert float(bare[2].plan_reward) > GUARD.threshold
    assert int(guarded[2].extra_T) == 0 and not bool(guarded[2].fallback)
    for a, b in zip(jax.tree_util.tree_leaves(bare), jax.tree_util.tree_leaves(guarded), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_a_fallback_that_plans_worse_is_not_applied():
    never_better = mpc.Guard(threshold=1e9, T=2, schedule=schedules.LPSchedule(3.0))  # always fires, wild noise
    _, full_bare, bare = _step(FREE, None, T=8, sigma=0.3)
    _, full, info = _step(FREE, never_better, T=8, sigma=0.3)
    assert int(info.extra_T) == 2 and not bool(info.fallback)
    np.testing.assert_array_equal(np.asarray(full), np.asarray(full_bare))
    assert float(info.plan_reward) == float(bare.plan_reward)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"threshold": float("inf")}, "the guard's threshold must be a finite reward, got inf."),
        ({"T": 1}, "the guard's T must be an integer >= 2, got 1."),
        ({"schedule": schedules.LPSchedule(-1.0)}, "sigma_max must be finite and > 0, got -1."),
    ],
)
def test_a_bad_guard_is_refused_in_one_sentence(kwargs, message):
    args = {"threshold": -1.5, "T": 12, "schedule": schedules.LPSchedule(0.8)} | kwargs
    with pytest.raises(validation.InputError, match=message.replace("(", r"\(").replace(")", r"\)")):
        mpc.Guard(**args)


def test_the_commands_lp_guard_is_built_in_one_place_and_refuses_a_bad_sigma_max():
    assert mpc.Guard.lp(-1.5, 25, 0.8) == mpc.Guard(-1.5, 25, schedules.LPSchedule(0.8))
    with pytest.raises(validation.InputError, match=r"guard sigma_max must be finite and > 0, got 0"):
        mpc.Guard.lp(-1.5, 25, 0.0)

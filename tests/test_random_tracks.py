"""The vehicle task on tracks as data: batches of different tracks, training banks, the preview observation."""

from __future__ import annotations

import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd import mpc, sampler
from alpmbd.adaptive import ppo
from alpmbd.adaptive.env import SchedulerEnv
from alpmbd.adaptive.policy import PolicyConfig, SchedulerPolicy
from alpmbd.adaptive.spaces import ALPSpace
from alpmbd.experiments import train_scheduler as ts
from alpmbd.schedules import LPSchedule
from alpmbd.tasks import vehicle
from alpmbd.tasks.vehicle import seed_sets, track_files, tracks
from alpmbd.validation import InputError

SMALL = mpc.MPCConfig(horizon=10, sampler=sampler.SamplerConfig(num_samples=16, temperature=0.1))


def _episode(task, data, key, steps=40):
    return mpc.run_episode(task, SMALL, key, task.reset(track=data), steps, 4, LPSchedule(1.0))


def test_a_batch_of_two_tracks_gives_each_tracks_results_alone():
    """Padding changes nothing, bit for bit; batching changes only float rounding.

    The same track padded beyond its needs, alone or as a batch of one under ``vmap``,
    gives the unpadded episode exactly. In a batch of two different tracks XLA's batched
    kernels round differently: the first steps agree to 1e-5, after which the sampler
    amplifies the rounding like any other perturbation of its random numbers.
    """
    task = vehicle.make_task("s")
    pair = (tracks.S_TRACK, tracks.OVAL_TRACK)
    batch = track_files.stack_tracks(pair, max_pieces=8, max_obstacles=3)  # more padding than either needs
    keys = jax.random.split(jax.random.key(0), 2)
    run = jax.jit(lambda d, k: _episode(task, d, k))
    together = jax.jit(jax.vmap(lambda d, k: _episode(task, d, k)))(batch, keys)
    for i, track in enumerate(pair):
        alone_task = vehicle.make_task(track)
        alone = jax.jit(lambda k, t=alone_task: _episode(t, None, k))(keys[i])
        one = jax.tree_util.tree_map(lambda a, i=i: a[i], batch)
        padded = run(one, keys[i])
        single = jax.jit(jax.vmap(lambda d, k: _episode(task, d, k)))(
            jax.tree_util.tree_map(lambda a: a[None], one), keys[i : i + 1]
        )
        for other in (padded, jax.tree_util.tree_map(lambda a: a[0], single)):
            np.testing.assert_array_equal(np.asarray(other.metrics.reward), np.asarray(alone.metrics.reward))
            np.testing.assert_array_equal(np.asarray(other.states.pose), np.asarray(alone.states.pose))
        first = slice(0, 5)
        np.testing.assert_allclose(
            np.asarray(together.metrics.reward[i, first]), np.asarray(alone.metrics.reward[first]), atol=1e-5
        )
        np.testing.assert_allclose(
            np.asarray(together.states.pose[i, first]), np.asarray(alone.states.pose[first]), atol=1e-5
        )
        assert int(together.valid[i].sum()) == int(alone.valid.sum()) == 40  # neither track ends in 40 steps


def test_padding_does_not_change_the_observation_or_the_collision_test():
    task = vehicle.make_task("s", observation="preview")
    padded = track_files.track_data(tracks.S_TRACK, max_pieces=9, max_obstacles=3)
    for pose in ([0.0, 0.0, 0.0, 3.0], [13.0, 7.0, 1.5, 2.0], [13.7, 8.0, 1.57, 3.0]):
        a, b = task.reset(jnp.asarray(pose)), task.reset(jnp.asarray(pose), padded)
        np.testing.assert_allclose(np.asarray(task.observation(a)), np.asarray(task.observation(b)), atol=1e-6)
        assert bool(task.collides(jnp.asarray(pose))) == bool(task.collides(jnp.asarray(pose), padded))
    assert bool(task.collides(jnp.asarray([13.7, 8.0, 1.57, 3.0])))  # on the obstacle
    paper = vehicle.make_task("s")
    np.testing.assert_allclose(
        np.asarray(paper.observation(paper.reset(track=padded))),
        np.asarray(paper.observation(paper.reset())),
        atol=1e-6,
    )


def test_preview_observation_on_the_s_track():
    task = vehicle.make_task("s", observation="preview")
    obs = np.asarray(task.observation(task.reset()))
    assert obs.shape == (len(vehicle.PREVIEW_SCALE),) == (13,)
    o = tracks.S_TRACK.obstacles[0]
    np.testing.assert_allclose(obs[:3], 0.0, atol=1e-6)  # on the path at v_ref
    np.testing.assert_allclose(obs[3:5], [o.cx, o.cy], atol=1e-5)  # vehicle at the origin, heading 0
    assert obs[5] == pytest.approx(o.half_length, abs=1e-5)  # the obstacle is turned by 90 degrees
    np.testing.assert_allclose(obs[6:9], vehicle.NO_OBSTACLE)  # one obstacle: the second slot is empty
    np.testing.assert_allclose(obs[9:12], [0.0, 0.0, 1 / 8], atol=1e-6)  # 2, 5 m: the 6 m straight; 10 m: the left arc
    assert obs[12] == pytest.approx(3.0)
    # past the obstacle (it is behind the vehicle) the first slot is empty too
    x, y, th, _ = tracks.S_TRACK.pose_at(28.0)
    obs = np.asarray(task.observation(task.reset(jnp.asarray([x, y, th, 3.0]))))
    np.testing.assert_allclose(obs[3:9], vehicle.NO_OBSTACLE * 2)
    np.testing.assert_allclose(
        obs[9:12], [-1 / 8, 0.0, 0.0], atol=1e-6
    )  # 30 m: right arc (to 31.1 m); 33, 38 m: last straight


def test_random_start_draws_tracks_from_the_bank_and_starts_on_the_road():
    bank = seed_sets.training_bank(6)
    start = vehicle.StartDistribution(lateral=0.3, heading=0.1, span=0.7, speed_min=0.2)
    task = vehicle.make_task(bank[0], start_distribution=start, train_tracks=bank)
    lengths = {round(t.length, 3): t for t in bank}
    draw = jax.jit(jax.vmap(task.random_start))
    states = draw(jax.random.key_data(jax.random.split(jax.random.key(1), 64)))
    seen = set()
    for i in range(64):
        state = jax.tree_util.tree_map(lambda a, i=i: a[i], states)
        track = lengths[round(float(state.track.length), 3)]
        seen.add(track.name)
        ref = vehicle.make_task(track)
        assert int(state.max_steps) == ref.max_steps
        proj = tracks.project(track.pieces(), state.pose[:2], state.piece, 3)
        assert abs(float(proj.d_lat)) <= 0.3 + 1e-4
        assert 0.0 <= float(state.progress) <= 0.7 * track.length + 0.5
        assert 0.2 * 3.0 - 1e-5 <= float(state.pose[3]) <= 3.0 + 1e-5
    assert len(seen) == 6  # 64 draws from 6 tracks see every one


def test_training_bank_is_disjoint_from_the_test_set():
    names = {t.name for t in seed_sets.training_bank(50)}
    assert names.isdisjoint({t.name for t in seed_sets.test_tracks()})
    with pytest.raises(InputError, match="train_tracks must be at most 10000"):
        seed_sets.training_bank(10_001)


def test_tiny_ppo_on_random_tracks_improves_the_augmented_return():
    """A strong compute penalty on a bank of 8 generated tracks: PPO must learn to spend fewer levels."""
    bank = seed_sets.training_bank(8)
    task = vehicle.make_task(bank[0], start_distribution=vehicle.StartDistribution(span=0.5), train_tracks=bank)
    space = ALPSpace(T_min=2, T_max=10)
    env = SchedulerEnv(task, mpc.MPCConfig(horizon=20, sampler=sampler.SamplerConfig(num_samples=32)), space, 1.0)
    policy = SchedulerPolicy(space, PolicyConfig.for_task(task, hidden=(32, 32)))
    config = ppo.PPOConfig(num_envs=4, num_steps=32, iterations=15, minibatches=4, epochs=8, learning_rate=1e-2)
    state = ppo.init_state(env, policy, config)
    evaluate = jax.jit(lambda p: ppo.evaluate_policy(env, policy, p, jax.random.PRNGKey(7), 4, 64))
    r0, _, T0 = (float(x) for x in evaluate(state.params))
    state = ppo.train(env, policy, config, state=state)
    r1, _, T1 = (float(x) for x in evaluate(state.params))
    assert T1 < T0 - 1.0, (T0, T1)
    assert r1 > r0 + 0.08, (r0, r1)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"track": "moon"}, "track must be one of s, oval, eight, gen-<seed> or a path ending in .json; got 'moon'"),
        ({"observation": "lidar"}, "observation must be one of paper, preview"),
        ({"train_tracks": 0}, "train_tracks must be"),
    ],
)
def test_train_config_rejects_bad_tracks_and_observations(kwargs, message):
    with pytest.raises(InputError, match=message):
        ts.TrainConfig(**kwargs)


def test_train_config_names_the_bad_field_of_a_track_file(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"name": "x", "start": [0, 0], "segments": [[5.0, 0.0]]}))
    with pytest.raises(InputError, match='"start" must be'):
        ts.TrainConfig(track=str(path))
    good = tmp_path / "good.json"
    track_files.save_track(tracks.S_TRACK, good)
    task = ts.TrainConfig(track=str(good)).make_task()
    assert task.track == tracks.S_TRACK and not task.train_tracks
    assert math.isclose(task.track.length, tracks.S_TRACK.length)


def _tiny_run_config(**fields) -> ts.TrainConfig:
    """A two-iteration run on a bank of 4 random tracks at tiny sizes (``fields`` override)."""
    ppo_config = ppo.PPOConfig(num_envs=2, num_steps=4, iterations=2, minibatches=2, epochs=1)
    return ts.TrainConfig(train_tracks=4, T_max=6, num_samples=8, horizon=8, hidden=(8,), ppo=ppo_config, **fields)


def test_a_training_run_records_its_observation_code_revision_and_library_versions(tmp_path):
    from alpmbd.adaptive import policy_io

    config = _tiny_run_config(observation="preview")
    ts.train(config, tmp_path / "r", progress=False, stop_after=1)
    ts.train(config, tmp_path / "r", resume=True, progress=False)
    policy, _, meta = policy_io.load_policy(tmp_path / "r")
    assert meta["observation"] == "preview" and policy.config.obs_dim == len(vehicle.PREVIEW_SCALE)
    assert policy.space.sigma_param == "squash"
    assert set(meta["code_revision"]) == {"commit", "dirty"}
    assert meta["library_versions"]["jax"] == jax.__version__
    segments = json.loads((tmp_path / "r" / "provenance.json").read_text())
    assert [s["from_iteration"] for s in segments] == [0, 1]


def test_sigma_init_centres_the_first_policy_and_is_saved_with_it(tmp_path, capsys):
    from alpmbd import cli
    from alpmbd.adaptive import policy_io, squash

    config = _tiny_run_config(sigma_init=0.3)
    env, policy = config.build()
    assert policy.space.sigma_init == 0.3
    # the actor's mean head starts at ~0 (small kernel), so the first z sits at squash.inverse(0.3)
    z0 = policy.space.init_mean()[0]
    assert float(squash.forward(jnp.float32(z0), 0.05, 3.0)) == pytest.approx(0.3, rel=1e-5)
    assert policy.space.init_mean() != ts.TrainConfig().space().init_mean()
    ts.train(config, tmp_path / "r", progress=False, stop_after=1)
    saved, _, meta = policy_io.load_policy(tmp_path / "r")
    assert saved.space.sigma_init == 0.3 and meta["train_config"]["sigma_init"] == 0.3
    assert ts.TrainConfig.from_dict({k: v for k, v in config.to_dict().items() if k != "sigma_init"}).sigma_init == 1.8
    assert cli.main(["train", "--sigma-init", "3.5", "--quiet", "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err.strip()
    assert "sigma_init must lie strictly inside (sigma_low, sigma_high) = (0.05, 3)" in err and "got 3.5" in err
    assert not (tmp_path / "bad").exists()


def test_train_resume_refuses_a_flag_that_conflicts_with_the_runs_config(tmp_path, capsys):
    from alpmbd import cli

    config = _tiny_run_config()
    ts.train(config, tmp_path / "r", progress=False, stop_after=1)
    before = {p.name: p.read_bytes() for p in (tmp_path / "r").iterdir()}
    for flags, named in (
        (["--seed", "3"], "--seed 3 conflicts with the run"),
        (["--observation", "preview"], "--observation preview conflicts"),
        (["--track", "s"], "--track s conflicts"),
        (["--w-T", "0.5"], "--w-T 0.5 conflicts"),
        (["--temperature", "0.3"], "--temperature 0.3 conflicts with the run in"),
        (["--sigma-init", "0.3"], "--sigma-init 0.3 conflicts with the run in"),
        (["--out", str(tmp_path / "elsewhere")], "conflicts with --resume"),
    ):
        assert cli.main(["train", "--resume", str(tmp_path / "r"), *flags, "--quiet"]) == 2
        err = capsys.readouterr().err.strip()
        assert named in err and len(err.splitlines()) == 1, err
    assert {p.name: p.read_bytes() for p in (tmp_path / "r").iterdir()} == before
    assert not (tmp_path / "elsewhere").exists()

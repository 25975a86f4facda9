"""Generated tracks: the gap rule holds (checked by an independent footprint sweep), the path
keeps clear of itself, the distribution covers its ranges, and test seeds stay held out."""

import dataclasses
import math

import jax
import numpy as np
import pytest

from alpmbd.tasks import vehicle
from alpmbd.tasks.vehicle import collision, generator, seed_sets, tracks
from alpmbd.validation import InputError

N_TRACKS = 200
CFG = generator.TrackGenConfig()
HL, HW = CFG.vehicle_length / 2, CFG.vehicle_width / 2


@pytest.fixture(scope="module")
def generated():
    return [seed_sets.track_from_seed(seed) for seed in range(N_TRACKS)]


def _poses(track, stations):
    """``(M, 3)`` path poses at arc lengths ``stations``, through ``Track.pose_at`` (not the generator)."""
    return np.asarray([track.pose_at(float(s))[:3] for s in stations])


def _free_offsets(track, ds=0.2, dd=0.05):
    """Bool ``(stations, offsets)``: the footprint, oriented along the path at that lateral
    offset, is clear of every obstacle (the separating-axis test of vehicle/collision.py), and the offsets."""
    stations = np.linspace(0.0, track.length, int(track.length / ds) + 1)
    p = _poses(track, stations)
    reach = CFG.road_half_width - HW
    offsets = np.linspace(-reach, reach, int(round(2 * reach / dd)) + 1)
    c, s = np.cos(p[:, 2:3]), np.sin(p[:, 2:3])
    cx, cy = p[:, 0:1] - s * offsets, p[:, 1:2] + c * offsets
    cs, ss = np.broadcast_to(c, cx.shape), np.broadcast_to(s, cx.shape)
    hit = np.zeros(cx.shape, bool)
    for o in track.obstacles:
        hit |= collision.obb_overlap(cx, cy, cs, ss, HL, HW, o.as_array().astype(np.float64), xp=np)
    return ~hit, offsets


def _longest_runs(free):
    """Longest run of True along the last axis, per row."""
    run = best = np.zeros(free.shape[0], int)
    for column in free.T:
        run = np.where(column, run + 1, 0)
        best = np.maximum(best, run)
    return best


def _gap_problem(track, ds=0.2, dd=0.05):
    """None when the road has a wide corridor everywhere and a connected way through, else what fails."""
    free, offsets = _free_offsets(track, ds, dd)
    # a corridor: at least min_gap - footprint width (minus grid and arc-bulge slack) of free offsets
    narrowest = (_longest_runs(free).min() - 1) * dd
    if narrowest < CFG.min_gap - CFG.vehicle_width - 0.15:
        return f"{track.name}: free corridor only {narrowest:.2f} m of footprint offsets"
    # a way through: from the path's centre at the start to the goal, moving sideways at
    # most 0.1 m per 0.2 m of path (a heading of at most 27 degrees to the path)
    reach = np.abs(offsets) == np.abs(offsets).min()
    for i, row in enumerate(free):
        if i:
            spread = reach.copy()
            for k in (1, 2):
                spread[k:] |= reach[:-k]
                spread[:-k] |= reach[k:]
            reach = spread & row
        else:
            reach &= row
        if not reach.any():
            return f"{track.name}: no way through at arc length {i * ds:.1f} m"
    return None


def test_every_station_has_a_wide_free_corridor_and_a_connected_way_through(generated):
    assert [p for p in map(_gap_problem, generated) if p] == []


def test_the_gap_check_catches_blocked_and_zigzag_tracks():
    straight = tracks.Track("line", (0.0, 0.0, 0.0), ((30.0, 0.0),))
    assert _gap_problem(straight) is None
    half = tracks.Obstacle(cx=12.0, cy=0.5, half_length=0.5, half_width=2.0)  # leaves 1.0 m on the right
    assert "corridor" in _gap_problem(dataclasses.replace(straight, obstacles=(half,)))
    # obstacles on alternating sides, 2 m apart along the path: wide corridors, but no way through
    zigzag = (
        dataclasses.replace(half, cy=1.3, half_width=1.5),
        dataclasses.replace(half, cx=15.0, cy=-1.3, half_width=1.5),
    )
    assert "no way through" in _gap_problem(dataclasses.replace(straight, obstacles=zigzag))


def test_obstacles_are_off_the_start_and_goal_and_validate_track_agrees(generated):
    for track in generated:
        for s in (0.0, track.length):
            x, y, th, _ = track.pose_at(s)
            for o in track.obstacles:
                hit = collision.obb_overlap(x, y, math.cos(th), math.sin(th), HL, HW, o.as_array(), xp=np)
                assert not hit, track.name
        generator.validate_track(track)


def test_the_path_keeps_clear_of_itself(generated):
    spacing = 0.2
    for track in generated:
        stations = np.linspace(0.0, track.length, int(track.length / spacing) + 1)
        xy = _poses(track, stations)[:, :2]
        far_along = np.abs(stations[:, None] - stations[None, :]) > CFG.self_separation + 0.5
        dist = np.linalg.norm(xy[:, None] - xy[None, :], axis=-1)
        # roads (2 x 2.5 m) of stretches 10 m apart along the path stay about 1 m apart
        assert dist[far_along].min(initial=np.inf) >= CFG.self_clearance - 0.05, track.name


def test_the_distribution_covers_its_ranges(generated):
    lengths = np.asarray([t.length for t in generated])
    counts = np.bincount([len(t.obstacles) for t in generated], minlength=4)
    assert lengths.min() >= CFG.length_range[0] - 0.01 and lengths.max() <= CFG.length_range[1] + 0.01
    assert lengths.std() > 5.0  # spread over the range, not one length
    assert len(counts) == 4 and counts.min() >= 30, counts  # 0, 1, 2 and 3 obstacles, each often
    kappas = np.asarray([k for t in generated for _, k in t.segments])
    assert np.abs(kappas).max() <= CFG.max_kappa
    assert (kappas == 0).mean() > 0.2 and (kappas > 0).any() and (kappas < 0).any()
    assert all(L > 0 for t in generated for L, _ in t.segments)
    # obstacles both on and beside the reference line, on both sides
    beside = on = 0
    for t in generated:
        pts = t.sample_points(0.05)
        for o in t.obstacles:
            gap = np.linalg.norm(pts - [o.cx, o.cy], axis=-1).min() - o.half_width
            on, beside = on + (gap < 0), beside + (gap > 0)
    assert on > 50 and beside > 50


def test_same_key_same_track_and_raw_keys_work():
    a = generator.random_track(jax.random.key(7))
    assert a == generator.random_track(jax.random.key(7))
    assert a == generator.random_track(jax.random.PRNGKey(7))
    assert a != generator.random_track(jax.random.key(8))
    with pytest.raises(InputError, match="one PRNG key"):
        generator.random_track(jax.random.split(jax.random.key(0), 2))


def test_test_seeds_are_held_out():
    assert len(set(seed_sets.TEST_SEEDS)) == 100
    low, high = seed_sets.TRAINING_SEED_RANGE
    assert not set(seed_sets.TEST_SEEDS) & set(range(low, high))
    seeds = [seed_sets.training_seed(k) for k in map(jax.random.key, range(100))]
    assert all(low <= s < high for s in seeds) and len(set(seeds)) > 95
    test_set = seed_sets.test_tracks()
    assert [t.name for t in test_set] == [f"gen-{s}" for s in seed_sets.TEST_SEEDS]
    assert test_set == seed_sets.test_tracks()  # deterministic
    assert test_set[0] == seed_sets.track_from_seed(seed_sets.TEST_SEEDS[0])
    train = {seed_sets.training_track(k) for k in map(jax.random.key, range(500, 520))}
    assert len(train) == 20 and not {dataclasses.replace(t, name="") for t in train} & {
        dataclasses.replace(t, name="") for t in test_set
    }
    assert sorted({len(t.obstacles) for t in test_set}) == [0, 1, 2, 3]


def test_validation_seeds_are_disjoint_from_training_and_test():
    low, high = seed_sets.TRAINING_SEED_RANGE
    val = set(seed_sets.VALIDATION_SEEDS)
    assert len(val) == 50 and not val & set(seed_sets.TEST_SEEDS) and not val & set(range(low, high))
    tracks = seed_sets.validation_tracks()
    assert [t.name for t in tracks] == [f"gen-{s}" for s in seed_sets.VALIDATION_SEEDS]
    test_shapes = {dataclasses.replace(t, name="") for t in seed_sets.test_tracks()}
    assert not {dataclasses.replace(t, name="") for t in tracks} & test_shapes


def test_validate_track_rejects_a_blocked_road_only():
    wall = tracks.Obstacle(cx=3.0, cy=0.0, half_length=0.5, half_width=2.5)  # across the S's first straight
    with pytest.raises(InputError, match=r"block the whole road at arc length 2\.\d m"):
        generator.validate_track(dataclasses.replace(tracks.S_TRACK, obstacles=(wall,)))
    narrow = dataclasses.replace(wall, cy=0.15, half_width=2.25)  # 0.4 m free on the right, 0.1 m on the left
    with pytest.raises(InputError, match="block the whole road"):
        generator.validate_track(dataclasses.replace(tracks.S_TRACK, obstacles=(narrow,)))
    passable = dataclasses.replace(wall, cy=0.5, half_width=2.25)  # 0.75 m free on the right
    generator.validate_track(dataclasses.replace(tracks.S_TRACK, obstacles=(passable,)))
    for track in tracks.TRACKS.values():
        generator.validate_track(track)


def test_frenet_reach_is_exact_on_a_straight_and_counts_the_bulge_on_an_arc():
    box = tracks.Obstacle(cx=5.0, cy=1.0, half_length=1.0, half_width=0.5)  # left of the x axis
    assert generator.frenet_reach(box, (0.0, 0.0, 0.0, 0.0), +1) == pytest.approx((-0.5, 1.5))
    # on a left arc of radius 8, the same box tangent at the arc's start, centred 1 m left of it
    inner, outer = generator.frenet_reach(dataclasses.replace(box, cx=0.0), (0.0, 0.0, 0.0, 1 / 8), +1)
    assert inner == pytest.approx(-(0.5 - (math.hypot(1.0, 7.5) - 7.5)))  # corners bulge outward
    assert outer == pytest.approx(1.5)


def test_config_defaults_match_the_vehicle_and_bad_configs_are_refused():
    p = vehicle.VehicleParams()
    assert (CFG.vehicle_length, CFG.vehicle_width, CFG.v_ref, CFG.max_yaw_rate) == (
        p.length,
        p.width,
        p.v_ref,
        p.yaw_rate_bounds[1],
    )
    with pytest.raises(InputError, match="min_gap"):
        generator.TrackGenConfig(min_gap=0.5)
    with pytest.raises(InputError, match="obstacle_max_kappa"):
        generator.TrackGenConfig(obstacle_max_kappa=0.3)
    with pytest.raises(InputError, match="max_kappa"):
        generator.TrackGenConfig(max_kappa=0.6)
    with pytest.raises(InputError, match="straight_prob"):
        generator.TrackGenConfig(straight_prob=1.5)
    # obstacles too long for any piece: tracks that need one cannot be made, and say so
    tight = generator.TrackGenConfig(obstacle_half_length_range=(7.0, 8.0), max_attempts=3)
    outcomes = []
    for seed in range(8):
        try:
            outcomes.append(len(generator.random_track(jax.random.key(seed), tight).obstacles))
        except InputError as e:
            assert "max_attempts = 3" in str(e)
            outcomes.append(None)
    assert None in outcomes and set(outcomes) <= {None, 0}


def test_plot_tracks_writes_a_small_png(tmp_path):
    from alpmbd.tasks.vehicle import plots

    path = plots.plot_tracks([seed_sets.track_from_seed(0), tracks.S_TRACK], tmp_path / "t.png", columns=2)
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and 1_000 < len(data) < 300_000
    with pytest.raises(InputError, match="at least one track"):
        plots.plot_tracks([], tmp_path / "none.png")

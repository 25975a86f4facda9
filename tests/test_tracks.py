"""Track geometry: nearest-point queries agree with brute force and stay local."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd.tasks.vehicle import tracks


def _random_queries(track, n, seed):
    pts = track.sample_points(0.01)
    rng = np.random.default_rng(seed)
    q = pts[rng.integers(0, len(pts), n)] + rng.normal(0, 0.8, (n, 2))
    dist = np.linalg.norm(q[:, None] - pts[None], axis=-1)
    nearest = np.argmin(dist, axis=1)
    interior = (nearest > 0) & (nearest < len(pts) - 1)
    return q, dist.min(axis=1), interior


@pytest.mark.parametrize("name", ["s", "oval"])  # the eight's crossing needs a local window (tested below)
def test_lateral_distance_matches_brute_force(name):
    track = tracks.TRACKS[name]
    q, brute, interior = _random_queries(track, 1500, 0)
    K = len(track.segments)
    frames = tracks.piece_frames(track.pieces(), 0, K)
    qj = jnp.asarray(q, jnp.float32)
    d, _ = tracks.lateral_and_heading(frames, qj[:, 0], qj[:, 1], jnp.ones(len(q)), jnp.zeros(len(q)))
    assert np.abs(np.asarray(d) - brute)[interior].max() < 0.01
    proj = tracks.project(track.pieces(), qj, 0, K)
    assert np.abs(np.abs(np.asarray(proj.d_lat)) - brute)[interior].max() < 0.01


@pytest.mark.parametrize("name", list(tracks.TRACKS))
def test_heading_error_agrees_with_projection(name):
    track = tracks.TRACKS[name]
    q, _, _ = _random_queries(track, 1000, 1)
    th = np.random.default_rng(2).uniform(-4, 4, len(q)).astype(np.float32)
    for first in range(len(track.segments)):
        frames = tracks.piece_frames(track.pieces(), first, 3)
        qj = jnp.asarray(q, jnp.float32)
        _, d_th = tracks.lateral_and_heading(frames, qj[:, 0], qj[:, 1], jnp.cos(th), jnp.sin(th))
        proj = tracks.project(track.pieces(), qj, first, 3)
        expected = np.asarray(tracks.wrap_angle(jnp.asarray(th) - proj.th_ref))
        diff = np.abs(np.asarray(d_th) - expected)
        assert np.minimum(diff, 2 * np.pi - diff).max() < 1e-4


def test_the_window_disambiguates_the_figure_eight_crossing():
    pieces = tracks.EIGHT_TRACK.pieces()
    origin = jnp.zeros((1, 2))
    first_pass = tracks.project(pieces, origin, 0, 2)  # start: heading +45 deg
    second_pass = tracks.project(pieces, origin, 2, 2)  # the crossing straight: -45 deg
    assert float(first_pass.th_ref[0]) == pytest.approx(math.pi / 4, abs=1e-5)
    assert float(tracks.wrap_angle(second_pass.th_ref)[0]) == pytest.approx(-math.pi / 4, abs=1e-5)


def test_pieces_chain_continuously_and_the_eight_closes():
    for track in tracks.TRACKS.values():
        p = track.pieces()
        assert p.x0.shape[0] == len(track.segments) + 1  # plus the straight past the goal
        assert float(p.s0[-1]) == pytest.approx(track.length, rel=1e-6)
    x, y, th = tracks.EIGHT_TRACK.goal()
    assert abs(x) < 1e-9 and abs(y) < 1e-9 and th == pytest.approx(math.pi / 4 + 0.0)


def test_pose_at_walks_the_pieces_and_rejects_bad_arc_lengths():
    from alpmbd.tasks.vehicle.tracks import S_TRACK
    from alpmbd.validation import InputError

    assert S_TRACK.pose_at(0.0) == (*S_TRACK.start, 0)
    x, y, th, piece = S_TRACK.pose_at(S_TRACK.length)
    assert (x, y, th) == pytest.approx(S_TRACK.goal()) and piece == len(S_TRACK.segments) - 1
    L0 = S_TRACK.segments[0][0]
    x, y, th, piece = S_TRACK.pose_at(L0 + 1e-6)
    assert piece == 1 and x == pytest.approx(L0, abs=1e-4)
    with pytest.raises(InputError, match="arc length"):
        S_TRACK.pose_at(-1.0)

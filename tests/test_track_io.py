"""Tracks as data: exact JSON round trips, one-sentence errors for bad files, and padded
arrays whose queries (alone and under vmap) equal the unpadded track's."""

import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd.tasks.vehicle import collision, seed_sets, track_files, tracks
from alpmbd.validation import InputError

GENERATED = [seed_sets.track_from_seed(s) for s in (0, 1, 2, 3, 4, 5)] + [seed_sets.test_tracks()[0]]


def _same_pieces(a, b):
    return all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(a.pieces(), b.pieces(), strict=True))


@pytest.mark.parametrize("track", [*tracks.TRACKS.values(), *GENERATED], ids=lambda t: t.name)
def test_json_round_trip_is_exact(track, tmp_path):
    via_text = track_files.track_from_json(json.loads(json.dumps(track_files.track_to_json(track))))
    path = track_files.save_track(track, tmp_path / f"{track.name}.json")
    via_file = track_files.load_track(path)
    for back in (via_text, via_file):
        assert back == track and _same_pieces(back, track)
    assert track_files.resolve_track(str(path)) == track


def test_resolve_track_takes_names_and_json_paths_only():
    for name, track in tracks.TRACKS.items():
        assert track_files.resolve_track(name) is track
    with pytest.raises(InputError, match="one of s, oval, eight, gen-<seed> or a path ending in .json; got 'ovall'"):
        track_files.resolve_track("ovall")


GOOD = track_files.track_to_json(tracks.S_TRACK)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda p: [p], "must be a JSON object"),
        (lambda p: {**p, "obstacle": []}, "unknown field 'obstacle'"),
        (lambda p: {k: v for k, v in p.items() if k != "segments"}, "field 'segments' is missing"),
        (lambda p: {**p, "name": ""}, '"name" must be a non-empty string'),
        (lambda p: {**p, "start": [0, 0]}, r'"start" must be \[x, y, yaw\]'),
        (lambda p: {**p, "start": [0, "0", 0]}, r'"start" must be \[x, y, yaw\]'),
        (lambda p: {**p, "segments": []}, '"segments" must be a non-empty list'),
        (lambda p: {**p, "segments": [[1, 0], [True, 0]]}, r'"segments"\[1\] must be \[length > 0, kappa\]'),
        (lambda p: {**p, "segments": [[1, 0], [2, float("nan")]]}, r'"segments"\[1\]'),
        (lambda p: {**p, "segments": [[1, 0, 3]]}, r'"segments"\[0\]'),
        (lambda p: {**p, "obstacles": {}}, '"obstacles" must be a list'),
        (lambda p: {**p, "obstacles": [[0, 0, 1, 1]]}, r'"obstacles"\[0\] must be \[cx, cy, half_length > 0'),
        (lambda p: {**p, "obstacles": [[0, 0, 1, 1, 0], [0, 0, 1, 0, 0]]}, r'"obstacles"\[1\]'),
    ],
)
def test_malformed_payloads_name_the_field(change, message):
    with pytest.raises(InputError, match=message) as err:
        track_files.track_from_json(change(json.loads(json.dumps(GOOD))), "track file t.json")
    text = str(err.value)
    assert text.startswith("track file t.json") and text.count(". ") == 0 and text.endswith(".")


def test_bad_files_give_one_sentence(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "x.json").write_text(json.dumps({**GOOD, "segments": [[6, 0], [3, 0.1], [-1, 0]]}))
    with pytest.raises(InputError) as err:
        track_files.load_track("x.json")
    assert str(err.value) == 'track file x.json: "segments"[2] must be [length > 0, kappa], got [-1, 0].'
    with pytest.raises(InputError, match="track file missing.json does not exist"):
        track_files.resolve_track("missing.json")
    (tmp_path / "broken.json").write_text('{"name": "s", ')
    with pytest.raises(InputError, match="track file broken.json is not valid JSON"):
        track_files.load_track("broken.json")
    (tmp_path / "dir.json").mkdir()
    with pytest.raises(InputError, match="does not exist"):
        track_files.load_track("dir.json")
    # obstacles may be omitted
    (tmp_path / "bare.json").write_text(json.dumps({k: v for k, v in GOOD.items() if k != "obstacles"}))
    assert track_files.load_track("bare.json") == dataclasses.replace(tracks.S_TRACK, obstacles=())


# -- TrackData ------------------------------------------------------------------------------
ONE_PIECE = tracks.Track("line", (1.0, 2.0, 0.3), ((20.0, 0.0),))  # fewer pieces than the window


def _queries(track, n, seed):
    pts = track.sample_points(0.05)
    rng = np.random.default_rng(seed)
    q = pts[rng.integers(0, len(pts), n)] + rng.normal(0, 1.5, (n, 2))
    return jnp.asarray(q, jnp.float32)


def _equal(a, b):
    return all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(a, b, strict=True))


# one compile per pieces shape and window (op-by-op dispatch compiles every primitive per shape)
_project = jax.jit(tracks.project, static_argnums=3)
_piece_frames = jax.jit(tracks.piece_frames, static_argnums=2)


def _numpy_frames(pieces, first, window):
    return [tracks.PieceFrame(*(np.asarray(v) for v in f)) for f in _piece_frames(pieces, first, window)]


@pytest.mark.parametrize("track", [tracks.S_TRACK, tracks.EIGHT_TRACK, GENERATED[0], ONE_PIECE], ids=lambda t: t.name)
def test_padding_changes_no_query(track):
    K = len(track.segments) + 1
    data = track_files.track_data(track, max_pieces=10, max_obstacles=5)
    q = _queries(track, 400, K)
    th = np.random.default_rng(K).uniform(-4, 4, 400).astype(np.float32)
    assert data.pieces.x0.shape == (10,) and int(data.num_pieces) == K
    assert np.asarray(data.piece_mask).tolist() == [True] * K + [False] * (10 - K)
    assert _equal([a[:K] for a in data.pieces], track.pieces())  # the real pieces, bit for bit
    qn = np.asarray(q)
    for first in range(K + 2):  # also past the last piece, where the window clips
        start = track_files.window_first(data, first, 3)
        assert _equal(_project(track.pieces(), q, first, 3), _project(data.pieces, q, start, 3))
        frames, padded = _numpy_frames(track.pieces(), first, 3), _numpy_frames(data.pieces, start, 3)
        if K >= 3:
            assert all(_equal(f, g) for f, g in zip(frames, padded, strict=True))
        args = (qn[:, 0], qn[:, 1], np.cos(th), np.sin(th))
        assert _equal(
            tracks.lateral_and_heading(frames, *args, xp=np), tracks.lateral_and_heading(padded, *args, xp=np)
        )
    # a window over all pieces (project clips the window to the array): the padding pieces never win
    assert _equal(_project(track.pieces(), q, 0, 10), _project(data.pieces, q, 0, 10))


def test_padding_obstacles_never_collide():
    track = GENERATED[0]
    assert len(track.obstacles) == 3
    data = track_files.track_data(track, max_pieces=12, max_obstacles=6)
    assert np.asarray(data.obstacle_mask).tolist() == [True] * 3 + [False] * 3
    rng = np.random.default_rng(0)
    pts = np.concatenate([[(o.cx, o.cy) for o in track.obstacles], track.sample_points(0.5)])
    xy = (np.repeat(pts, 20, axis=0) + rng.normal(0, 1.0, (20 * len(pts), 2))).astype(np.float32)
    yaw = rng.uniform(-np.pi, np.pi, len(xy)).astype(np.float32)
    args = (xy[:, 0], xy[:, 1], np.cos(yaw), np.sin(yaw), 0.5, 0.3)
    real = [collision.obb_overlap(*args, o.as_array(), xp=np) for o in track.obstacles]
    rows = np.asarray(data.obstacles)
    padded = [collision.obb_overlap(*args, rows[i], xp=np) for i in range(6)]
    assert np.any(real[0]) and not np.any(padded[3:])
    assert np.array_equal(np.any(real, axis=0), np.any(padded, axis=0))


def test_track_data_refuses_tracks_bigger_than_the_padding():
    with pytest.raises(InputError, match=r"'s' has 5 pieces \(4 segments plus the straight past the goal\)"):
        track_files.track_data(tracks.S_TRACK, max_pieces=4, max_obstacles=1)
    with pytest.raises(InputError, match="'s' has 1 obstacles, more than max_obstacles = 0"):
        track_files.track_data(tracks.S_TRACK, max_pieces=5, max_obstacles=0)
    with pytest.raises(InputError, match="at least one track"):
        track_files.stack_tracks([])


def test_vmap_over_stacked_tracks_matches_each_track_alone():
    pair = [tracks.OVAL_TRACK, GENERATED[1]]
    stacked = track_files.stack_tracks(pair, max_pieces=10, max_obstacles=4)
    assert stacked.pieces.x0.shape == (2, 10) and stacked.obstacles.shape == (2, 4, 5)
    assert stacked.length.shape == (2,) and np.allclose(stacked.length, [t.length for t in pair])
    q = jnp.stack([_queries(t, 300, i) for i, t in enumerate(pair)])
    window = 3

    def query(data, points, piece):
        return tracks.project(data.pieces, points, track_files.window_first(data, piece, window), window)

    batched_query, single_query = jax.jit(jax.vmap(query, in_axes=(0, 0, None))), jax.jit(query)
    for piece in (0, 2, 4):
        batched = batched_query(stacked, q, piece)
        for i, track in enumerate(pair):
            alone = _project(track.pieces(), q[i], piece, window)
            assert _equal([x[i] for x in batched], alone)
            single = track_files.track_data(track, 10, 4)  # the same padding, not stacked
            assert _equal(single_query(single, q[i], piece), alone)

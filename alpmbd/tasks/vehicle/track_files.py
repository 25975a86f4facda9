"""Tracks as data: JSON files, and fixed-size arrays that batch under ``vmap``.

JSON format (one object; lengths in metres, angles in radians, curvatures in 1/m)::

    {"name": "s", "start": [x, y, yaw],
     "segments": [[length, kappa], ...],
     "obstacles": [[cx, cy, half_length, half_width, yaw], ...]}

``obstacles`` may be omitted (no obstacle); any other field is an error. A file's
numbers are read back exactly (Python's shortest round-trip float repr), so
``load_track(save_track(t))`` equals ``t``.

:class:`TrackData` holds one track as arrays of fixed shapes: the pieces (segments plus
the straight past the goal) padded to ``max_pieces`` and the obstacles padded to
``max_obstacles``, each with a mask. Padding pieces have zero length and sit
:data:`FAR` metres away, padding obstacles are zero-size rectangles there, so neither
ever wins a nearest-point query nor overlaps a footprint near the track; a query window
must start at :func:`window_first` (which clips to the track's real piece count, as
:func:`~alpmbd.tasks.vehicle.tracks.project` does on the unpadded pieces) for results to be
identical to the unpadded track's.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import io, validation
from alpmbd.tasks.vehicle import seed_sets, tracks

Array = jax.Array
FIELDS = ("name", "start", "segments", "obstacles")
FAR = 1.0e6
"""Coordinate (m) of padding pieces and padding obstacles, on both axes."""


# -- JSON -----------------------------------------------------------------------------------
def track_to_json(track: tracks.Track) -> dict:
    """The JSON payload of a track (see the module docstring)."""
    return {
        "name": track.name,
        "start": [float(v) for v in track.start],
        "segments": [[float(L), float(k)] for L, k in track.segments],
        "obstacles": [[float(v) for v in (o.cx, o.cy, o.half_length, o.half_width, o.yaw)] for o in track.obstacles],
    }


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _numbers(value: Any, n: int) -> tuple[float, ...] | None:
    """``value`` as ``n`` floats when it is a list of ``n`` finite numbers, else None."""
    if isinstance(value, list) and len(value) == n and all(_is_number(v) for v in value):
        return tuple(float(v) for v in value)
    return None


def _show(value: Any) -> str:
    try:
        text = json.dumps(value)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def track_from_json(payload: Any, where: str = "track JSON") -> tracks.Track:
    """Parse a payload of :func:`track_to_json`'s format; ``where`` prefixes error messages.

    Raises :class:`~alpmbd.validation.InputError` naming the first bad field.
    """
    if not isinstance(payload, dict):
        raise validation.InputError(
            f"{where} must be a JSON object with fields {', '.join(FIELDS)}; got {_show(payload)}."
        )
    for key in payload:
        if key not in FIELDS:
            raise validation.InputError(f"{where}: unknown field {key!r}; the fields are {', '.join(FIELDS)}.")
    for key in FIELDS[:3]:
        if key not in payload:
            raise validation.InputError(f"{where}: field {key!r} is missing (required: name, start, segments).")
    name = payload["name"]
    if not isinstance(name, str) or not name:
        raise validation.InputError(f'{where}: "name" must be a non-empty string, got {_show(name)}.')
    start = _numbers(payload["start"], 3)
    if start is None:
        raise validation.InputError(
            f'{where}: "start" must be [x, y, yaw] (finite numbers), got {_show(payload["start"])}.'
        )
    raw_segments = payload["segments"]
    if not isinstance(raw_segments, list) or not raw_segments:
        raise validation.InputError(
            f'{where}: "segments" must be a non-empty list of [length, kappa], got {_show(raw_segments)}.'
        )
    segments = []
    for i, raw in enumerate(raw_segments):
        seg = _numbers(raw, 2)
        if seg is None or seg[0] <= 0:
            raise validation.InputError(f'{where}: "segments"[{i}] must be [length > 0, kappa], got {_show(raw)}.')
        segments.append(seg)
    raw_obstacles = payload.get("obstacles", [])
    if not isinstance(raw_obstacles, list):
        raise validation.InputError(
            f'{where}: "obstacles" must be a list of [cx, cy, half_length, half_width, yaw] rows, '
            f"got {_show(raw_obstacles)}."
        )
    obstacles = []
    for i, raw in enumerate(raw_obstacles):
        ob = _numbers(raw, 5)
        if ob is None or ob[2] <= 0 or ob[3] <= 0:
            raise validation.InputError(
                f'{where}: "obstacles"[{i}] must be [cx, cy, half_length > 0, half_width > 0, yaw], got {_show(raw)}.'
            )
        obstacles.append(tracks.Obstacle(*ob))
    return tracks.Track(name=name, start=start, segments=tuple(segments), obstacles=tuple(obstacles))


def save_track(track: tracks.Track, path: str | Path) -> Path:
    """Write ``track`` as JSON to ``path`` (atomically); returns ``path``."""
    io.write_json(path, track_to_json(track))
    return Path(path)


def load_track(path: str | Path) -> tracks.Track:
    """Read a track file; a missing, unreadable, non-JSON or malformed file raises ``InputError``."""
    where = f"track file {path}"
    if not Path(path).is_file():
        raise validation.InputError(f"{where} does not exist (or is not a file).")
    try:
        payload = io.read_json(path)
    except OSError as e:
        raise validation.InputError(f"{where} cannot be read: {e.strerror or e}.") from None
    except ValueError as e:  # json.JSONDecodeError, UnicodeDecodeError
        raise validation.InputError(f"{where} is not valid JSON: {e}.") from None
    return track_from_json(payload, where)


def generated_seed(text: str) -> int | None:
    """The seed of a generated track's name ``gen-<seed>`` (digits only), else None."""
    return int(text[4:]) if text.startswith("gen-") and text[4:].isdigit() else None


def resolve_track(spec: str | Path) -> tracks.Track:
    """A track by name: registered (``s``, ``oval``, ``eight``), generated (``gen-<seed>``,
    :func:`alpmbd.tasks.vehicle.seed_sets.track_from_seed`), or a track file whose path ends in ``.json``."""
    text = str(spec)
    if text in tracks.TRACKS:
        return tracks.TRACKS[text]
    if text.lower().endswith(".json"):
        return load_track(text)
    if (seed := generated_seed(text)) is not None:
        return seed_sets.track_from_seed(seed)
    raise validation.InputError(
        f"track must be one of {', '.join(tracks.TRACKS)}, gen-<seed> or a path ending in .json; got {text!r}."
    )


# -- fixed-size arrays ------------------------------------------------------------------------
class TrackData(NamedTuple):
    """One track as fixed-size arrays (add a leading axis with :func:`stack_tracks`).

    :func:`track_data` and :func:`stack_tracks` return host (NumPy) arrays, so they can be
    built (and cached) inside a ``jit`` trace; every ``jnp`` function accepts them, and a
    traced :class:`TrackData` (a batch under ``vmap``, a state's field) holds JAX arrays.

    Attributes:
      pieces: :class:`~alpmbd.tasks.vehicle.tracks.Pieces`, each ``(P,)`` float32; the first
        ``num_pieces`` are the track's (segments, then the straight past the goal), the rest
        zero-length pieces at ``(FAR, FAR)``.
      piece_mask: ``(P,)`` bool, True for the track's pieces.
      num_pieces: ``()`` int32, the number of real pieces (``len(segments) + 1``).
      obstacles: ``(M, 5)`` float32 rows ``[cx, cy, half_length, half_width, yaw]``; padding
        rows are ``[FAR, FAR, 0, 0, 0]``.
      obstacle_mask: ``(M,)`` bool, True for real obstacles.
      start: ``(3,)`` float32 start pose ``[x, y, yaw]``.
      length: ``()`` float32 path length (m), goal at ``s = length``.
    """

    pieces: tracks.Pieces
    piece_mask: Array
    num_pieces: Array
    obstacles: Array
    obstacle_mask: Array
    start: Array
    length: Array


def track_data(track: tracks.Track, max_pieces: int, max_obstacles: int, extension: float = 50.0) -> TrackData:
    """``track`` padded to ``max_pieces`` pieces (its segments + 1) and ``max_obstacles`` obstacles.

    The real pieces are exactly ``track.pieces(extension)``.
    """
    validation.check_int_at_least("max_pieces", max_pieces, 2)
    validation.check_int_at_least("max_obstacles", max_obstacles, 0)
    K, M = len(track.segments) + 1, len(track.obstacles)
    if K > max_pieces:
        raise validation.InputError(
            f"track {track.name!r} has {K} pieces ({K - 1} segments plus the straight past the goal), "
            f"more than max_pieces = {max_pieces}."
        )
    if M > max_obstacles:
        raise validation.InputError(
            f"track {track.name!r} has {M} obstacles, more than max_obstacles = {max_obstacles}."
        )
    real = track.piece_table(extension)
    pad = max_pieces - K
    total = np.float32(real.s0[-1] + real.length[-1])
    fill = {"x0": FAR, "y0": FAR, "th0": 0.0, "length": 0.0, "kappa": 0.0, "s0": total}
    pieces = tracks.Pieces(
        **{f: np.concatenate([getattr(real, f), np.full((pad,), v, np.float32)]) for f, v in fill.items()}
    )
    obstacles = np.zeros((max_obstacles, 5), np.float32)
    obstacles[:, :2] = FAR
    for i, o in enumerate(track.obstacles):
        obstacles[i] = o.as_array()
    return TrackData(
        pieces=pieces,
        piece_mask=np.arange(max_pieces) < K,
        num_pieces=np.int32(K),
        obstacles=obstacles,
        obstacle_mask=np.arange(max_obstacles) < M,
        start=np.asarray(track.start, np.float32),
        length=np.float32(track.length),
    )


def window_first(data: TrackData, piece: Array | int, window: int) -> Array:
    """First piece of a ``window``-piece query at ``piece``, clipped to the real pieces (int32).

    Pass it as ``first`` to :func:`~alpmbd.tasks.vehicle.tracks.project` or
    :func:`~alpmbd.tasks.vehicle.tracks.piece_frames` on ``data.pieces``: the window then holds
    the same pieces as on the unpadded track, so every result is the same.
    """
    return jnp.clip(jnp.asarray(piece, jnp.int32), 0, jnp.maximum(data.num_pieces - window, 0))


def stack_tracks(
    track_list: Sequence[tracks.Track], max_pieces: int | None = None, max_obstacles: int | None = None
) -> TrackData:
    """:func:`track_data` of each track, stacked on a new leading axis (default padding: the largest track)."""
    if not track_list:
        raise validation.InputError("stack_tracks needs at least one track, got an empty list.")
    if max_pieces is None:
        max_pieces = max(len(t.segments) + 1 for t in track_list)
    if max_obstacles is None:
        max_obstacles = max(len(t.obstacles) for t in track_list)
    datas = [track_data(t, max_pieces, max_obstacles) for t in track_list]
    return jax.tree_util.tree_map(lambda *xs: np.stack(xs), *datas)

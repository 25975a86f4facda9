"""Named sets of tracks for evaluation: ``--tracks`` values and what they resolve to.

A ``--tracks`` value is a comma-separated list of *groups*: a named set of generated
tracks (below), a registered track (``s``, ``oval``, ``eight``), a generated one
(``gen-<seed>``) or a ``.json`` track file.

| group | tracks | use |
| --- | --- | --- |
| ``val`` | 50, seeds 20_000 .. 20_049 | every choice after training (the default of ``evaluate`` and ``sweep``) |
| ``dev`` | 50, seeds 10_000 .. 10_049 | development: the former test set, already looked at |
| ``test`` | 100, seeds 30_000 .. 30_099 | sealed: evaluated once, for the final candidate |
| ``ood`` | 40, seeds 40_000 .. 40_039 of ``seed_sets.OOD_CONFIG`` | sealed, a shifted distribution |

Every set is pinned by :func:`set_hash` (``tests/test_track_sets.py``): a change of the
generator or of NumPy's stream that would silently swap a set fails there. A ``--tracks``
value that names one track twice, also under another name (``gen-010003`` is
``gen-10003``, and a ``dev`` track is also in ``dev``), is refused.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Sequence

from alpmbd import validation
from alpmbd.tasks.vehicle import seed_sets, track_files
from alpmbd.tasks.vehicle import tracks as tracks_lib

VALIDATION_GROUP = "val"
"""The ``--tracks`` name of the 50 validation tracks: every choice is made on them."""

DEV_GROUP = "dev"
"""The ``--tracks`` name of the 50 development tracks (the former test set)."""

TEST_GROUP = "test"
"""The ``--tracks`` name of the 100 sealed test tracks."""

OOD_GROUP = "ood"
"""The ``--tracks`` name of the 40 sealed out-of-distribution tracks."""

TRACK_GROUPS: dict[str, Callable[[], tuple[tracks_lib.Track, ...]]] = {
    VALIDATION_GROUP: seed_sets.validation_tracks,
    DEV_GROUP: seed_sets.dev_tracks,
    TEST_GROUP: seed_sets.test_tracks,
    OOD_GROUP: seed_sets.ood_tracks,
}
"""Named sets of generated tracks that ``--tracks`` accepts beside single tracks."""

SEALED_GROUPS: tuple[str, ...] = (TEST_GROUP, OOD_GROUP)
"""Sets evaluated once, for the final candidate; a result on them says so (:func:`sealed_notice`)."""


def geometry_key(track: tracks_lib.Track) -> str:
    """A track's geometry as canonical JSON (its name left out): equal for the same track under two names."""
    payload = track_files.track_to_json(track)
    payload.pop("name")
    return json.dumps(payload, sort_keys=True)


def set_hash(track_list: Sequence[tracks_lib.Track]) -> str:
    """SHA-256 (hex) of the tracks' canonical JSON, names and order included: pins a set's contents."""
    text = json.dumps([track_files.track_to_json(t) for t in track_list], sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def parse_tracks(spec: str) -> tuple[str, ...]:
    """The groups of a ``--tracks`` value: comma-separated ``val``, ``dev``, ``test``, ``ood``, ``s``,
    ``oval``, ``eight``, ``gen-<seed>`` (seed below 2^32) or ``*.json``.

    Checks the names only (files are read, and repeated tracks found, by :func:`resolve_tracks`).
    """
    parts = tuple(p.strip() for p in str(spec).split(","))
    allowed = (*TRACK_GROUPS, *tracks_lib.TRACKS)
    for part in parts:
        seed = track_files.generated_seed(part)
        if part not in allowed and not part.lower().endswith(".json") and seed is None:
            raise validation.InputError(
                f"tracks must be {', '.join(allowed)}, gen-<seed> or a path ending in .json (comma-separated); "
                f"got {part!r}."
            )
        if seed is not None and seed > seed_sets.MAX_SEED:
            raise validation.InputError(
                f"tracks names {part!r}, whose seed must lie in [0, 2^32 - 1 = {seed_sets.MAX_SEED}]."
            )
    seen = [p for i, p in enumerate(parts) if p in parts[:i]]
    if seen:
        raise validation.InputError(f"tracks lists {seen[0]!r} more than once; give each track group once.")
    return parts


def resolve_tracks(spec: str) -> tuple[tuple[tracks_lib.Track, ...], tuple[str, ...]]:
    """``(tracks, group of each track)`` of a ``--tracks`` value.

    Raises:
      InputError: an unknown name, a bad file, or one track given twice (the same geometry
        under two names or in two groups).
    """
    all_tracks: list[tracks_lib.Track] = []
    groups: list[str] = []
    where: dict[str, str] = {}
    for group in parse_tracks(spec):
        members = TRACK_GROUPS[group]() if group in TRACK_GROUPS else (track_files.resolve_track(group),)
        for track in members:
            key = geometry_key(track)
            if key in where:
                raise validation.InputError(
                    f"tracks gives the track {track.name!r} twice (in {where[key]!r} and in {group!r}); "
                    "give each track once."
                )
            where[key] = group
        all_tracks += members
        groups += [group] * len(members)
    return tuple(all_tracks), tuple(groups)


def sealed_notice(groups: Sequence[str]) -> str | None:
    """The sentence a result on sealed sets carries, or None when it touches none."""
    opened = [g for g in dict.fromkeys(groups) if g in SEALED_GROUPS]
    if not opened:
        return None
    return (
        f"this result opens the sealed set(s) {', '.join(opened)}: report it for the final candidate only, "
        "and choose nothing on it (choices are made on val)."
    )

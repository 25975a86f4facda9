"""Named sets of tracks for evaluation: ``--tracks`` values and what they resolve to.

A ``--tracks`` value is a comma-separated list of *groups*: ``test`` (the 50 held-out
generated tracks), ``val`` (the 20 validation tracks, for choices made after training),
a registered track (``s``, ``oval``, ``eight``), a generated one (``gen-<seed>``) or a
``.json`` track file.
"""

from __future__ import annotations

from alpmbd import validation
from alpmbd.tasks import track_gen, track_io
from alpmbd.tasks import tracks as tracks_lib

TEST_GROUP = "test"
"""The ``--tracks`` name of the 50 held-out generated tracks (:func:`alpmbd.tasks.track_gen.test_tracks`)."""

VALIDATION_GROUP = "val"
"""The ``--tracks`` name of the 20 validation tracks (:func:`alpmbd.tasks.track_gen.validation_tracks`)."""

TRACK_GROUPS = {TEST_GROUP: track_gen.test_tracks, VALIDATION_GROUP: track_gen.validation_tracks}
"""Named sets of generated tracks that ``--tracks`` accepts beside single tracks."""


def parse_tracks(spec: str) -> tuple[str, ...]:
    """The groups of a ``--tracks`` value: comma-separated ``test``, ``val``, ``s``, ``oval``, ``eight``,
    ``gen-<seed>`` or ``*.json``.

    Checks the names only (files are read by :func:`resolve_tracks`).
    """
    parts = tuple(p.strip() for p in str(spec).split(","))
    allowed = (*TRACK_GROUPS, *tracks_lib.TRACKS)
    for part in parts:
        if part not in allowed and not part.lower().endswith(".json") and track_io.generated_seed(part) is None:
            raise validation.InputError(
                f"tracks must be {', '.join(allowed)}, gen-<seed> or a path ending in .json (comma-separated); "
                f"got {part!r}."
            )
    seen = [p for i, p in enumerate(parts) if p in parts[:i]]
    if seen:
        raise validation.InputError(f"tracks lists {seen[0]!r} more than once; give each track group once.")
    return parts


def resolve_tracks(spec: str) -> tuple[tuple[tracks_lib.Track, ...], tuple[str, ...]]:
    """``(tracks, group of each track)`` of a ``--tracks`` value; an unknown name or a bad file raises InputError."""
    all_tracks: list[tracks_lib.Track] = []
    groups: list[str] = []
    for group in parse_tracks(spec):
        members = TRACK_GROUPS[group]() if group in TRACK_GROUPS else (track_io.resolve_track(group),)
        all_tracks += members
        groups += [group] * len(members)
    return tuple(all_tracks), tuple(groups)

"""Named generated tracks: ``gen-<seed>``, the fixed evaluation sets and the training bank.

A generated track is :func:`~alpmbd.tasks.vehicle.generator.random_track` of the key of an
integer seed, named ``gen-<seed>`` (:func:`track_from_seed`).

**The sets** (seed ranges, disjoint; every set's tracks are pinned by a hash in
``tests/test_track_sets.py``):

* training: ``[0, 10_000)`` (:data:`TRAINING_SEED_RANGE`; :func:`training_track`,
  :func:`training_bank`);
* ``dev``: :data:`DEV_SEEDS` (10_000 .. 10_049), the former test set: results on it were
  looked at while the shipped policy was made, so it is for development, not for claims;
* ``val``: :data:`VALIDATION_SEEDS` (20_000 .. 20_049), where every choice after training
  is made (temperature, ``sigma_init``, observation, network, ``w_T``, which run ships);
* ``test``: :data:`TEST_SEEDS` (30_000 .. 30_099), sealed: evaluated once, for the final
  candidate;
* ``ood``: :data:`OOD_SEEDS` (40_000 .. 40_039) drawn from :data:`OOD_CONFIG`, a shifted
  distribution (longer tracks, 2 to 5 obstacles, half the spacing, obstacles on sharper
  bends and just after the start), sealed like ``test``.

Units: metres and radians. Tracks are generated on the host, once per seed (the sets and
the bank are cached).
"""

from __future__ import annotations

import functools

import jax

from alpmbd import validation
from alpmbd.tasks.vehicle import tracks
from alpmbd.tasks.vehicle.generator import TrackGenConfig, random_track

DEV_SEEDS: tuple[int, ...] = tuple(range(10_000, 10_050))
"""The development tracks (the former test set, looked at while the shipped policy was made)."""

VALIDATION_SEEDS: tuple[int, ...] = tuple(range(20_000, 20_050))
"""The validation tracks: every choice after training is made on them; disjoint from the others."""

TEST_SEEDS: tuple[int, ...] = tuple(range(30_000, 30_100))
"""The sealed test tracks: ``track_from_seed(s)`` for these 100 seeds, evaluated once for the final candidate."""

OOD_SEEDS: tuple[int, ...] = tuple(range(40_000, 40_040))
"""The sealed out-of-distribution tracks: ``track_from_seed(s, OOD_CONFIG)`` for these 40 seeds."""

MAX_SEED = 2**32 - 1
"""The largest generated-track seed (``jax.random.key`` keeps 32 bits of a seed)."""

TRAINING_SEED_RANGE: tuple[int, int] = (0, 10_000)
"""Training tracks are ``track_from_seed(s)`` with ``s`` in ``[low, high)``, disjoint from every evaluation set."""

OOD_CONFIG = TrackGenConfig(
    length_range=(60.0, 100.0),
    max_obstacles=5,
    min_obstacles=2,
    obstacle_spacing=3.0,
    obstacle_max_kappa=0.2,
    along_margin=1.0,
    start_clearance=2.0,
)
"""The shifted generator of the ``ood`` set: tracks 60-100 m long (30-60 m in training), 2 to 5
obstacles (0 to 3), 3 m of path between obstacles (6 m), obstacles on pieces curving up to
0.2 per m (0.125) with 1 m of margin (1.5 m), and the first obstacle as close as 2 m after the
start (6 m), so some episodes start just before an obstacle. The gap rule still holds: every
obstacle leaves a corridor of ``min_gap`` free, so no road is blocked."""


# -- generated tracks by seed ---------------------------------------------------------------
def track_from_seed(seed: int, config: TrackGenConfig = TrackGenConfig()) -> tracks.Track:
    """The generated track of an integer seed in ``[0, 2^32)``, named ``gen-<seed>``.

    Raises :class:`~alpmbd.validation.InputError` for a seed outside that range (``jax.random.key``
    keeps 32 bits, so a larger seed would silently repeat a smaller one's track).
    """
    validation.check_int_at_least("seed", seed, 0)
    if int(seed) > MAX_SEED:
        raise validation.InputError(f"a generated track's seed must lie in [0, 2^32 - 1 = {MAX_SEED}], got {seed}.")
    return random_track(jax.random.key(int(seed)), config, name=f"gen-{int(seed)}")


def training_seed(key: jax.Array) -> int:
    """A training seed drawn uniformly from :data:`TRAINING_SEED_RANGE` (never one of an evaluation set)."""
    return int(jax.random.randint(key, (), *TRAINING_SEED_RANGE))


def training_track(key: jax.Array, config: TrackGenConfig = TrackGenConfig()) -> tracks.Track:
    """A random training track: :func:`track_from_seed` of :func:`training_seed`."""
    return track_from_seed(training_seed(key), config)


@functools.lru_cache(maxsize=8)
def _tracks_of(seeds: tuple[int, ...], config: TrackGenConfig) -> tuple[tracks.Track, ...]:
    return tuple(track_from_seed(s, config) for s in seeds)


def dev_tracks() -> tuple[tracks.Track, ...]:
    """The 50 development tracks of :data:`DEV_SEEDS`, in order (the former test set)."""
    return _tracks_of(DEV_SEEDS, TrackGenConfig())


def validation_tracks() -> tuple[tracks.Track, ...]:
    """The 50 validation tracks of :data:`VALIDATION_SEEDS`, in order (every choice after training)."""
    return _tracks_of(VALIDATION_SEEDS, TrackGenConfig())


def test_tracks() -> tuple[tracks.Track, ...]:
    """The 100 sealed test tracks of :data:`TEST_SEEDS`, in order (call it as ``seed_sets.test_tracks()``)."""
    return _tracks_of(TEST_SEEDS, TrackGenConfig())


test_tracks.__test__ = False  # not a pytest test, even when imported into a test module


def ood_tracks() -> tuple[tracks.Track, ...]:
    """The 40 sealed out-of-distribution tracks of :data:`OOD_SEEDS` from :data:`OOD_CONFIG`, in order."""
    return _tracks_of(OOD_SEEDS, OOD_CONFIG)


@functools.lru_cache(maxsize=4)
def training_bank(count: int, config: TrackGenConfig = TrackGenConfig()) -> tuple[tracks.Track, ...]:
    """The first ``count`` training tracks, seeds ``0 .. count - 1`` (a fixed bank; training draws one per episode).

    Cached: generating a track takes a few milliseconds on the host.
    """
    low, high = TRAINING_SEED_RANGE
    validation.check_int_at_least("train_tracks", count, 1)
    if count > high - low:
        raise validation.InputError(
            f"train_tracks must be at most {high - low} (the training seed range), got {count}."
        )
    return tuple(track_from_seed(s, config) for s in range(low, low + count))

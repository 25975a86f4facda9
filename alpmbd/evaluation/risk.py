"""Risk, not only means: a controller against a comparator on the same episodes.

An *episode record* is a dict with ``track_index``, ``seed``, ``reward`` (None when not
finite) and ``collision_steps`` (what :func:`alpmbd.evaluation.batched_episodes.evaluate_episodes`
writes; Table II's per-seed rows are mapped to the same fields). Episodes of two
controllers pair by ``(track_index, seed)``: the same track, start and key.

:func:`compare` gives, for ``a`` against ``b`` (ALP against a fixed schedule):

* ``difference``: the paired regret's mean and 95% Student-t interval
  (:func:`~alpmbd.evaluation.statistics.t_interval`). With several seeds per track, the
  episodes of a track are averaged first and the interval is taken over tracks (``n`` =
  tracks): the seeds of one track are not independent samples of the track distribution;
* ``worst``: the worst single episode's difference (most negative), with its track and seed;
* ``tail_mean``: the mean of the worst :data:`TAIL_FRACTION` of the episode differences
  (at least one episode);
* ``a_collides_only``: episodes where ``a`` collides and ``b`` does not (``b_collides_only``
  the other way round).

:func:`episode_risk` gives the same tail numbers of one controller's own episode rewards.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np

from alpmbd.evaluation import statistics

TAIL_FRACTION = 0.1
"""The share of worst episodes averaged by ``tail_mean`` (the worst 10%)."""


def tail_mean(values: Iterable[float], fraction: float = TAIL_FRACTION) -> float | None:
    """The mean of the lowest ``ceil(fraction * n)`` values (at least one); None without values."""
    vals = np.sort(np.asarray([float(v) for v in values if v is not None], np.float64))
    if vals.size == 0:
        return None
    k = max(1, math.ceil(fraction * vals.size))
    return float(vals[:k].mean())


def _by_episode(records: Sequence[dict]) -> dict[tuple[int, int], dict]:
    return {(int(r["track_index"]), int(r["seed"])): r for r in records}


def per_track_mean(pairs: dict[tuple[int, int], float]) -> list[float]:
    """The mean over seeds of each track's values, in track order: ``{(track, seed): x} -> [x_track]``."""
    tracks: dict[int, list[float]] = {}
    for (track, _), x in sorted(pairs.items()):
        tracks.setdefault(track, []).append(x)
    return [float(np.mean(xs)) for xs in tracks.values()]


def units(values: dict[tuple[int, int], float], by_track: bool = True) -> tuple[list[float], str]:
    """``({(track, seed): x} -> (samples, unit))``: a track's seeds averaged when some track has several
    (unit ``"track"``), else the episodes themselves (``"episode"``)."""
    if by_track and len({t for t, _ in values}) < len(values):
        return per_track_mean(values), "track"
    return [values[k] for k in sorted(values)], "episode"


def episode_risk(records: Sequence[dict]) -> dict:
    """``{"worst", "worst_episode", "tail_mean"}`` of one controller's episode rewards (None without any)."""
    finite = [r for r in records if r["reward"] is not None]
    if not finite:
        return {"worst": None, "worst_episode": None, "tail_mean": None}
    worst = min(finite, key=lambda r: r["reward"])
    return {
        "worst": float(worst["reward"]),
        "worst_episode": {"track_index": int(worst["track_index"]), "seed": int(worst["seed"])},
        "tail_mean": tail_mean(r["reward"] for r in finite),
    }


def compare(a: Sequence[dict], b: Sequence[dict], level: float = 0.95, by_track: bool = True) -> dict:
    """``a`` against ``b`` on the episodes both ran (the module docstring lists the fields).

    ``by_track=False`` takes the interval over episodes even with several seeds per track
    (Table II: one track, its seeds the samples).

    Returns:
      ``{"difference": {"mean", "low", "high", "n"}, "unit": "track" | "episode", "episodes",
      "worst": {"difference", "track_index", "seed"} | None, "tail_mean", "a_collides_only",
      "b_collides_only"}``. ``unit`` says what the interval is over (``track`` when some
      track has more than one seed). Episodes where either reward is not finite are left
      out of the reward numbers but counted for collisions.
    """
    ea, eb = _by_episode(a), _by_episode(b)
    shared = sorted(ea.keys() & eb.keys())
    diffs = {
        k: float(ea[k]["reward"]) - float(eb[k]["reward"])
        for k in shared
        if ea[k]["reward"] is not None and eb[k]["reward"] is not None
    }
    samples, unit = units(diffs, by_track)
    worst_key = min(diffs, key=lambda k: diffs[k]) if diffs else None
    a_col = {k for k in shared if (ea[k]["collision_steps"] or 0) > 0}  # None: a task without collisions
    b_col = {k for k in shared if (eb[k]["collision_steps"] or 0) > 0}
    return {
        "difference": statistics.t_interval(samples, level),
        "unit": unit,
        "episodes": len(diffs),
        "worst": None
        if worst_key is None
        else {"difference": diffs[worst_key], "track_index": worst_key[0], "seed": worst_key[1]},
        "tail_mean": tail_mean(diffs.values()),
        "a_collides_only": len(a_col - b_col),
        "b_collides_only": len(b_col - a_col),
    }


def format_comparison(name: str, c: dict) -> str:
    """One markdown table row: comparator, paired mean [interval], worst episode, worst 10%, collides-only counts."""
    d = c["difference"]
    if d["mean"] is None:
        return f"| {name} | - | - | - | {c['a_collides_only']} | {c['b_collides_only']} |"
    interval = "" if d["low"] is None else f" [{d['low']:.2f}, {d['high']:.2f}]"
    worst = c["worst"]
    return (
        f"| {name} | {d['mean']:+.2f}{interval} (n={d['n']} {c['unit']}s) | {worst['difference']:+.2f} "
        f"(track {worst['track_index']}, seed {worst['seed']}) | {c['tail_mean']:+.2f} | {c['a_collides_only']} | "
        f"{c['b_collides_only']} |"
    )


TABLE_HEADER = (
    "| comparator | paired difference, mean [95% t CI] | worst episode | mean of worst 10% | "
    "episodes only ALP collides | episodes only comparator collides |\n| --- | --- | --- | --- | --- | --- |"
)
"""The header of :func:`format_comparison`'s rows."""

"""What ``alpmbd evaluate`` writes and reads back: the summary of episode records, the ``summary.json`` payload,
its one-line description, and reading another evaluation folder as a comparator on the same episodes."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from alpmbd import records, validation
from alpmbd.evaluation import risk, statistics, track_sets
from alpmbd.evaluation.batched_episodes import (
    Scheduler,
)
from alpmbd.evaluation.track_sets import (
    resolve_tracks,
)


# -- summaries ------------------------------------------------------------------------------------
def summarize(records: Sequence[dict]) -> dict:
    """Summary over episode records (each episode weighs the same).

    ``reward``: mean with its 95% Student-t interval (:func:`~alpmbd.evaluation.statistics.t_interval`,
    non-finite episodes left out; with several seeds per track, over the tracks' means);
    ``worst_reward`` and ``tail_mean_reward`` (the mean of the worst 10% of episodes,
    :mod:`~alpmbd.evaluation.risk`); ``collision_rate``: fraction of episodes with at
    least one collision step; ``mean_collision_steps``, ``goal_rate``, ``mean_T``,
    ``mean_sigma_max``, ``mean_ms_per_step``, ``guard_fire_rate``, ``fallback_rate``: means over
    episodes (``mean_T`` and ``mean_ms_per_step`` include a guard's fallback solves);
    ``nonfinite_episodes``: a count.
    """
    n = len(records)

    def mean(name: str) -> float | None:
        vals = [r[name] for r in records if r.get(name) is not None]  # records before a field existed lack it
        return float(np.mean(vals)) if vals else None

    rewards = {(r["track_index"], r["seed"]): r["reward"] for r in records if r["reward"] is not None}
    samples, unit = risk.units(rewards)
    tail = risk.episode_risk(records)
    return {
        "episodes": n,
        "reward": statistics.t_interval(samples),
        "reward_unit": unit,
        "worst_reward": tail["worst"],
        "worst_episode": tail["worst_episode"],
        "tail_mean_reward": tail["tail_mean"],
        "collision_rate": float(np.mean([r["collision_steps"] > 0 for r in records])),
        "mean_collision_steps": mean("collision_steps"),
        "goal_rate": float(np.mean([r["reached_goal"] for r in records])),
        "mean_T": mean("mean_T"),
        "mean_sigma_max": mean("mean_sigma_max"),
        "mean_ms_per_step": mean("ms_per_step"),
        "nonfinite_episodes": int(sum(r["nonfinite"] for r in records)),
        "guard_fire_rate": mean("guard_fire_rate"),
        "fallback_rate": mean("fallback_rate"),
    }


def summary_payload(scheduler: Scheduler, result: dict) -> dict:
    """``summary.json``: the scheduler, its summary (and per group if several), latency table, wall time,
    and ``sealed`` (:func:`~alpmbd.evaluation.track_sets.sealed_notice`: None unless a sealed set ran)."""
    records = result["episodes"]
    groups = list(dict.fromkeys(r["group"] for r in records))
    per_group = {g: summarize([r for r in records if r["group"] == g]) for g in groups} if len(groups) > 1 else {}
    return {
        "sealed": track_sets.sealed_notice(groups),
        "method": scheduler.label,
        "scheduler": scheduler.describe(),
        "summary": summarize(records),
        "groups": per_group,
        "latency_ms": result["latency_ms"],
        "wall_s": result["wall_s"],
        "num_steps": result["num_steps"],
        "batch": result["batch"],
        "backend": result["backend"],
        "track_groups": groups,
    }


def describe_point(payload: dict) -> str:
    """``LP-MBD (T=17, sigma_max=1.8)``-style name of a summary payload's scheduler."""
    s = payload["scheduler"]
    if s["kind"] in ("fixed", "best_of"):
        params = "".join(f", {k}={v:g}" for k, v in s["params"].items())
        return f"{payload['method']} (T={s['T']}{params})"
    if s["kind"] == "oracle":
        how = "" if s.get("outcome") is None else f", {s['outcome']} every {s['segment']} steps"
        return f"{payload['method']} (T in {s['Ts']}, sigma_max in {s['sigmas']}, tolerance {s['tolerance']:g}{how})"
    seed = "" if s.get("seed") is None else f", seed {s['seed']}"
    return f"{payload['method']} ({records.run_name(s['path'])}{seed})"


def _num(x: float | None, fmt: str) -> str:
    return "n/a" if x is None else format(x, fmt)


def format_summary(payload: dict) -> str:
    """One line: method, episodes, reward with its 95% interval, collision and goal rates, mean T, ms per step."""
    s = payload["summary"]
    r = s["reward"]
    reward = statistics.format_interval(r, prefix="95% CI ")
    return (
        f"{describe_point(payload)} on {','.join(payload['track_groups'])}: {s['episodes']} episodes, "
        f"reward {reward}, worst episode {_num(s.get('worst_reward'), '.2f')}, "
        f"worst 10% {_num(s.get('tail_mean_reward'), '.2f')}, collision rate {s['collision_rate']:.2f} "
        f"({_num(s['mean_collision_steps'], '.2f')} "
        f"steps/episode), goal rate {s['goal_rate']:.2f}, mean T {_num(s['mean_T'], '.2f')}, "
        f"{_num(s['mean_ms_per_step'], '.2f')} ms/step (measured), {payload['wall_s']['total']:.1f} s wall"
    )


ORACLE_OUTCOMES = ("plan", "lookahead")
"""What ``--oracle`` judges a choice by (:class:`EvaluateConfig`)."""

EPISODE_SETTINGS = ("tracks", "seeds", "seed", "num_samples", "horizon", "temperature")
"""Settings two evaluations must share to be on the same episodes."""
TASK_EPISODE_SETTINGS = ("task", "episodes", "seed", "num_samples", "horizon", "temperature")
"""The same for two evaluations on a non-vehicle task (its ``task_options`` must also agree)."""


def _task_options(config: dict) -> dict:
    """A config's ``task_options`` (a dict, or JSON's list of pairs) as a dict of text values."""
    given = config.get("task_options") or {}
    return {str(k): str(v) for k, v in (given.items() if isinstance(given, dict) else given)}


def read_evaluation(path: str | Path, ours: dict, who: str = "this run") -> dict:
    """The ``summary.json`` payload of an ``alpmbd evaluate`` folder, with its ``episodes`` added.

    Args:
      path: the folder, or a packed one in a book (``BOOK.jsonl#NAME``, :mod:`alpmbd.records`).
      ours: the settings it must share (:data:`EPISODE_SETTINGS` of a config as a dict; on a
        non-vehicle ``task``, :data:`TASK_EPISODE_SETTINGS` and the ``task_options``).
      who: how errors name the run asking, e.g. ``"the sweep"``.

    Raises:
      InputError: unreadable files, other episode settings, or another number of episodes
        than ``ours`` implies.
    """
    try:
        run = records.read_run(path, ("summary", "config"))
        summary, their = run["summary"], run["config"]
    except (OSError, ValueError):
        raise validation.InputError(f"{path} holds an unreadable summary.json or config.json.") from None
    on_task = ours.get("task", "vehicle") != "vehicle"
    for key in TASK_EPISODE_SETTINGS if on_task else EPISODE_SETTINGS:
        if their.get(key, "vehicle" if key == "task" else None) != ours[key]:
            raise validation.InputError(
                f"the evaluation in {path} has {key}={their.get(key)!r}, {who} {key}={ours[key]!r}; "
                f"evaluate it on {who}'s episodes."
            )
    if on_task and _task_options(their) != _task_options(ours):
        raise validation.InputError(
            f"the evaluation in {path} has task options {_task_options(their)}, {who} {_task_options(ours)}; "
            f"evaluate it on {who}'s episodes."
        )
    expected = ours["episodes"] if on_task else len(resolve_tracks(ours["tracks"])[0]) * ours["seeds"]
    if summary.get("summary", {}).get("episodes") != expected:
        raise validation.InputError(
            f"the evaluation in {path} has {summary.get('summary', {}).get('episodes')} episodes, {who} "
            f"{expected}; evaluate it on {who}'s episodes."
        )
    try:
        summary["episodes"] = records.read_run(path, ("episodes",))["episodes"]["episodes"]
    except (OSError, ValueError, KeyError, TypeError):
        raise validation.InputError(f"{path} holds no readable episodes.json (alpmbd evaluate writes one).") from None
    return summary

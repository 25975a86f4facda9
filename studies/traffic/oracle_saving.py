"""The oracle's compute saving and the share of it each candidate captures, on one traffic set (markdown).

Run from the repository root:
``python studies/traffic/oracle_saving.py BOOK ORACLE CANDIDATE[,CANDIDATE...] [--front PREFIX]``.
``BOOK`` is a study's book of ``alpmbd evaluate`` runs on one set, ``ORACLE`` the oracle's run in it and each
``CANDIDATE`` a run (seeds joined by commas are averaged per scenario, as one candidate). The fixed schedules are
the book's runs named ``PREFIX<...>-T<T>`` (default ``guard-cem-``: guarded fixed CEM, the front ACEM runs on).

The saving is :func:`alpmbd.evaluation.sweep_target.compute_saving`'s: the levels per step a controller spends
below the best fixed schedule (by mean reward) when its mean reward reaches that schedule's, and none when it
does not reach it; a candidate's share is its saving over the oracle's (0 when it saves none). Beside it, as a
description only: the ``T`` the fixed front needs for the controller's mean reward, read off the straight line
between the two front points around it (not paired, no interval), and the levels saved against that.
Differences against the best fixed schedule are paired by scenario (every run drives the same scenarios with
the same keys).
"""

import argparse
from pathlib import Path

import numpy as np

from alpmbd import records
from alpmbd.evaluation import risk, statistics
from alpmbd.evaluation.sweep_target import compute_saving


def averaged(book: dict, names: list[str]) -> tuple[dict, list[dict]]:
    """The summary-like numbers and the per-scenario episodes of ``names`` averaged per scenario."""
    runs = [book[n]["episodes"]["episodes"] for n in names]
    episodes = []
    for rows in zip(*runs, strict=True):
        episodes.append(
            {
                **rows[0],
                "reward": float(np.mean([r["reward"] for r in rows])),
                "mean_T": float(np.mean([r["mean_T"] for r in rows])),
                "collision_steps": max(r["collision_steps"] or 0 for r in rows),
            }
        )
    summaries = [book[n]["summary"]["summary"] for n in names]
    summary = {
        "mean_T": float(np.mean([s["mean_T"] for s in summaries])),
        "reward": {"mean": float(np.mean([s["reward"]["mean"] for s in summaries]))},
        "collision_rate": float(np.mean([s["collision_rate"] for s in summaries])),
        "worst_reward": float(min(s["worst_reward"] for s in summaries)),
    }
    return summary, episodes


def front_T(front: list[tuple[float, float]], reward: float) -> float | None:
    """The mean ``T`` at which the front ``[(mean T, reward)]`` (sorted by ``T``) reaches ``reward``, on the straight
    line between its points; None outside the front's rewards."""
    for (t0, r0), (t1, r1) in zip(front, front[1:], strict=False):
        if min(r0, r1) <= reward <= max(r0, r1) and r1 != r0:
            return t0 + (reward - r0) / (r1 - r0) * (t1 - t0)
    return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("book")
    parser.add_argument("oracle")
    parser.add_argument("candidates", nargs="+", help="runs; seeds of one candidate joined by commas")
    parser.add_argument("--front", default="guard-cem-", help="name prefix of the fixed schedules [guard-cem-]")
    args = parser.parse_args()
    book = records.read_book(Path(args.book))
    fixed = {n: averaged(book, [n]) for n in book if n.startswith(args.front)}
    if not fixed:
        raise SystemExit(f"{args.book} holds no run named {args.front}*; give --front the fixed schedules' prefix.")
    ranked = sorted(fixed.items(), key=lambda kv: kv[1][0]["mean_T"])
    front = [(s["mean_T"], s["reward"]["mean"]) for _, (s, _) in ranked]
    best_name, (best, best_eps) = max(fixed.items(), key=lambda kv: kv[1][0]["reward"]["mean"])
    payload = lambda s: {"summary": s}  # noqa: E731  (compute_saving reads summary.reward.mean and mean_T)
    oracle = averaged(book, [args.oracle])
    o_saving = compute_saving(payload(best), payload(oracle[0]))

    print(f"### The oracle's compute saving on {args.book} (made by studies/traffic/oracle_saving.py)\n")
    print(
        f"Fixed schedules: the runs named `{args.front}*` ("
        + ", ".join(f"{n} {s['mean_T']:.2f} / {s['reward']['mean']:.2f}" for n, (s, _) in ranked)
        + f"; mean T / reward). The best by mean reward: {best_name}.\n"
    )
    print(
        "| controller | mean T | reward | worst | collision rate | minus the best fixed, paired (95% t CI) | "
        "saving at the best's reward (levels) | share of the oracle's | front T at its reward | levels below it |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for label in [args.oracle, *args.candidates]:
        s, eps = oracle if label == args.oracle else averaged(book, label.split(","))
        diff = risk.compare(eps, best_eps)["difference"]
        saving = compute_saving(payload(best), payload(s))
        if label == args.oracle:
            share = "-"
        elif not o_saving or o_saving <= 0:
            share = "no oracle saving"
        else:
            share = f"{max(saving or 0.0, 0.0) / o_saving:.2f}"
        t_front = front_T(front, s["reward"]["mean"])
        below = "-" if t_front is None else f"{t_front - s['mean_T']:.2f}"
        print(
            f"| {label} | {s['mean_T']:.2f} | {s['reward']['mean']:.2f} | {s['worst_reward']:.2f} | "
            f"{s['collision_rate']:.3f} | {statistics.format_interval(diff)} | "
            f"{'does not reach it' if saving is None else f'{saving:.2f}'} | {share} | "
            f"{'outside the front' if t_front is None else f'{t_front:.2f}'} | "
            f"{below} |"
        )
    print()
    if o_saving is None or o_saving <= 0:
        print(f"The oracle does not reach {best_name}'s mean reward: no compute saving to capture.")
    else:
        print(f"The oracle saves {o_saving:.2f} levels per step at {best_name}'s mean reward.")


if __name__ == "__main__":
    main()

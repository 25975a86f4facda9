"""A Table II-style summary on traffic scenario (b), the overtake (the paper's Fig. 1, right), from a set's
fixed-schedule sweep and its evaluated policies (markdown).

Run from the repository root:
``python studies/traffic/overtake_table.py BOOK SWEEP --alp NAME,NAME,... --fixed POINT,POINT,...``.
``BOOK`` holds the policies' ``alpmbd evaluate`` runs on the set, ``SWEEP`` the set's sweep folder (its
``points.jsonl``); a ``--fixed`` name that is not a sweep point is read from ``BOOK`` (a guarded fixed run). Only
the episodes of ``overtake`` scenarios are kept (every fourth scenario of a set).

Rows: each fixed point named, then ALP-MBD over the policies named (one per training seed). Columns as in
the paper's Table II: ``T`` and ``sigma_max`` of the ALP row are the mean over seeds of each seed's mean, ``±``
the standard deviation across seeds; the spread over episodes is its own column. The reward is the mean
episode reward, ``±`` the standard deviation over the episodes (over seeds' means for the ALP row). Below,
ALP's paired difference (per scenario: the seeds' mean reward minus the fixed point's) with its 95% t
interval. No latency is given here: ``benchmarks/traffic.py`` times a control step at fixed ``T``.
"""

import argparse

import numpy as np

from alpmbd import records
from alpmbd.evaluation import statistics
from alpmbd.tasks.traffic import KINDS

KIND = "overtake"


def overtakes(episodes: list[dict]) -> dict[int, dict]:
    """``{scenario index: record}`` of the overtake episodes."""
    return {e["track_index"]: e for e in episodes if KINDS[e["tags"]["kind"]] == KIND}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("book")
    parser.add_argument("sweep")
    parser.add_argument("--alp", required=True, help="comma-separated runs of BOOK (one per training seed)")
    parser.add_argument(
        "--fixed", required=True, help="comma-separated points of SWEEP, or fixed runs of BOOK (e.g. guarded ones)"
    )
    args = parser.parse_args()
    book = records.read_book(args.book)
    points = records.read_book(f"{args.sweep}/points.jsonl")
    seeds = [overtakes(book[n]["episodes"]["episodes"]) for n in args.alp.split(",")]
    for n in args.fixed.split(","):  # a fixed run of the book (e.g. with the guard) reads as a sweep point
        if n not in points and n in book:
            points[n] = {"scheduler": book[n]["summary"]["scheduler"], "method": book[n]["summary"]["method"],
                         "episodes": book[n]["episodes"]["episodes"]}  # fmt: skip
    fixed = {n: overtakes(points[n]["episodes"]) for n in args.fixed.split(",")}
    scenarios = sorted(seeds[0])
    print(f"### Scenario (b), the overtake: {len(scenarios)} scenarios of {args.sweep}\n")
    print("| Methods | Steps T | sigma_max | spread over episodes (T, sigma_max) | Reward | Collisions (episodes) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name, eps in fixed.items():
        s = points[name]["scheduler"]
        rewards = [eps[i]["reward"] for i in scenarios]
        sigma = "-" if s.get("sigma_max") is None or s["method"] != "lp" else f"{s['sigma_max']:.2f}"
        collided = sum((eps[i]["collision_steps"] or 0) > 0 for i in scenarios)
        print(f"| {points[name]['method']} ({name}) | {s['T']} | {sigma} | - | "
              f"{np.mean(rewards):.2f} ± {np.std(rewards, ddof=1):.2f} | {collided} |")  # fmt: skip
    per_seed_T = [np.mean([s[i]["mean_T"] for i in scenarios]) for s in seeds]
    per_seed_sigma = [np.mean([s[i]["mean_sigma_max"] for i in scenarios]) for s in seeds]
    spread_T = np.mean([np.std([s[i]["mean_T"] for i in scenarios], ddof=1) for s in seeds])
    spread_sigma = np.mean([np.std([s[i]["mean_sigma_max"] for i in scenarios], ddof=1) for s in seeds])
    per_seed_reward = [np.mean([s[i]["reward"] for i in scenarios]) for s in seeds]
    collided = [sum((s[i]["collision_steps"] or 0) > 0 for i in scenarios) for s in seeds]
    sd = (lambda v: np.std(v, ddof=1)) if len(seeds) > 1 else (lambda v: 0.0)  # noqa: E731
    print(
        f"| ALP-MBD ({len(seeds)} seeds) | {np.mean(per_seed_T):.2f} ± {sd(per_seed_T):.2f} | "
        f"{np.mean(per_seed_sigma):.2f} ± {sd(per_seed_sigma):.2f} | {spread_T:.2f}, {spread_sigma:.2f} | "
        f"{np.mean(per_seed_reward):.2f} ± {sd(per_seed_reward):.2f} | {'/'.join(map(str, collided))} |"
    )
    print(
        "\nALP-MBD's T and sigma_max: the mean over seeds of each seed's mean over the scenarios, ± across seeds;"
        " the spread column is the standard deviation of the per-episode means over the scenarios (mean over"
        " seeds). Reward: ± the standard deviation over scenarios (fixed rows) or across the seeds' means (ALP)."
        " Collisions: episodes with a collision step (ALP: per seed).\n"
    )
    print("| ALP-MBD - fixed, per scenario (seeds averaged) | mean [95% t CI] |")
    print("| --- | --- |")
    alp = {i: np.mean([s[i]["reward"] for s in seeds]) for i in scenarios}
    for name, eps in fixed.items():
        diff = statistics.t_interval([alp[i] - eps[i]["reward"] for i in scenarios])
        print(f"| {name} | {statistics.format_interval(diff)} |")


if __name__ == "__main__":
    main()

"""A recipe's seeds against fixed runs of the same book, paired by scenario (markdown).

Run from the repository root: ``python studies/traffic/seed_pairs.py BOOK --runs A,B,C --against X,Y,...``.
``BOOK`` holds ``alpmbd evaluate`` runs on one set (the same scenarios and keys); ``--runs`` names one recipe's
seeds, ``--against`` the runs to compare with. Per scenario the seeds' mean reward is taken, as the choice rules of
``choose_round4.py`` do; for every ``--against`` run: its mean ``T`` and reward, the paired difference (the seeds'
mean minus the run, 95% t interval over scenarios), and the share of scenarios where any seed collides beside the
run's collision rate.
"""

import argparse

import numpy as np

from alpmbd import records
from alpmbd.evaluation import statistics


def per_scenario(record: dict, field: str) -> dict[tuple[int, int], float]:
    """``{(scenario, repeat): episode[field]}`` of one evaluation record."""
    return {(e["track_index"], e["seed"]): e[field] or 0 for e in record["episodes"]["episodes"]}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("book")
    parser.add_argument("--runs", required=True, help="comma-separated runs of BOOK: one recipe's seeds")
    parser.add_argument("--against", required=True, help="comma-separated runs of BOOK to compare with")
    args = parser.parse_args(argv)
    book = records.read_book(args.book)
    runs, against = args.runs.split(","), args.against.split(",")
    seeds = [per_scenario(book[r], "reward") for r in runs]
    hits = [per_scenario(book[r], "collision_steps") for r in runs]
    keys = sorted(seeds[0])
    mean = np.asarray([np.mean([s[k] for s in seeds]) for k in keys])
    any_hit = float(np.mean([any(h[k] > 0 for h in hits) for k in keys]))
    mean_T = float(np.mean([book[r]["summary"]["summary"]["mean_T"] for r in runs]))
    print(f"### {', '.join(runs)} (mean T {mean_T:.2f}, mean reward {mean.mean():.2f}) against runs of {args.book}\n")
    print("| run | mean T | reward (95% CI) | seeds' mean minus run (95% CI) | collides: any seed | collides: run |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name in against:
        s = book[name]["summary"]["summary"]
        theirs = per_scenario(book[name], "reward")
        difference = statistics.t_interval([float(m - theirs[k]) for m, k in zip(mean, keys, strict=True)])
        rate = float(np.mean([per_scenario(book[name], "collision_steps")[k] > 0 for k in keys]))
        print(
            f"| {name} | {s['mean_T']:.2f} | {statistics.format_interval(s['reward'])} | "
            f"{statistics.format_interval(difference)} | {any_hit:.3f} | {rate:.3f} |"
        )


if __name__ == "__main__":
    main()

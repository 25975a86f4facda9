"""How much compute a scheduler that knew only the scenario's kind could save: one fixed ``T`` per kind (markdown).

Run from the repository root: ``python studies/traffic/kind_allocation.py BOOK [--front PREFIX]``. ``BOOK`` is a
study's book of ``alpmbd evaluate`` runs on one traffic set; the fixed schedules are its runs named
``PREFIX<...>-T<T>`` (default ``guard-cem-``: guarded fixed CEM). Every run drives the same scenarios with the
same keys, so a scenario's reward under an *allocation* (one of the fixed runs for each kind: free, overtake,
oncoming, cut-in) is its reward in that kind's run, and differences are paired by scenario.

Printed: each kind's mean reward and its gain per level between the cheapest and the dearest fixed run (how much
one more level is worth there), then, for each fixed run, the best allocation at no more mean ``T`` (its paired
gain, 95% t interval) and the cheapest allocation whose mean reward reaches the run's (the levels it saves).
The allocations are chosen on the set they are scored on, so both numbers are an in-sample upper bound of what
telling the kinds apart is worth; a diagnostic that chooses nothing.
"""

import argparse
import itertools
import re

import numpy as np

from alpmbd import records
from alpmbd.evaluation import statistics
from alpmbd.tasks.traffic.scenarios import KINDS


def fixed_runs(book: dict, prefix: str) -> dict[int, list[dict]]:
    """``{T: episodes}`` of the book's runs named ``PREFIX...-T<T>``, sorted by ``T``."""
    runs = {}
    for name, record in book.items():
        match = re.fullmatch(re.escape(prefix) + r"(?:.*-)?T(\d+)", name)
        if match:
            runs[int(match.group(1))] = record["episodes"]["episodes"]
    if len(runs) < 2:
        raise SystemExit(f"the book holds {len(runs)} run(s) named {prefix}...-T<T>; at least 2 are needed.")
    return dict(sorted(runs.items()))


def table(runs: dict[int, list[dict]]) -> str:
    Ts = list(runs)
    keys = [(e["track_index"], e["episode"]) for e in runs[Ts[0]]]
    for T, episodes in runs.items():
        if [(e["track_index"], e["episode"]) for e in episodes] != keys:
            raise SystemExit(f"the run at T {T} drives other scenarios than the run at T {Ts[0]}.")
    kind = np.array([e["tags"]["kind"] for e in runs[Ts[0]]])
    reward = np.array([[e["reward"] for e in runs[T]] for T in Ts])  # (fixed runs, scenarios)
    spent = np.array([[e["mean_T"] for e in runs[T]] for T in Ts])
    kinds = sorted(set(kind.tolist()))
    rewards_head = " | ".join(f"reward at T {T}" for T in Ts)
    lines = [
        f"| kind | scenarios | {rewards_head} | gain per level, T {Ts[0]} to {Ts[-1]} |",
        "| --- | --- | " + " | ".join("---" for _ in Ts) + " | --- |",
    ]
    for k in kinds:
        m = kind == k
        means = reward[:, m].mean(axis=1)
        per_level = (means[-1] - means[0]) / (spent[-1, m].mean() - spent[0, m].mean())
        lines.append(f"| {KINDS[k]} | {m.sum()} | " + " | ".join(f"{x:.2f}" for x in means) + f" | {per_level:.3f} |")
    # every allocation: for each kind, the index of the fixed run it takes
    allocations = []
    for choice in itertools.product(range(len(Ts)), repeat=len(kinds)):
        pick = np.zeros(kind.shape, int)
        for k, c in zip(kinds, choice, strict=True):
            pick[kind == k] = c
        cols = np.arange(kind.size)
        allocations.append((choice, reward[pick, cols], spent[pick, cols]))
    lines += [
        "",
        "| fixed run | mean T | reward | best allocation at no more T: T per kind | its mean T "
        "| reward minus the run's, paired (95% t CI) "
        "| cheapest allocation reaching the run's reward: T per kind | its mean T | levels saved |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for i, T in enumerate(Ts):
        base_r, base_T = reward[i], spent[i].mean()
        cheaper = [a for a in allocations if a[2].mean() <= base_T + 1e-9]
        best = max(cheaper, key=lambda a: a[1].mean())
        diff = statistics.format_interval(statistics.t_interval(best[1] - base_r), "+.2f")
        reaching = [a for a in allocations if a[1].mean() >= base_r.mean() - 1e-9]
        cheapest = min(reaching, key=lambda a: a[2].mean())

        def label(a):
            return ", ".join(f"{KINDS[k]} {Ts[c]}" for k, c in zip(kinds, a[0], strict=True))

        lines.append(
            f"| T {T} | {base_T:.2f} | {base_r.mean():.2f} | {label(best)} | {best[2].mean():.2f} | "
            f"{diff} | {label(cheapest)} | {cheapest[2].mean():.2f} | "
            f"{base_T - cheapest[2].mean():.2f} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("book")
    parser.add_argument("--front", default="guard-cem-", help="name prefix of the fixed runs (default guard-cem-)")
    args = parser.parse_args()
    runs = fixed_runs(records.read_book(args.book), args.front)
    print(f"### One fixed T per scenario kind on {args.book} (made by studies/traffic/kind_allocation.py)\n")
    print(table(runs))


if __name__ == "__main__":
    main()

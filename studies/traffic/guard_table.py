"""Traffic controllers with and without the guard, each against two fronts: the fixed schedules of a sweep and
the guarded fixed schedules (markdown).

Run from the repository root: ``python studies/traffic/guard_table.py BOOK SWEEP [NAME ...]``. ``BOOK`` is a
study's book of ``alpmbd evaluate`` runs on one set (``results/evals/traffic-<set>/evaluations.jsonl``), ``SWEEP``
the set's fixed-schedule sweep folder (its ``points.jsonl``). ``NAME`` picks runs of the book (default: every
run whose name does not start with ``guard-lp-``, ``guard-vp-``, ``guard-cem-`` or ``guard-mppi-``; those are the
guarded fixed schedules, the second front; a ``SWEEP`` folder without ``points.jsonl`` leaves the first front out).
Every run drives the same scenarios with the same keys, so every difference is paired by scenario.

For every candidate: mean ``T`` (the guard's fallback levels included), mean reward with its 95% interval, the
worst episode, the mean of the worst 10%, the collision rate, the share of steps where the guard fired, and,
against each front, the point with at least the candidate's mean ``T`` that it trails most: the paired
difference (candidate minus point, 95% t interval) and whether the candidate is above every such point with the
interval above 0 and collides in no more episodes (``yes``), or not (``no``).
"""

import sys
from pathlib import Path

from alpmbd import records
from alpmbd.evaluation import risk, statistics

GUARDED_FIXED = ("guard-lp-", "guard-vp-", "guard-cem-", "guard-mppi-")
"""Name prefixes of the guarded fixed schedules in a book."""


def collision_rate(episodes: list[dict]) -> float:
    """Share of episodes with a collision step."""
    return sum((e["collision_steps"] or 0) > 0 for e in episodes) / len(episodes)


def against(front: dict[str, tuple[dict, list]], summary: dict, episodes: list[dict]) -> tuple[str, str]:
    """``(the worst paired difference against a point of front with at least the candidate's T, met)``."""
    rows = []
    for name, (s, eps) in front.items():
        if s["mean_T"] + 1e-9 < summary["mean_T"]:
            continue
        c = risk.compare(episodes, eps)
        rows.append((name, c, collision_rate(episodes) <= collision_rate(eps)))
    if not rows:
        return "none with as much T", "-"
    name, c, _ = min(rows, key=lambda r: r[1]["difference"]["mean"])
    met = all(r[1]["difference"]["low"] is not None and r[1]["difference"]["low"] > 0 and r[2] for r in rows)
    return f"{name}: {statistics.format_interval(c['difference'])}", "yes" if met else "no"


def main(argv: list[str]) -> None:
    book_path, sweep = Path(argv[0]), Path(argv[1])
    book = records.read_book(book_path)
    swept = (sweep / "points.jsonl").is_file()  # a sealed set's sweep may come after its evaluations
    points = records.read_book(sweep / "points.jsonl") if swept else {}
    fixed = {n: (p["summary"], p["episodes"]) for n, p in points.items() if p["scheduler"]["kind"] == "fixed"}
    guarded = {
        n: (book[n]["summary"]["summary"], book[n]["episodes"]["episodes"]) for n in book if n.startswith(GUARDED_FIXED)
    }
    names = argv[2:] or [n for n in book if not n.startswith(GUARDED_FIXED)]
    print(f"### {book_path} against the fixed schedules of {sweep} and the guarded fixed schedules of the book\n")
    if not swept:
        print(f"{sweep} holds no sweep yet: the first front's columns say `not run`.\n")
    print(
        "| run | mean T | reward (95% CI) | worst | worst 10% | collision rate | guard fired (steps) | "
        "trails most, fixed schedules with as much T | above all | trails most, guarded fixed with as much T | "
        "above all |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name in names + list(guarded):
        s, episodes = book[name]["summary"]["summary"], book[name]["episodes"]["episodes"]
        fire = s.get("guard_fire_rate")
        worst_fixed, met_fixed = against(fixed, s, episodes) if swept else ("not run", "-")
        others = {n: v for n, v in guarded.items() if n != name}
        worst_guarded, met_guarded = against(others, s, episodes)
        print(
            f"| {name} | {s['mean_T']:.2f} | {statistics.format_interval(s['reward'])} | {s['worst_reward']:.2f} | "
            f"{s['tail_mean_reward']:.2f} | {s['collision_rate']:.3f} | {'-' if fire is None else f'{fire:.4f}'} | "
            f"{worst_fixed} | {met_fixed} | {worst_guarded} | {met_guarded} |"
        )


if __name__ == "__main__":
    main(sys.argv[1:])

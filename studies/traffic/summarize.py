"""The fixed-schedule sweep on traffic's `val` scenarios, broken down by scenario kind (markdown).

Run from the repository root after `studies/traffic/run_val_sweep.sh`: `python studies/traffic/summarize.py [SWEEP]`.
Every point is one fixed schedule on the same episodes (the same scenario draws and keys). For each kind,
the table gives the mean episode reward of each point, and below it the cheapest point within 0.5 of the
kind's best mean reward (an in-sample look at how much compute each kind needs; no choice is made on it).
"""

import sys
from pathlib import Path

import numpy as np

from alpmbd import records
from alpmbd.tasks.traffic import KINDS

TOLERANCE = 0.5
"""Mean reward within which a cheaper point counts as as good as the kind's best (an assumption, shown)."""


def main() -> None:
    sweep = Path(sys.argv[1] if len(sys.argv) > 1 else "results/sweeps/traffic-val")
    points = records.read_book(sweep / "points.jsonl")
    rows = []
    for name, point in points.items():
        episodes = point["episodes"]
        by_kind = {k: [e["reward"] for e in episodes if KINDS[e["tags"]["kind"]] == k] for k in KINDS}
        rows.append(
            {
                "name": name,
                "T": point["summary"]["mean_T"],
                "all": float(np.mean([e["reward"] for e in episodes])),
                "collisions": sum(e["collision_steps"] or 0 for e in episodes),
                **{k: float(np.mean(v)) if v else None for k, v in by_kind.items()},
            }
        )
    rows.sort(key=lambda r: (r["T"], r["name"]))
    counts = {k: sum(KINDS[e["tags"]["kind"]] == k for e in next(iter(points.values()))["episodes"]) for k in KINDS}
    print(f"### Fixed schedules on traffic `val` ({sweep}), mean episode reward by kind\n")
    print("| point | mean T | all | " + " | ".join(f"{k} ({counts[k]})" for k in KINDS) + " | collision steps |")
    print("| --- | --- | --- | " + " | ".join("---" for _ in KINDS) + " | --- |")
    for r in rows:
        kinds = " | ".join(f"{r[k]:.2f}" for k in KINDS)
        print(f"| {r['name']} | {r['T']:.0f} | {r['all']:.2f} | {kinds} | {r['collisions']} |")
    print(f"\n### The cheapest point within {TOLERANCE} of each kind's best mean reward\n")
    print("| kind | best point (mean T, reward) | cheapest within tolerance (mean T, reward) |")
    print("| --- | --- | --- |")
    for k in [*KINDS, "all"]:
        best = max(rows, key=lambda r: r[k])
        cheap = min((r for r in rows if r[k] >= best[k] - TOLERANCE), key=lambda r: (r["T"], -r[k]))
        shown = [f"{r['name']} ({r['T']:.0f}, {r[k]:.2f})" for r in (best, cheap)]
        print(f"| {k} | {shown[0]} | {shown[1]} |")


if __name__ == "__main__":
    main()

"""ALP-MBD's own curve of reward against compute, one point per compute-penalty weight ``w_T``, beside the fixed
schedules' front on the same traffic episodes (a figure and a markdown table).

Run from the repository root:
``python studies/traffic/wt_curve.py SWEEP BOOK --runs W:NAME[,NAME...] [W:NAME ...] --out PNG``.
``SWEEP`` is a set's sweep folder (``points.jsonl``: the fixed points, paired by scenario), ``BOOK`` the
policies' ``alpmbd evaluate`` runs on the same episodes; each ``W:NAMES`` gives the runs trained at
``w_T = W`` (several names: training seeds, whose per-scenario rewards are averaged first). With
``--guarded``, the fixed runs of ``BOOK`` with a guard (``alpmbd evaluate --method ... --guard``) join the fixed
schedules: the front a guarded ALP must beat, since the guard alone is not the scheduler's doing.

At each ALP point the comparison is the *front at its compute*: the fixed point with the best mean reward
among those with mean ``T`` at most ALP's. ALP lies above the front there when its paired difference (per
scenario, ALP minus that point) has a 95% t interval above 0.
"""

import argparse
from pathlib import Path

import numpy as np

from alpmbd import plotting, records
from alpmbd.evaluation import statistics


def per_scenario(episodes: list[dict]) -> dict[tuple[int, int], float]:
    """``{(scenario, repeat): reward}``."""
    return {(e["track_index"], e["seed"]): e["reward"] for e in episodes}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep")
    parser.add_argument("book")
    parser.add_argument("--runs", nargs="+", required=True, help="W:NAME[,NAME...] per compute weight")
    parser.add_argument("--out", required=True, help="the figure (.png); the table is printed")
    parser.add_argument("--guarded", action="store_true", help="the book's guarded fixed runs join the front")
    args = parser.parse_args()
    points = records.read_book(Path(args.sweep) / "points.jsonl")
    book = records.read_book(args.book)
    fixed = [
        {
            "name": n,
            "T": p["summary"]["mean_T"],
            "reward": p["summary"]["reward"]["mean"],
            "eps": per_scenario(p["episodes"]),
        }
        for n, p in points.items()
        if p["scheduler"].get("kind") == "fixed"
    ]
    if args.guarded:
        fixed += [
            {
                "name": n,
                "T": r["summary"]["summary"]["mean_T"],
                "reward": r["summary"]["summary"]["reward"]["mean"],
                "eps": per_scenario(r["episodes"]["episodes"]),
            }
            for n, r in book.items()
            if r["summary"]["scheduler"].get("kind") == "fixed" and r["summary"]["scheduler"].get("guard")
        ]
    alp = []
    for spec in args.runs:
        w, names = spec.split(":")
        runs = [book[n] for n in names.split(",")]
        eps = [per_scenario(r["episodes"]["episodes"]) for r in runs]
        keys = sorted(eps[0])
        mean_eps = {k: float(np.mean([e[k] for e in eps])) for k in keys}
        T = float(np.mean([r["summary"]["summary"]["mean_T"] for r in runs]))
        alp.append({"w_T": float(w), "names": names, "T": T, "reward": float(np.mean(list(mean_eps.values()))),
                    "eps": mean_eps})  # fmt: skip
    alp.sort(key=lambda a: a["T"])
    pool = " and the guarded fixed runs" if args.guarded else ""
    print(f"### ALP-MBD's curve over w_T against the fixed front ({args.sweep}{pool})\n")
    print("| w_T | runs | mean T | reward | front at that compute (mean T, reward) | ALP - front, paired (95% t CI) "
          "| above |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- |")
    above = 0
    for a in alp:
        cheaper = [f for f in fixed if f["T"] <= a["T"] + 1e-9]
        if not cheaper:
            print(f"| {a['w_T']:g} | {a['names']} | {a['T']:.2f} | {a['reward']:.2f} | none cheaper | - | - |")
            continue
        front = max(cheaper, key=lambda f: f["reward"])
        diff = statistics.t_interval([a["eps"][k] - front["eps"][k] for k in a["eps"]])
        is_above = diff["low"] is not None and diff["low"] > 0
        above += is_above
        shown = f"{front['name']} ({front['T']:.0f}, {front['reward']:.2f})"
        print(f"| {a['w_T']:g} | {a['names']} | {a['T']:.2f} | {a['reward']:.2f} | {shown} | "
              f"{statistics.format_interval(diff)} | {'yes' if is_above else 'no'} |")  # fmt: skip
    print(f"\nALP above the fixed front at {above} of {len(alp)} compute levels.")

    plt = plotting.pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    ax.scatter([f["T"] for f in fixed], [f["reward"] for f in fixed], s=12, color="0.6", label="fixed schedules")
    front, best = [], -np.inf
    for f in sorted(fixed, key=lambda f: (f["T"], -f["reward"])):
        if f["reward"] > best:
            best = f["reward"]
            front.append(f)
    ax.step([f["T"] for f in front], [f["reward"] for f in front], where="post", color="0.3", label="fixed front")
    ax.plot([a["T"] for a in alp], [a["reward"] for a in alp], marker="o", color="C3", label="ALP-MBD over w_T")
    for a in alp:
        ax.annotate(f"w_T={a['w_T']:g}", (a["T"], a["reward"]), fontsize=7, xytext=(3, -9), textcoords="offset points")
    low = min(min(f["reward"] for f in front), min(a["reward"] for a in alp))
    ax.set_ylim(low - 10, max(max(f["reward"] for f in fixed), max(a["reward"] for a in alp)) + 5)
    ax.set_xlabel("mean T per control step")
    ax.set_ylabel("mean episode reward")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    plotting.save_figure(fig, args.out)


if __name__ == "__main__":
    main()

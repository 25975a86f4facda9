"""Round 3's choice on traffic's ``val``: the guarded ALP-MBD recipe that the fresh sealed sets (``test2``, ``ood2``)
judge.

Run from the repository root: ``python studies/traffic/choose_guard.py BOOK SWEEP OUT.json``, with ``BOOK`` the val
book (``results/evals/traffic-val/evaluations.jsonl``, holding round 3's ``guard-*`` runs of
``studies/traffic/guard_round.sh``) and ``SWEEP`` the val sweep (``results/sweeps/traffic-val``). Writes the rule, the
numbers it read and the choice to ``OUT.json``; reads nothing but ``val``.
"""

import sys
from pathlib import Path

import numpy as np

from alpmbd import io, records

RECIPES = {
    "alp+guard": ["guard-traffic-alp-s0", "guard-traffic-alp-s1", "guard-traffic-alp-s2"],
    "guard-trained": ["guard-traffic-guard-s0", "guard-traffic-guard-s1", "guard-traffic-guard-s2"],
}
"""Round 3's recipes with three seeds on val: the first recipe (``train_alp.sh``) run with the guard, and the first
recipe trained with the guard (``alpmbd train --guard``) and run with it."""

RULE = """\
* **Candidates**: the recipes with three training seeds evaluated on val with the guard (the vehicle's settings:
  threshold -1.5, fallback LP-MBD at T = 25 and sigma_max 0.8): the first recipe run with the guard, and the first
  recipe trained with the guard. The single-seed variants of rounds 1-2 are reported, not chosen.
* **Eligible**: no seed collides in a larger share of episodes than the best fixed schedule by mean reward.
* **Winner**: the eligible recipe with the highest mean over its seeds of the mean episode reward; no eligible
  recipe: the highest of all.
* **Judged beside it** on the sealed sets: every guarded fixed LP-MBD point of round 3 (``guard-lp-*``), the
  comparators that say what the guard buys without a learned scheduler."""


def best_fixed(sweep: Path) -> tuple[str, dict]:
    """The sweep's fixed point with the best mean reward: ``(name, summary)``."""
    points = records.read_book(sweep / "points.jsonl")
    fixed = {n: p["summary"] for n, p in points.items() if p["scheduler"]["kind"] == "fixed"}
    name = max(fixed, key=lambda n: fixed[n]["reward"]["mean"])
    return name, fixed[name]


def recipe_rows(book: dict, recipes: dict[str, list[str]], limit: float) -> list[dict]:
    """One row per recipe: its runs' mean rewards, their mean, mean ``T``, collision rates, and whether it is
    eligible (no seed collides in a larger share of episodes than ``limit``)."""
    rows = []
    for recipe, runs in recipes.items():
        summaries = [book[r]["summary"]["summary"] for r in runs]
        rows.append(
            {
                "recipe": recipe,
                "runs": runs,
                "rewards": [s["reward"]["mean"] for s in summaries],
                "mean_reward": float(np.mean([s["reward"]["mean"] for s in summaries])),
                "mean_T": float(np.mean([s["mean_T"] for s in summaries])),
                "collision_rates": [s["collision_rate"] for s in summaries],
                "eligible": all(s["collision_rate"] <= limit for s in summaries),
            }
        )
    return rows


def winner_of(rows: list[dict]) -> dict:
    """The eligible row with the highest mean reward over its seeds (no eligible row: the highest of all)."""
    return max([r for r in rows if r["eligible"]] or rows, key=lambda r: r["mean_reward"])


def main(argv: list[str]) -> None:
    book_path, sweep, out = Path(argv[0]), Path(argv[1]), Path(argv[2])
    book = records.read_book(book_path)
    best_name, best = best_fixed(sweep)
    limit = best["collision_rate"]
    rows = recipe_rows(book, RECIPES, limit)
    winner = winner_of(rows)
    guarded = sorted(n for n in book if n.startswith("guard-lp-"))
    payload = {
        "made_on": [book_path.as_posix(), sweep.as_posix()],
        "rule": RULE,
        "best_fixed": {"name": best_name, "reward": best["reward"], "collision_rate": limit},
        "recipes": rows,
        "recipe": winner["recipe"],
        "guarded_fixed": guarded,
    }
    io.write_json(out, payload)
    print(f"chose {winner['recipe']} ({winner['mean_reward']:.2f} over seeds, mean T {winner['mean_T']:.2f}) -> {out}")


if __name__ == "__main__":
    main(sys.argv[1:])

"""Round 4's choice on traffic's ``val`` (``studies/traffic/narrow_round.sh``): round 3's rule with the T-only recipe
added, and whether the winner is worth fresh sealed sets at all.

Run from the repository root: ``python studies/traffic/choose_round4.py BOOK SWEEP OUT.json`` (``BOOK``: the val book
``results/evals/traffic-val/evaluations.jsonl``; ``SWEEP``: ``results/sweeps/traffic-val``). Writes the rule, the
numbers it read and the choice to ``OUT.json``; reads nothing but ``val``.
"""

import sys
from pathlib import Path

import choose_guard  # this folder's round 3 choice: the same eligibility and winner
import numpy as np

from alpmbd import io, records
from alpmbd.evaluation import statistics

RECIPES = {
    "alp+guard": ["guard-traffic-alp-s0", "guard-traffic-alp-s1", "guard-traffic-alp-s2"],
    "guard-trained": ["guard-traffic-guard-s0", "guard-traffic-guard-s1", "guard-traffic-guard-s2"],
    "narrow+guard": ["guard-traffic-narrow-s0", "guard-traffic-narrow-s1", "guard-traffic-narrow-s2"],
}
"""The recipes with three seeds on val, each run with the guard: round 3's two and round 4's T-only one (the first
recipe trained with ``--sigma-range 0.08,0.12 --sigma-init 0.1``)."""

GUARDED_FIXED = ("guard-lp-", "guard-cem-")
"""Name prefixes of the guarded fixed runs in the book: the front a guarded scheduler must beat."""

RULE = """\
* **Candidates**: the recipes with three training seeds evaluated on val with the guard: round 3's two (the first
  recipe, and the first recipe trained with the guard) and round 4's T-only recipe (sigma_max held in [0.08, 0.12]).
* **Eligible**: no seed collides in a larger share of episodes than the best fixed schedule by mean reward.
* **Winner**: the eligible recipe with the highest mean over its seeds of the mean episode reward; no eligible
  recipe: the highest of all.
* **Worth fresh sealed sets** only if the winner is above the guarded fixed front at its compute on val: its
  per-scenario reward (the mean over its seeds) minus that of the best guarded fixed run (LP-MBD or CEM) with mean T
  at most the winner's mean over seeds, paired by scenario, has a mean above 0. Otherwise no sealed set is opened:
  a guarded fixed schedule is the better controller, and the sealed sets would only confirm round 3."""


def per_scenario(record: dict) -> dict[tuple[int, int], float]:
    """``{(scenario, repeat): reward}`` of one evaluation record."""
    return {(e["track_index"], e["seed"]): e["reward"] for e in record["episodes"]["episodes"]}


def main(argv: list[str]) -> None:
    choose(Path(argv[0]), Path(argv[1]), Path(argv[2]), RECIPES, RULE)


def choose(book_path: Path, sweep: Path, out: Path, recipes: dict[str, list[str]], rule: str) -> None:
    """Apply the rule to ``recipes`` (``{recipe: [run names in the book]}``) and write the choice to ``out``."""
    book = records.read_book(book_path)
    best_name, best = choose_guard.best_fixed(sweep)
    limit = best["collision_rate"]
    rows = choose_guard.recipe_rows(book, recipes, limit)
    winner = choose_guard.winner_of(rows)
    guarded = {n: r for n, r in book.items() if n.startswith(GUARDED_FIXED)}
    cheaper = [n for n, r in guarded.items() if r["summary"]["summary"]["mean_T"] <= winner["mean_T"] + 1e-9]
    seeds = [per_scenario(book[r]) for r in winner["runs"]]
    mean_eps = {k: float(np.mean([s[k] for s in seeds])) for k in seeds[0]}
    front = max(cheaper, key=lambda n: guarded[n]["summary"]["summary"]["reward"]["mean"]) if cheaper else None
    if front is None:
        difference, worth = None, False
    else:
        theirs = per_scenario(guarded[front])
        difference = statistics.t_interval([mean_eps[k] - theirs[k] for k in mean_eps])
        worth = difference["mean"] > 0
    payload = {
        "made_on": [book_path.as_posix(), sweep.as_posix()],
        "rule": rule,
        "best_fixed": {"name": best_name, "reward": best["reward"], "collision_rate": limit},
        "recipes": rows,
        "recipe": winner["recipe"],
        "guarded_front": {"name": front, "difference": difference},
        "worth_sealed_sets": worth,
        "guarded_fixed": sorted(guarded),
    }
    io.write_json(out, payload)
    shown = "none cheaper" if front is None else f"{front}: {statistics.format_interval(difference)}"
    print(
        f"chose {winner['recipe']} ({winner['mean_reward']:.2f} over seeds, mean T {winner['mean_T']:.2f}); against "
        f"the guarded front at its compute, {shown}; worth fresh sealed sets: {'yes' if worth else 'no'} -> {out}"
    )


if __name__ == "__main__":
    main(sys.argv[1:])

"""Round 5's choice on traffic's ``val`` (``studies/traffic/acem_round.sh``): round 4's rule with adaptive CEM added.

Run from the repository root: ``python studies/traffic/choose_round5.py BOOK SWEEP OUT.json`` (``BOOK``: the val book
``results/evals/traffic-val/evaluations.jsonl``; ``SWEEP``: ``results/sweeps/traffic-val``). Writes the rule, the
numbers it read and the choice to ``OUT.json``; reads nothing but ``val``. The rule was written before any ACEM run.
"""

import sys
from pathlib import Path

import choose_round4  # this folder's round 4 choice: the same rule and the same front

RECIPES = {
    **choose_round4.RECIPES,
    "acem+guard": ["guard-traffic-acem-s0", "guard-traffic-acem-s1", "guard-traffic-acem-s2"],
}
"""Round 4's recipes and round 5's adaptive CEM (``--scheduler acem``, CEM's std held in [0.25, 0.35] around fixed
CEM's 0.3; the scheduler picks ``T``), each with three seeds run with the guard."""

RULE = """\
* **Candidates**: the recipes with three training seeds evaluated on val with the guard: round 3's two, round 4's
  T-only LP-MBD recipe, and round 5's adaptive CEM (T-only, CEM's std held in [0.25, 0.35]).
* **Eligible**: no seed collides in a larger share of episodes than the best fixed schedule by mean reward.
* **Winner**: the eligible recipe with the highest mean over its seeds of the mean episode reward; no eligible
  recipe: the highest of all.
* **Worth fresh sealed sets** only if the winner is above the guarded fixed front at its compute on val: its
  per-scenario reward (the mean over its seeds) minus that of the best guarded fixed run (LP-MBD or CEM) with mean T
  at most the winner's mean over seeds, paired by scenario, has a mean above 0. Otherwise no sealed set is opened."""


if __name__ == "__main__":
    args = sys.argv[1:]
    choose_round4.choose(Path(args[0]), Path(args[1]), Path(args[2]), RECIPES, RULE)

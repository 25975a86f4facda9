"""Apply the guard study's rule to its runs (on `val` only) and write `choice.json` beside their book.

Run from the repository root: `python studies/val/guard/choose_guard.py`.

The rule: the highest mean validation reward among the guarded runs, ties within 0.05 going to the
lower mean T; the unguarded run is listed beside them. It was written after a first run of this study
(the same numbers) had been read, so the choice is made on val, but not blind.
"""

import json
from pathlib import Path

from alpmbd import records

HERE = Path("results/evals/val/guard")
TIE = 0.05

rows = []
book = records.read_book(HERE / "evaluations.jsonl")
for name in sorted(book):
    summary = book[name]["summary"]
    s, guard = summary["summary"], summary["scheduler"].get("guard")
    rows.append(
        {
            "run": name,
            "guard": guard,
            "reward": s["reward"]["mean"],
            "worst_reward": s["worst_reward"],
            "tail_mean_reward": s["tail_mean_reward"],
            "collision_rate": s["collision_rate"],
            "mean_T": s["mean_T"],
            "guard_fire_rate": s["guard_fire_rate"],
            "track_groups": summary["track_groups"],
        }
    )
assert all(r["track_groups"] == ["val"] for r in rows), "the guard is chosen on val only"
guarded = [r for r in rows if r["guard"] is not None]
best = max(r["reward"] for r in guarded)
chosen = min((r for r in guarded if r["reward"] >= best - TIE), key=lambda r: (r["mean_T"], -r["reward"]))
choice = {
    "chosen_on": "val",
    "rule": f"highest mean val reward among the guarded runs; ties within {TIE} to the lower mean T",
    "chosen": chosen,
    "runs": rows,
}
(HERE / "choice.json").write_text(json.dumps(choice, indent=2))
print(json.dumps({"chosen": chosen["run"], "guard": chosen["guard"], "reward": chosen["reward"]}))

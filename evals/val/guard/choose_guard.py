"""Apply the guard study's rule to its folders (on `val` only) and write `choice.json`.

The rule: the highest mean validation reward among the guarded runs, ties within 0.05 going to the
lower mean T; the unguarded run is listed beside them. It was written after a first run of this study
(the same numbers) had been read, so the choice is made on val, but not blind.
"""

import json
from pathlib import Path

HERE = Path(__file__).resolve().parent
TIE = 0.05

rows = []
for folder in sorted(p for p in HERE.iterdir() if (p / "summary.json").is_file()):
    summary = json.loads((folder / "summary.json").read_text())
    s, guard = summary["summary"], summary["scheduler"].get("guard")
    rows.append(
        {
            "run": folder.name,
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

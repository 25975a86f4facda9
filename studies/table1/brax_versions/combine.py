"""Combine run.sh's three measurements into one JSON with their differences (argv: RUNS_DIR OUT.json)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np


def main(argv: list[str]) -> int:
    runs = {k: json.loads((Path(argv[1]) / f"{k}.json").read_text()) for k in ("old", "old-new-bits", "new")}
    old, bits, new = runs["old"], runs["old-new-bits"], runs["new"]

    def diff(a: dict, b: dict, key: str) -> float:
        return float(np.max(np.abs(np.asarray(a[key]) - np.asarray(b[key]))))

    fixed_old, fixed_new = np.asarray(old["rewards_fixed_state"]), np.asarray(new["rewards_fixed_state"])
    out = {
        "runs": runs,
        "physics_from_one_state": {
            "max_abs_reward_difference": diff(old, new, "rewards_fixed_state"),
            "first_step_abs_difference": float(abs(fixed_old[0] - fixed_new[0])),
            "mean_reward": {"old": float(fixed_old.mean()), "new": float(fixed_new.mean())},
        },
        "reset_state_of_seed_0": {
            "old_bits_against_new": diff(old, new, "q0"),
            "new_bits_in_old_jax_against_new": diff(bits, new, "q0"),
        },
        "planner": {k: v["planner"] for k, v in runs.items() if "planner" in v},
    }
    Path(argv[2]).write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps({k: v for k, v in out.items() if k != "runs"}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

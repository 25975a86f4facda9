"""The choices traffic's sealed evaluation rests on, made by rules on `val` only, written to a ``choice.json``.

Run from the repository root after ``studies/traffic/recipe.sh`` (which places the recipe variants on the val
sweep): ``python studies/traffic/choose.py SWEEP OUT``, with ``SWEEP`` = ``results/sweeps/traffic-val``.

* **The recipe**: among the variants placed on the sweep (its ALP points), those whose collision rate is no
  higher than the best fixed schedule's (by mean reward) are eligible; the one with the smallest
  *shortfall* wins: the largest mean reward of a fixed schedule with at least the variant's mean ``T``,
  minus the variant's (the sweep's target check); ties go to the higher mean reward. No eligible
  variant: the smallest shortfall of all.
* **The oracle's sigma_max values**: for each scenario kind, the LP-MBD ``sigma_max`` with the best mean
  reward at the largest ``T`` of the grid; the oracle chooses among those values (and the grid's ``T``).
"""

import json
import sys
from pathlib import Path

import numpy as np

from alpmbd import io, records
from alpmbd.tasks.traffic import KINDS


def main(sweep: Path, out: Path) -> None:
    payload = io.read_json(sweep / "sweep.json")
    target = payload["target"]
    best_rate = target["best_fixed"]["collision_rate"]
    variants = [p for p in target["policies"] if p.get("kind") != "oracle"]
    eligible = [p for p in variants if p["collision_rate"] <= best_rate] or variants
    chosen = min(eligible, key=lambda p: (p["shortfall"], -p["reward"]["mean"]))
    points = records.read_book(sweep / "points.jsonl")
    lp = {n: p for n, p in points.items() if p["scheduler"].get("method") == "lp"}
    T_top = max(p["scheduler"]["T"] for p in lp.values())
    by_kind = {}
    for kind in KINDS:

        def mean(p, kind=kind):
            return float(np.mean([e["reward"] for e in p["episodes"] if KINDS[e["tags"]["kind"]] == kind]))

        top = [p for p in lp.values() if p["scheduler"]["T"] == T_top]
        best = max(top, key=mean)
        by_kind[kind] = {
            "point": best["name"],
            "sigma_max": best["scheduler"]["params"]["sigma_max"],
            "reward": mean(best),
        }
    sigmas = sorted({v["sigma_max"] for v in by_kind.values()})
    choice = {
        "made_on": str(sweep),
        "rule": __doc__.split("\n\n", 2)[2].strip(),
        "recipe": {
            "chosen": chosen["name"],
            "variant": chosen["name"].split("-", 2)[2].rsplit("-s", 1)[0],  # alpN-traffic-VARIANT-sK
            "best_fixed": target["best_fixed"],
            "variants": [
                {k: p[k] for k in ("name", "mean_T", "reward", "collision_rate", "shortfall")}
                | {"eligible": p in eligible}
                for p in variants
            ],
        },
        "oracle_sigmas": {"values": sigmas, "T": T_top, "by_kind": by_kind},
    }
    io.write_json(out, choice)
    print(json.dumps({"recipe": chosen["name"], "oracle_sigmas": sigmas}, indent=1))


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))

"""The headroom of adaptivity by the closed-loop look-ahead oracle, on `val`, `dev`, `test`, `ood` (markdown).

Run from the repository root after `evals/lookahead/run_val.sh`, `run_dev.sh` and `run_sealed.sh`:
`python evals/lookahead/summarize.py`. The fixed schedules and the candidate come from the sweeps
of the same episodes (`sweeps/val`, `sweeps/dev-s-oval-candidates`); the section "The headroom,
by a closed-loop oracle" of `docs/adaptive.md` is this output.
"""

import json
from pathlib import Path

from alpmbd.experiments import risk, sweep_target

SETS = {
    # set: (sweep folder with the fixed grid, the candidate's evaluation, other evaluations by label)
    "val": ("sweeps/val", "evals/val/guard/guard-th-1.5-s0.8", {}),
    "dev": ("sweeps/dev-s-oval-candidates", "evals/dev/alp-tracks-guard", {"plan oracle": "evals/dev/oracle"}),
    # sealed: the oracle's one run there (evals/lookahead/run_sealed.sh); the candidate's numbers are those of
    # evals/sealed/run_sealed.sh
    "test": ("sweeps/test", "evals/test/alp-tracks-guard", {"plan oracle": "evals/test/oracle"}),
    "ood": ("sweeps/ood", "evals/ood/alp-tracks-guard", {"plan oracle": "evals/ood/oracle"}),
}
LOOKAHEAD = "evals/lookahead/{}-tol0.0"


def _evaluation(folder: str, name: str) -> dict:
    summary = json.loads(Path(folder, "summary.json").read_text())
    episodes = json.loads(Path(folder, "episodes.json").read_text())
    return {"name": name, **summary, "episodes": episodes["episodes"] if isinstance(episodes, dict) else episodes}


def _ci(d: dict) -> str:
    return f"{d['mean']:+.2f} [{d['low']:+.2f}, {d['high']:+.2f}]"


def main() -> None:
    for name, (sweep, candidate, others) in SETS.items():
        folder = Path(LOOKAHEAD.format(name))
        if not (folder / "summary.json").is_file():
            print(f"### `{name}`: not run ({folder} has no summary.json)\n")
            continue
        payload = json.loads(Path(sweep, "sweep.json").read_text())
        points = {p["name"]: p for p in payload["points"] if p["kind"] == "grid"}
        for p in points.values():
            p["episodes"] = json.loads(Path(sweep, "points", f"{p['name']}.json").read_text())["episodes"]
        fixed = list(points.values())
        oracle = _evaluation(str(folder), "look-ahead oracle")
        label = f"ALP+guard ({candidate})"
        shown = [oracle, _evaluation(candidate, label)] + [_evaluation(v, k) for k, v in others.items()]
        check = sweep_target.target_check(fixed, shown)
        best = check["best_fixed"]
        print(f"### `{name}` ({oracle['summary']['episodes']} episodes)\n")
        print(
            print(
                "| point | mean T | reward (95% t CI) | worst episode | collision rate | minus best fixed, paired "
                "| saving at the best fixed reward |"
            )
        )
        print("| --- | --- | --- | --- | --- | --- | --- |")
        best_point = points[best["name"]]
        for p in check["policies"]:
            r = p["reward"]
            src = next(s for s in shown if s["name"] == p["name"])
            diff = risk.compare(src["episodes"], best_point["episodes"])["difference"]
            saving = "-" if p["saving_T"] is None else f"{p['saving_T']:.2f} levels"
            print(
                f"| {p['name']} | {p['mean_T']:.2f} | {r['mean']:.2f} [{r['low']:.2f}, {r['high']:.2f}] | "
                f"{p['risk']['worst']:.2f} | {p['collision_rate']:.3f} | {_ci(diff)} | {saving} |"
            )
        b = best_point["summary"]
        print(
            f"| best fixed: {best['name']} | {b['mean_T']:.2f} | {b['reward']['mean']:.2f} "
            f"[{b['reward']['low']:.2f}, {b['reward']['high']:.2f}] | {b['worst_reward']:.2f} | "
            f"{b['collision_rate']:.3f} | - | - |"
        )
        room = check["headroom"]
        share = room["share"].get(label)
        saving = (
            "none (it does not reach that reward)"
            if room["oracle_saving_T"] is None
            else (f"{room['oracle_saving_T']:.2f} levels per step")
        )
        print(
            f"\nThe look-ahead oracle's saving at the best fixed reward: {saving}; the share of it the candidate "
            f"captures: {'n/a' if share is None else f'{share:.2f}'}.\n"
        )


if __name__ == "__main__":
    main()

"""The headroom of adaptivity by the closed-loop look-ahead oracle, on `val`, `dev`, `test`, `ood` (markdown).

Run from the repository root after `studies/lookahead/run.sh val`, `run.sh dev` and `run.sh test ood`:
`python studies/lookahead/summarize.py [--compact]`. The fixed schedules and the candidate come from the sweeps
of the same episodes (`results/sweeps/val`, `results/sweeps/dev-s-oval-candidates`); the section "The headroom,
by a closed-loop oracle" of `docs/adaptive.md` is this output.
"""

import json
from pathlib import Path

from alpmbd import records
from alpmbd.evaluation import risk, sweep_target


def _run(study: str, name: str) -> str:
    """A packed evaluation: record ``name`` of the study's book."""
    return f"results/evals/{study}/evaluations.jsonl#{name}"


SETS = {
    # set: (sweep folder with the fixed grid, the candidate's evaluation, other evaluations by label)
    "val": ("results/sweeps/val", _run("val/guard", "guard-th-1.5-s0.8"), {}),
    "dev": (
        "results/sweeps/dev-s-oval-candidates",
        _run("dev", "alp-tracks-guard"),
        {"plan oracle": _run("dev", "oracle")},
    ),
    # sealed: the oracle's one run there (studies/lookahead/run.sh test ood); the candidate's numbers are those of
    # studies/sealed/run_sealed.sh
    "test": ("results/sweeps/test", _run("test", "alp-tracks-guard"), {"plan oracle": _run("test", "oracle")}),
    "ood": ("results/sweeps/ood", _run("ood", "alp-tracks-guard"), {"plan oracle": _run("ood", "oracle")}),
}
LOOKAHEAD = "results/evals/lookahead/evaluations.jsonl#{}-tol0.0"


def _evaluation(ref: str, name: str) -> dict:
    run = records.read_run(ref, ("summary", "episodes"))
    summary, episodes = run["summary"], run["episodes"]
    return {"name": name, **summary, "episodes": episodes["episodes"] if isinstance(episodes, dict) else episodes}


def _ci(d: dict) -> str:
    return f"{d['mean']:+.2f} [{d['low']:+.2f}, {d['high']:+.2f}]"


ORACLE_FAMILY = ("lp", (0.3, 0.8))
"""The fixed schedules the oracle chooses among: LP-MBD at the oracle's sigma_max values (the sweep's T)."""


def _in_family(point: dict) -> bool:
    s = point["scheduler"]
    return s.get("method") == ORACLE_FAMILY[0] and round(s["params"].get("sigma_max", -1), 6) in ORACLE_FAMILY[1]


def _table(name: str, fixed: list[dict], shown: list[dict], against: str) -> dict:
    check = sweep_target.target_check(fixed, shown)
    best = next(p for p in fixed if p["name"] == check["best_fixed"]["name"])
    print(f"Against the best of {against}: **{best['name']}**\n")
    print(
        "| point | mean T | reward (95% t CI) | worst episode | collision rate | minus the best fixed, paired "
        "| levels saved at its reward |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for p in check["policies"]:
        r = p["reward"]
        src = next(s for s in shown if s["name"] == p["name"])
        diff = risk.compare(src["episodes"], best["episodes"])["difference"]
        saving = "-" if p["saving_T"] is None else f"{p['saving_T']:.2f}"
        print(
            f"| {p['name']} | {p['mean_T']:.2f} | {r['mean']:.2f} [{r['low']:.2f}, {r['high']:.2f}] | "
            f"{p['risk']['worst']:.2f} | {p['collision_rate']:.3f} | {_ci(diff)} | {saving} |"
        )
    b, worst = best["summary"], risk.episode_risk(best["episodes"])["worst"]
    print(
        f"| {best['name']} | {b['mean_T']:.2f} | {b['reward']['mean']:.2f} "
        f"[{b['reward']['low']:.2f}, {b['reward']['high']:.2f}] | {worst:.2f} | {b['collision_rate']:.3f} | - | - |"
    )
    room = check["headroom"]
    share = room["share"].get(shown[1]["name"])
    saving = (
        "none: it does not reach that reward"
        if room["oracle_saving_T"] is None
        else (f"{room['oracle_saving_T']:.2f} levels per step")
    )
    print(
        f"\nThe oracle's saving at that reward: {saving}; the candidate's share of it: "
        f"{'n/a' if share is None else f'{share:.2f}'}.\n"
    )
    return check


def _compact_row(name: str, fixed: list[dict], shown: list[dict], against: str) -> str:
    check = sweep_target.target_check(fixed, shown)
    best = next(p for p in fixed if p["name"] == check["best_fixed"]["name"])
    oracle, cand = check["policies"][0], check["policies"][1]
    d_o = risk.compare(shown[0]["episodes"], best["episodes"])["difference"]
    d_c = risk.compare(shown[1]["episodes"], best["episodes"])["difference"]
    room = check["headroom"]
    saving = "none" if room["oracle_saving_T"] is None else f"{room['oracle_saving_T']:.2f}"
    share = room["share"].get(shown[1]["name"])
    own = "n/a" if cand["saving_T"] is None else f"{cand['saving_T']:.2f}"
    part = "n/a" if share is None else f"{share:.2f}"
    b = best["summary"]
    return (
        f"| `{name}` | {against} | {best['name']} ({b['mean_T']:.0f}, {b['reward']['mean']:.2f}) | "
        f"{oracle['mean_T']:.2f}, {oracle['reward']['mean']:.2f} | {_ci(d_o)} | {saving} | "
        f"{cand['mean_T']:.2f}, {cand['reward']['mean']:.2f} | {_ci(d_c)} | {own} | {part} |"
    )


def compact() -> None:
    """One table: per set, against all fixed schedules and against the oracle's own family."""
    print(
        "| set | against | best fixed (T, reward) | oracle T, reward | oracle - best, paired | oracle's saving "
        "| ALP+guard T, reward | ALP - best, paired | ALP's saving | ALP's share |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, (sweep, candidate, _) in SETS.items():
        folder = LOOKAHEAD.format(name)
        if not records.has_run(folder, ("summary",)):
            continue
        payload = json.loads(Path(sweep, "sweep.json").read_text())
        fixed = [p for p in payload["points"] if p["kind"] == "grid"]
        for p in fixed:
            p["episodes"] = records.read_book(Path(sweep, "points.jsonl"))[p["name"]]["episodes"]
        shown = [_evaluation(str(folder), "look-ahead oracle"), _evaluation(candidate, "ALP+guard")]
        print(_compact_row(name, fixed, shown, f"all {len(fixed)}"))
        print(_compact_row(name, [p for p in fixed if _in_family(p)], shown, "LP 0.3/0.8"))


def main() -> None:
    import sys

    if "--compact" in sys.argv:
        compact()
        return
    for name, (sweep, candidate, others) in SETS.items():
        folder = LOOKAHEAD.format(name)
        if not records.has_run(folder, ("summary",)):
            print(f"### `{name}`: not run (no {folder})\n")
            continue
        payload = json.loads(Path(sweep, "sweep.json").read_text())
        points = {p["name"]: p for p in payload["points"] if p["kind"] == "grid"}
        for p in points.values():
            p["episodes"] = records.read_book(Path(sweep, "points.jsonl"))[p["name"]]["episodes"]
        fixed = list(points.values())
        oracle = _evaluation(str(folder), "look-ahead oracle")
        shown = [oracle, _evaluation(candidate, f"ALP+guard ({candidate})")]
        shown += [_evaluation(v, k) for k, v in others.items()]
        print(f"### `{name}` ({oracle['summary']['episodes']} episodes)\n")
        _table(name, fixed, shown, f"all {len(fixed)} fixed schedules")
        family = [p for p in fixed if _in_family(p)]
        _table(name, family, shown, f"the {len(family)} fixed schedules the oracle chooses among (LP, sigma 0.3, 0.8)")


if __name__ == "__main__":
    main()

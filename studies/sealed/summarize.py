"""Print the sealed evaluation's summary tables (markdown) from `results/sweeps/{test,ood}/sweep.json`.

Run from the repository root after `studies/sealed/run_sealed.sh`: `python studies/sealed/summarize.py`.
The tables in `docs/adaptive.md` ("Results on the sealed sets") are its output.
"""

import json
from pathlib import Path

SETS = ("test", "ood")
CANDIDATE = "alp0-alp-tracks-guard"


def _ci(d: dict) -> str:
    return f"{d['mean']:+.2f} [{d['low']:+.2f}, {d['high']:+.2f}]"


def main() -> None:
    for name in SETS:
        payload = json.loads(Path(f"results/sweeps/{name}/sweep.json").read_text())
        target = payload["target"]
        points = {p["name"]: p for p in payload["points"]}
        best = target["best_fixed"]
        print(f"### `{name}` ({points[CANDIDATE]['summary']['episodes']} episodes)\n")
        print("| point | mean T | reward (95% t CI) | worst episode | mean of worst 10% | collision rate | ms/step |")
        print("| --- | --- | --- | --- | --- | --- | --- |")
        shown = [p["name"] for p in target["policies"]] + [best["name"], "cem-T17", "vp-T17", "lp-sigma0.3-T17"]
        for n in dict.fromkeys(shown):
            s = points[n]["summary"]
            r = s["reward"]
            print(
                f"| {n} | {s['mean_T']:.2f} | {r['mean']:.2f} [{r['low']:.2f}, {r['high']:.2f}] | "
                f"{s['worst_reward']:.2f} | {s['tail_mean_reward']:.2f} | {s['collision_rate']:.3f} | "
                f"{s['mean_ms_per_step']:.2f} |"
            )
        cand = next(p for p in target["policies"] if p["name"] == CANDIDATE)
        compared = cand["compared"]
        above = sum(c["difference"]["mean"] >= 0 for c in compared)
        above_ci = sum(c["difference"]["low"] is not None and c["difference"]["low"] > 0 for c in compared)
        worst = min(compared, key=lambda c: c["difference"]["mean"])
        vp = next(c for c in cand["all_compared"] if c["name"] == "vp-T17")
        print(
            f"\nThe candidate against the {len(compared)} fixed schedules with mean T >= its {cand['mean_T']:.2f}: "
            f"above {above} on the mean, {above_ci} with the interval above 0; the smallest margin "
            f"{worst['name']} {_ci(worst['difference'])}; episodes where it collides and such a schedule does not: "
            f"{cand['collides_where_fixed_does_not']}; worst episode against vp-T17 {vp['worst']['difference']:+.2f} "
            f"(track {vp['worst']['track_index']}); the best fixed schedule {best['name']} "
            f"({best['reward']['mean']:.2f} at mean T {best['mean_T']:.2f}).\n"
        )
        room = target.get("headroom")
        if room is not None:
            oracle = next(p for p in target["policies"] if p["name"] == room["oracle"])
            if room["oracle_saving_T"] is None:
                saving = "does not reach the best fixed reward, so it shows no saving there"
            else:
                saving = f"saves {room['oracle_saving_T']:.2f} levels per step at the best fixed reward"
            print(
                f"Headroom: the oracle ({oracle['reward']['mean']:.2f} at mean T {oracle['mean_T']:.2f}) {saving}; "
                f"the candidate saves {cand['saving_T'] or 0:.2f} there.\n"
            )


if __name__ == "__main__":
    main()

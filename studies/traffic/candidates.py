"""The traffic candidates of one set against its fixed-schedule sweep, by scenario kind (markdown).

Run from the repository root: ``python studies/traffic/candidates.py BOOK SWEEP [NAME ...]``. ``BOOK`` is a
study's book of ``alpmbd evaluate`` runs on the set (``results/evals/traffic-<set>/evaluations.jsonl``),
``SWEEP`` the set's sweep folder with those runs placed as ``--policies`` (its ``sweep.json`` holds the
paired target check). ``NAME`` picks runs of the book (default: every run). Each episode drives one
scenario of the set once, the same scenarios and keys for every row, so every comparison is paired.

For every candidate: mean ``T``, mean reward with its 95% interval, the worst episode, the mean of the
worst 10%, the collision rate (episodes with a collision step), the mean reward by kind, and the target of
the sweep (every fixed schedule with at least its mean ``T``: the worst paired difference, and whether
ALP is at least as good and collides nowhere such a point does not).
"""

import sys
from pathlib import Path

import numpy as np

from alpmbd import io, records
from alpmbd.evaluation import statistics
from alpmbd.tasks.traffic import KINDS


def kind_means(episodes: list[dict], field: str = "reward") -> dict[str, float | None]:
    """Mean of ``field`` over each kind's episodes."""
    out = {}
    for k in KINDS:
        values = [e[field] for e in episodes if KINDS[e["tags"]["kind"]] == k and e[field] is not None]
        out[k] = float(np.mean(values)) if values else None
    return out


def main(argv: list[str]) -> None:
    book_path, sweep = Path(argv[0]), Path(argv[1])
    book = records.read_book(book_path)
    names = argv[2:] or list(book)
    if not (sweep / "sweep.json").is_file():
        raise SystemExit(
            f"{sweep}/sweep.json is missing: rerun the set's sweep command (with its points.jsonl there it "
            "evaluates nothing and writes sweep.json again)."
        )
    target = {p["name"]: p for p in io.read_json(sweep / "sweep.json")["target"]["policies"]}
    counts = None
    print(f"### Candidates of {book_path} against the fixed schedules of {sweep}\n")
    rows = []
    for name in names:
        summary, episodes = book[name]["summary"]["summary"], book[name]["episodes"]["episodes"]
        counts = counts or {k: sum(KINDS[e["tags"]["kind"]] == k for e in episodes) for k in KINDS}
        check = next((p for key, p in target.items() if key.endswith(f"-{name}")), None)
        rows.append((name, summary, episodes, check))
    kinds = " | ".join(f"{k} ({counts[k]})" for k in KINDS)
    print(f"| candidate | mean T | reward (95% CI) | worst | worst 10% | collision rate | {kinds} | mean sigma_max "
          "by kind | worst paired difference against a fixed point with as much T | target met |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | " + " | ".join("---" for _ in KINDS) + " | --- | --- | --- |")
    for name, s, episodes, check in rows:
        by_kind = " | ".join("-" if v is None else f"{v:.2f}" for v in kind_means(episodes).values())
        sigmas = "/".join("-" if v is None else f"{v:.2f}" for v in kind_means(episodes, "mean_sigma_max").values())
        worst, met = "-", "-"
        if check is not None:
            diffs = [c for c in check["compared"] if c["difference"]["mean"] is not None]
            if diffs:
                w = min(diffs, key=lambda c: c["difference"]["mean"])
                worst = f"{w['name']}: {statistics.format_interval(w['difference'])}"
            met = "yes" if check["target_met"] else "no"
        print(
            f"| {name} | {s['mean_T']:.2f} | {statistics.format_interval(s['reward'])} | {s['worst_reward']:.2f} | "
            f"{s['tail_mean_reward']:.2f} | {s['collision_rate']:.3f} | {by_kind} | {sigmas} | {worst} | {met} |"
        )


if __name__ == "__main__":
    main(sys.argv[1:])

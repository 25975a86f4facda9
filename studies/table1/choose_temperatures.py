"""Pick each Table I task's temperature from the study's records (seeds 100-104, never reported).

Usage: ``python studies/table1/choose_temperatures.py results/table1-temperatures``

Reads ``lambda<X>/records/cells.jsonl`` (one book per temperature, written by
``run_temperature_study.sh``), and writes ``choice.json`` and ``choice.md`` beside them. The rule, per task:
the temperature whose mean score over the softmax methods (MPPI, VP-MBD, LP-MBD) and the five seeds is the
highest; a temperature with a missing or non-finite cell is no candidate.
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

from alpmbd import io
from alpmbd.experiments.table1 import cells as cells_lib
from alpmbd.experiments.table1.report import task_labels, task_order

METHODS = ("mppi", "vp", "lp")
SEEDS = tuple(range(100, 105))
RULE = (
    "per task, the temperature with the highest mean score over MPPI, VP-MBD and LP-MBD and seeds 100-104 "
    "(quick budget, mujoco backend); a temperature with a missing or non-finite cell is no candidate"
)


def _grid(folder: Path) -> dict[float, dict]:
    books = {}
    for sub in sorted(folder.glob("lambda*")):
        book = cells_lib.read_compact_book(sub / "records")
        if book:
            books[float(sub.name.removeprefix("lambda"))] = book
    if not books:
        raise SystemExit(f"{folder} holds no lambda*/records/cells.jsonl: run run_temperature_study.sh first.")
    return dict(sorted(books.items()))


def choose(folder: Path) -> dict:
    """The choice as JSON: the rule, the grid, per task every temperature's means and the chosen one."""
    books = _grid(folder)
    tasks = task_order({r["key"]["task"] for book in books.values() for r in book.values()})
    out, revisions = {}, set()
    for task in tasks:
        per = {}
        for lam, book in books.items():
            scores = {}
            for m in METHODS:
                recs = [book.get(cells_lib.cell_name(task, m, s)) for s in SEEDS]
                ok = all(r is not None and r["score"] is not None for r in recs)
                scores[m] = statistics.fmean(r["score"] for r in recs) if ok else None
                revisions |= {(r.get("code_revision") or {}).get("commit") for r in recs if r is not None}
            mean = None if None in scores.values() else statistics.fmean(scores.values())
            per[lam] = {"mean": mean, "methods": scores}
        candidates = {lam: v["mean"] for lam, v in per.items() if v["mean"] is not None}
        chosen = max(candidates, key=candidates.get) if candidates else None
        out[task] = {"chosen": chosen, "by_temperature": {str(k): v for k, v in per.items()}}
    return {
        "rule": RULE,
        "seeds": list(SEEDS),
        "methods": list(METHODS),
        "grid": list(books),
        "scale": "quick",
        "backend": "mujoco",
        "code_revisions": sorted(r for r in revisions if r),
        "tasks": out,
    }


def markdown(choice: dict) -> str:
    """``choice.md``: per task the mean score at every temperature (bold: chosen) and the chosen one."""
    grid = choice["grid"]
    labels = task_labels(choice["tasks"])
    lines = [
        "# Table I temperatures, chosen on seeds 100-104",
        "",
        f"Rule: {choice['rule']}. Each entry: the mean over the three methods (MPPI / VP-MBD / LP-MBD in brackets).",
        "",
        "| Task | " + " | ".join(f"lambda = {g:g}" for g in grid) + " | chosen |",
        "|---" * (len(grid) + 2) + "|",
    ]
    for task, row in choice["tasks"].items():
        cells = []
        for g in grid:
            v = row["by_temperature"][str(g)]
            if v["mean"] is None:
                cells.append("n/a")
                continue
            each = " / ".join("n/a" if x is None else f"{x:.3f}" for x in v["methods"].values())
            text = f"{v['mean']:.3f} ({each})"
            cells.append(f"**{text}**" if g == row["chosen"] else text)
        lines.append(f"| {labels[task]} | " + " | ".join(cells) + f" | {row['chosen']:g} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    folder = Path(argv[1] if len(argv) > 1 else "results/table1-temperatures")
    choice = choose(folder)
    io.write_json(folder / "choice.json", choice)
    io.write_text(folder / "choice.md", markdown(choice))
    print(markdown(choice))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

"""Table I's temperature study: its one book of records, and the rule that picks each task's temperature.

Usage (from the repository root; ``run_temperature_study.sh`` calls all three)::

    python studies/table1/choose_temperatures.py unpack BOOK DIR   # BOOK's cells into DIR/lambda<X>/records
    python studies/table1/choose_temperatures.py pack DIR BOOK     # DIR/lambda<X>/records into BOOK
    python studies/table1/choose_temperatures.py choose BOOK       # the rule: prints the table and the choice

The book holds every cell of the study (seeds 100-104, never reported), named
``lambda<X>/<task>/<method>-seed<k>``. The rule, per task: the temperature whose mean score over the softmax
methods (MPPI, VP-MBD, LP-MBD) and the five seeds is the highest; a temperature with a missing or
non-finite cell is no candidate.
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

from alpmbd import records as books
from alpmbd.experiments.table1 import cells as cells_lib
from alpmbd.experiments.table1.report import task_labels, task_order

METHODS = ("mppi", "vp", "lp")
SEEDS = tuple(range(100, 105))
RULE = (
    "per task, the temperature with the highest mean score over MPPI, VP-MBD and LP-MBD and seeds 100-104 "
    "(quick budget, mujoco backend); a temperature with a missing or non-finite cell is no candidate"
)


def _split(name: str) -> tuple[str, str]:
    """``("0.1", "ant/mppi-seed100")`` of ``"lambda0.1/ant/mppi-seed100"``."""
    head, _, cell = name.partition("/")
    return head.removeprefix("lambda"), cell


def by_temperature(book: Path) -> dict[float, dict]:
    """``{lambda: {cell name: compact record}}`` of the study's book, in increasing ``lambda``."""
    grid: dict[float, dict] = {}
    for name, record in books.read_book(book).items():
        lam, cell = _split(name)
        grid.setdefault(float(lam), {})[cell] = record
    if not grid:
        raise SystemExit(f"{book} holds no records: run studies/table1/run_temperature_study.sh first.")
    return dict(sorted(grid.items()))


def unpack(book: Path, folder: Path) -> None:
    """Write the book's cells into ``folder/lambda<X>/records/cells.jsonl`` (the ``--records`` of each run)."""
    for name, record in books.read_book(book).items():
        lam, cell = _split(name)
        books.put_record(folder / f"lambda{lam}" / "records" / cells_lib.COMPACT_BOOK, cell, record)


def pack(folder: Path, book: Path) -> None:
    """Put every ``folder/lambda<X>/records`` cell into the book (as ``lambda<X>/<cell name>``)."""
    for sub in sorted(folder.glob("lambda*")):
        for cell, record in cells_lib.read_compact_book(sub / "records").items():
            books.put_record(book, f"{sub.name}/{cell}", record)


def choose(book: Path) -> dict:
    """The choice as JSON: the rule, the grid, per task every temperature's means and the chosen one."""
    grid = by_temperature(book)
    tasks = task_order({r["key"]["task"] for cells in grid.values() for r in cells.values()})
    out, revisions = {}, set()
    for task in tasks:
        per = {}
        for lam, cells in grid.items():
            scores = {}
            for m in METHODS:
                recs = [cells.get(cells_lib.cell_name(task, m, s)) for s in SEEDS]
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
        "grid": list(grid),
        "scale": "quick",
        "backend": "mujoco",
        "code_revisions": sorted(r for r in revisions if r),
        "tasks": out,
    }


def markdown(choice: dict) -> str:
    """The table of ``docs/brax.md``: per task the mean score at every temperature (bold: chosen)."""
    grid = choice["grid"]
    labels = task_labels(choice["tasks"])
    lines = [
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
    command, *paths = argv[1:] or ["choose", "results/table1-temperatures/cells.jsonl"]
    if command == "unpack" and len(paths) == 2:
        unpack(Path(paths[0]), Path(paths[1]))
    elif command == "pack" and len(paths) == 2:
        pack(Path(paths[0]), Path(paths[1]))
    elif command == "choose" and len(paths) == 1:
        choice = choose(Path(paths[0]))
        print(markdown(choice), end="")
        print("chosen: " + ", ".join(f"{t} {row['chosen']:g}" for t, row in choice["tasks"].items()))
    else:
        raise SystemExit(__doc__)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

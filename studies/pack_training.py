"""Commit finished training runs compactly: ``policy.json``/``policy.npz`` under ``results/training/<run>/``,
the run's curve (by column: ``{field: [value per iteration]}``) and provenance as one record of
``results/training/runs.jsonl``.

Run from the repository root: ``python studies/pack_training.py [--book BOOK] runs/RUN [runs/RUN ...]``
(default book ``results/training/runs.jsonl``; the traffic study's runs go to ``results/training/traffic.jsonl``,
which keeps each book under the 2 MiB a tracked file may hold). A run that is not finished (no
``policy.json``) is refused; the optimizer checkpoint is not kept.
"""

import csv
import shutil
import sys
from pathlib import Path

from alpmbd import io, records

BOOK = Path("results/training/runs.jsonl")


def _number(text: str):
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def main(argv: list[str]) -> None:
    book = BOOK
    if argv[:1] == ["--book"]:
        book, argv = Path(argv[1]), argv[2:]
    for folder in map(Path, argv):
        if not (folder / "policy.json").is_file():
            raise SystemExit(f"{folder} holds no finished run (no policy.json).")
        with open(folder / "curve.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        curve = {k: [_number(row[k]) for row in rows] for k in rows[0]}  # by column: each key once
        records.put_record(book, folder.name, {"provenance": io.read_json(folder / "provenance.json"), "curve": curve})
        target = Path("results/training") / folder.name
        target.mkdir(parents=True, exist_ok=True)
        for name in ("policy.json", "policy.npz"):
            shutil.copyfile(folder / name, target / name)
        print(f"{folder} -> {target} and {book}#{folder.name}")


if __name__ == "__main__":
    main(sys.argv[1:])

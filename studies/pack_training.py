"""Commit finished training runs compactly: one record per run in a book of ``results/training/``, holding the
run's policy (``policy``: its ``policy.json``; ``policy.npz``, base64), its curve (by column: ``{field: [value per
iteration]}``) and its provenance.

Run from the repository root: ``python studies/pack_training.py [--book BOOK] runs/RUN [runs/RUN ...]``; the book
is the vehicle's ``results/training/runs.jsonl`` unless ``--book`` names another (the traffic study's
``results/training/traffic.jsonl``). ``BOOK#RUN`` loads as a policy folder wherever a policy is read (``alpmbd
evaluate --policy``, ``sweep --policies``), and ``alpmbd book unpack`` writes the folder back. A run that is not
finished (no ``policy.json``) is refused; the optimizer checkpoint is not kept.
"""

import csv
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
        record = {
            "provenance": io.read_json(folder / "provenance.json"),
            "curve": curve,
            "policy": io.read_json(folder / "policy.json"),
            "policy.npz": records.binary_entry((folder / "policy.npz").read_bytes()),
        }
        records.put_record(book, folder.name, record)
        print(f"{folder} -> {book}#{folder.name} (policy included)")


if __name__ == "__main__":
    main(sys.argv[1:])

"""Commit finished training runs compactly: ``policy.json``/``policy.npz`` under ``results/training/<run>/``,
the run's curve (by column: ``{field: [value per iteration]}``) and provenance as one record of
``results/training/runs.jsonl``.

Run from the repository root: ``python studies/pack_training.py [--book BOOK] runs/RUN [runs/RUN ...]``.
Without ``--book``, the policy goes to ``results/training/<run>/`` and the curve to ``results/training/runs.jsonl``.
With ``--book BOOK`` (the traffic study's ``results/training/traffic.jsonl``), the record also holds the policy
(``policy`` and ``policy.npz``, base64): ``BOOK#RUN`` loads as a policy folder wherever a task's policy is read
(``alpmbd evaluate --policy``, ``sweep --policies``), and ``alpmbd book unpack`` writes the folder back. A run
that is not finished (no ``policy.json``) is refused; the optimizer checkpoint is not kept.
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
    book, inline = BOOK, False
    if argv[:1] == ["--book"]:
        book, argv, inline = Path(argv[1]), argv[2:], True
    for folder in map(Path, argv):
        if not (folder / "policy.json").is_file():
            raise SystemExit(f"{folder} holds no finished run (no policy.json).")
        with open(folder / "curve.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        curve = {k: [_number(row[k]) for row in rows] for k in rows[0]}  # by column: each key once
        record = {"provenance": io.read_json(folder / "provenance.json"), "curve": curve}
        if inline:  # the policy rides in the record: BOOK#RUN loads as a policy folder
            record |= {"policy": io.read_json(folder / "policy.json"),
                       "policy.npz": records.binary_entry((folder / "policy.npz").read_bytes())}  # fmt: skip
            records.put_record(book, folder.name, record)
            print(f"{folder} -> {book}#{folder.name} (policy included)")
            continue
        records.put_record(book, folder.name, record)
        target = Path("results/training") / folder.name
        target.mkdir(parents=True, exist_ok=True)
        for name in ("policy.json", "policy.npz"):
            shutil.copyfile(folder / name, target / name)
        print(f"{folder} -> {target} and {book}#{folder.name}")


if __name__ == "__main__":
    main(sys.argv[1:])

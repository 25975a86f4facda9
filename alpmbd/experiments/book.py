"""``alpmbd book``: run folders into one book of compact records and back (:mod:`alpmbd.records`).

A study that runs many ``alpmbd evaluate`` commands commits one book instead of a folder
of files per run: ``alpmbd book pack BOOK FOLDER...`` puts each folder's JSON files into
one record (named by the folder, or by its path under ``--root``); ``alpmbd book unpack
BOOK OUT [--name NAME...]`` writes records back as folders; ``alpmbd book list BOOK`` names
them. A packed run is also read in place as ``BOOK.jsonl#NAME`` (``alpmbd sweep --policies``).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from alpmbd import records, validation

ACTIONS = ("pack", "unpack", "list")
"""What ``alpmbd book`` does with the book."""


@dataclasses.dataclass(frozen=True)
class BookConfig:
    """One ``alpmbd book`` call.

    Attributes:
      action: one of :data:`ACTIONS`.
      book: the book's path, ending in ``.jsonl``.
      folders: ``pack``: the run folders to put in (at least one).
      root: ``pack``: record names are the folders' paths under ``root`` (default: their names).
      names: ``unpack``: the records to write back (default: all).
    """

    action: str
    book: str
    folders: tuple[str, ...] = ()
    root: str | None = None
    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        validation.check_choice("action", self.action, ACTIONS)
        if not self.book.endswith(records.BOOK_SUFFIX):
            raise validation.InputError(f"book must be a {records.BOOK_SUFFIX} file, got {self.book!r}.")
        object.__setattr__(self, "folders", tuple(self.folders))
        object.__setattr__(self, "names", tuple(self.names))
        if self.action == "pack" and not self.folders:
            raise validation.InputError("book pack needs at least one run folder.")
        missing = [f for f in self.folders if not Path(f).is_dir()]
        if missing:
            raise validation.InputError(f"run folder {missing[0]} does not exist.")
        if self.root is not None:
            outside = [f for f in self.folders if not Path(f).resolve().is_relative_to(Path(self.root).resolve())]
            if outside:
                raise validation.InputError(f"run folder {outside[0]} is not under --root {self.root}.")

    def record_names(self) -> dict[str, Path]:
        """``{record name: folder}`` of ``pack`` (names unique, or one sentence naming the clash)."""
        named: dict[str, Path] = {}
        for folder in map(Path, self.folders):
            name = folder.name if self.root is None else folder.resolve().relative_to(Path(self.root).resolve())
            name = Path(name).as_posix()
            if name in named:
                raise validation.InputError(f"two run folders would be record {name!r}; pack them with --root.")
            named[name] = folder
        return named


COMMAND = "book"
"""The ``alpmbd`` subcommand this module registers."""
Config = BookConfig


def run(config: BookConfig, out: str | Path | None = None, progress: bool = False) -> dict:
    """Do ``config.action``; ``out`` is ``unpack``'s folder. Returns ``{"action", "book", "names", "folders"}``."""
    del progress  # one quick pass, no bar
    if config.action == "pack":
        packed = records.pack_folders(config.record_names(), config.book)
        return {"action": "pack", "book": config.book, "names": list(packed), "folders": list(config.folders)}
    if config.action == "unpack":
        if out is None:
            raise validation.InputError("book unpack needs an output folder.")
        folders = records.unpack_book(config.book, out, config.names or None)
        return {"action": "unpack", "book": config.book, "names": [f.name for f in folders],
                "folders": [str(f) for f in folders]}  # fmt: skip
    if not Path(config.book).is_file():
        raise validation.InputError(f"book {config.book} does not exist.")
    return {"action": "list", "book": config.book, "names": list(records.read_book(config.book)), "folders": []}


def format_summary(payload: dict) -> str:
    """One line per record (``list``), or what was packed or unpacked."""
    if payload["action"] == "list":
        return "\n".join(payload["names"])
    verb = "packed into" if payload["action"] == "pack" else "unpacked from"
    return f"{len(payload['names'])} run(s) {verb} {payload['book']}: {', '.join(payload['names'])}"


def _cmd(args: argparse.Namespace) -> int:
    config = BookConfig(
        action=args.action,
        book=args.book,
        folders=tuple(args.folders) if args.action == "pack" else (),
        root=args.root,
        names=tuple(args.name or ()),
    )
    out = args.folders[0] if args.action == "unpack" and args.folders else None
    if args.action == "unpack" and len(args.folders) != 1:
        raise validation.InputError("book unpack takes one output folder after the book.")
    print(format_summary(run(config, out)))
    return 0


def add_subcommand(subparsers) -> None:
    """Register ``alpmbd book {pack,unpack,list} BOOK [FOLDER...] [--root DIR] [--name NAME...]``."""
    p = subparsers.add_parser(
        COMMAND,
        help="run folders into one book of compact records (.jsonl) and back",
        description="Pack run folders (e.g. alpmbd evaluate outputs) into one book of compact records, one JSON "
        "line per run (every .json file, and .npz files as base64), unpack records back into folders, or list a "
        "book's records.",
    )
    p.add_argument("action", choices=ACTIONS, help="pack FOLDER... into BOOK, unpack BOOK into OUT, or list BOOK")
    p.add_argument("book", help="the book, a .jsonl file")
    p.add_argument("folders", nargs="*", metavar="FOLDER", help="pack: run folders; unpack: the output folder")
    p.add_argument("--root", default=None, help="pack: name records by their folder's path under this folder")
    p.add_argument("--name", action="append", default=None, help="unpack: a record to write back (repeatable)")
    p.set_defaults(func=_cmd)

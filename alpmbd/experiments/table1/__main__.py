"""``python -m alpmbd.experiments.table1 ...``: the same options as ``alpmbd table1``."""

import argparse
import sys

from alpmbd import validation
from alpmbd.experiments.table1 import add_subcommand


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` (default: the command line) as ``alpmbd table1`` options and run; returns the exit status."""
    parser = argparse.ArgumentParser(prog="table1")
    add_subcommand(parser.add_subparsers(dest="command", required=True))
    parsed = parser.parse_args(["table1", *(sys.argv[1:] if argv is None else argv)])
    try:
        return parsed.func(parsed)
    except validation.InputError as err:
        print(f"alpmbd table1: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

"""Time this tree's code against an older commit's, interleaved, on the same machine: the speed-up as a ratio.

The older commit is checked out once into a detached git worktree (``<tmp>/alpmbd-baseline-<rev>``). Each
round runs :mod:`timing_child` twice, once with this tree's ``alpmbd`` on ``PYTHONPATH`` and once with the
worktree's, in turn, so drift on a noisy machine hits both alike; the ratio is of the medians over rounds.
Both sides run the same child script (from this tree), which uses only API that both commits have.

    python benchmarks/side_by_side.py control-step [--baseline ec28016] [--rounds 5]
    python benchmarks/side_by_side.py ppo [--baseline ec28016] [--rounds 3]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
BASELINE = "ec28016"
"""The commit the speed work of the cluster/speed issue started from ("today's code" there)."""
CHILD = HERE / "timing_child.py"


def worktree(rev: str) -> Path:
    """A detached worktree of ``rev`` (made on first use, reused after); its path."""
    commit = subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", "--short", rev], check=True, capture_output=True, text=True
    ).stdout.strip()
    path = Path(tempfile.gettempdir()) / f"alpmbd-baseline-{commit}"
    if not (path / "alpmbd" / "__init__.py").is_file():
        subprocess.run(["git", "-C", str(ROOT), "worktree", "prune"], check=True)
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", "--force", str(path), commit],
            check=True,
            capture_output=True,
        )
    return path


def child(tree: Path, what: str, args: list[str]) -> dict:
    """Run the timing child for ``what`` with ``tree``'s ``alpmbd``; its JSON."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    done = subprocess.run(
        [sys.executable, str(CHILD), what, *args], env=env, check=True, capture_output=True, text=True, cwd=tree
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def compare(what: str, baseline: str, rounds: int, args: list[str]) -> dict:
    """Interleaved rounds of ``what`` on this tree and on ``baseline``; medians and their ratio (> 1: faster now)."""
    old = worktree(baseline)
    runs: dict[str, list[dict]] = {"this": [], "baseline": []}
    for _ in range(rounds):
        runs["this"].append(child(ROOT, what, args))
        runs["baseline"].append(child(old, what, args))
    key = {"control-step": "median_ms", "ppo": "env_steps_per_s"}[what]
    medians = {side: statistics.median(r[key] for r in results) for side, results in runs.items()}
    faster = medians["baseline"] / medians["this"] if key == "median_ms" else medians["this"] / medians["baseline"]
    return {
        "what": what,
        "metric": key,
        "baseline_rev": baseline,
        "rounds": rounds,
        "this": medians["this"],
        "baseline": medians["baseline"],
        "speedup": faster,
        "per_round": runs,
        "checks": {side: [r.get("check") for r in results] for side, results in runs.items()},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=("control-step", "ppo"))
    parser.add_argument("--baseline", default=BASELINE, help=f"the older commit [{BASELINE}]")
    parser.add_argument("--rounds", type=int, default=5)
    args, rest = parser.parse_known_args()
    print(json.dumps(compare(args.what, args.baseline, args.rounds, rest), indent=2))


if __name__ == "__main__":
    main()

#!/usr/bin/env bash
# The closed-loop look-ahead oracle, tolerance 0 (the best outcome per segment: no choice made on data),
# 2 probes, segment 20, window 40, on the sets named: `run.sh val`, `run.sh dev` (dev,s,oval), `run.sh test ood`.
# On test and ood it is for the headroom only. The oracle is an instrument, not a candidate: its settings
# were fixed before any run, the candidate's sealed numbers are the ones studies/sealed/run_sealed.sh
# wrote, and nothing is chosen on these results. It is still a second look at the sealed sets, and says so.
# Run from the repository root of a clean checkout, with nothing else timed beside it; a run already in
# the book is skipped.
set -euo pipefail
source studies/lib.sh
BOOK=results/evals/lookahead/evaluations.jsonl
OUT=runs/studies/lookahead
[ $# -gt 0 ] || { echo "usage: studies/lookahead/run.sh SET... (val, dev, test, ood)" >&2; exit 2; }
unpack $BOOK $OUT
for SET in "$@"; do
  TRACKS=$SET
  [ "$SET" != dev ] || TRACKS=dev,s,oval
  evaluate_into $OUT/$SET-tol0.0 --oracle --oracle-outcome lookahead --oracle-probes 2 \
    --oracle-segment 20 --oracle-window 40 --oracle-tolerance 0.0 --tracks $TRACKS
done
pack $BOOK $OUT

#!/usr/bin/env bash
# The closed-loop look-ahead oracle on val: its tolerance is chosen here (evals/lookahead/choose.py).
# Run from the repository root of a clean checkout, with nothing else timed beside it; each command
# writes its own folder and is skipped when done.
set -euo pipefail
for TOL in 0.0 0.05; do
  O=evals/lookahead/val-tol$TOL
  [ -f $O/summary.json ] || alpmbd evaluate --oracle --oracle-outcome lookahead --oracle-probes 2 \
    --oracle-segment 20 --oracle-window 40 --oracle-tolerance $TOL --tracks val --quiet --out $O
done

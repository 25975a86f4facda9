#!/usr/bin/env bash
# The closed-loop look-ahead oracle on dev (tolerance 0: the best outcome per segment, no choice made on data).
set -euo pipefail
O=evals/lookahead/dev-tol0.0
[ -f $O/summary.json ] || alpmbd evaluate --oracle --oracle-outcome lookahead --oracle-probes 2 \
  --oracle-segment 20 --oracle-window 40 --oracle-tolerance 0.0 --tracks dev,s,oval --quiet --out $O

#!/usr/bin/env bash
# The closed-loop look-ahead oracle on the sealed sets, for the headroom only. The oracle is an
# instrument, not a candidate: its settings (tolerance 0, 2 probes, segment 20, window 40) were fixed
# before any run, the candidate's sealed numbers are the ones evals/sealed/run_sealed.sh wrote, and
# nothing is chosen on these results. It is still a second look at test and ood, and says so.
set -euo pipefail
for SET in test ood; do
  O=evals/lookahead/$SET-tol0.0
  [ -f $O/summary.json ] || alpmbd evaluate --oracle --oracle-outcome lookahead --oracle-probes 2 \
    --oracle-segment 20 --oracle-window 40 --oracle-tolerance 0.0 --tracks $SET --quiet --out $O
done

#!/usr/bin/env bash
# The shipped policy without a guard, with guards (threshold -1.5, fallback T 25) at fallback
# sigma_max 0.3 / 0.5 / 0.8, and VP-MBD T 17, LP-MBD 0.3 T 25 and CEM T 17, on the hand-made
# track, 10 seeds each, into results/evals/hand/evaluations.jsonl. Run from the repository root.
set -euo pipefail
source studies/lib.sh
T=results/evals/hand/early-obstacle.json
BOOK=results/evals/hand/evaluations.jsonl
OUT=runs/studies/hand
P=alpmbd/policies/alp-tracks
unpack $BOOK $OUT
evaluate_into $OUT/alp-no-guard --policy $P --tracks $T --seeds 10
for s in 0.3 0.5 0.8; do
  evaluate_into $OUT/alp-guard-s$s --policy $P --tracks $T --seeds 10 --guard --guard-sigma-max $s
done
evaluate_into $OUT/vp-T17 --method vp --T 17 --tracks $T --seeds 10
evaluate_into $OUT/lp0.3-T25 --method lp --sigma-max 0.3 --T 25 --tracks $T --seeds 10
evaluate_into $OUT/cem-T17 --method cem --T 17 --tracks $T --seeds 10
pack $BOOK $OUT

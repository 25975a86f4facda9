#!/usr/bin/env bash
# The shipped policy without a guard, with guards (threshold -1.5, fallback T 25) at fallback
# sigma_max 0.3 / 0.5 / 0.8, and VP-MBD T 17, LP-MBD 0.3 T 25 and CEM T 17, on the hand-made
# track, 10 seeds each. Run from the repository root.
set -euo pipefail
T=evals/hand/early-obstacle.json
OUT=evals/hand
P=alpmbd/policies/alp-tracks
alpmbd evaluate --policy $P --tracks $T --seeds 10 --quiet --out $OUT/alp-no-guard
for s in 0.3 0.5 0.8; do
  alpmbd evaluate --policy $P --tracks $T --seeds 10 --guard --guard-sigma-max $s --quiet --out $OUT/alp-guard-s$s
done
alpmbd evaluate --method vp --T 17 --tracks $T --seeds 10 --quiet --out $OUT/vp-T17
alpmbd evaluate --method lp --sigma-max 0.3 --T 25 --tracks $T --seeds 10 --quiet --out $OUT/lp0.3-T25
alpmbd evaluate --method cem --T 17 --tracks $T --seeds 10 --quiet --out $OUT/cem-T17

#!/usr/bin/env bash
# The temperature study on the 20 validation tracks of the time (today the first 20 of `val`):
# every softmax method's reward depends on lambda; CEM (elite mean) does not use it.
# Run from the repository root. (It ran as `--tracks val`, which meant these 20 then; today val is 50 tracks.)
set -euo pipefail
source studies/lib.sh
BOOK=results/evals/val20/evaluations.jsonl
OUT=runs/studies/val20
VAL20=$(seq -f 'gen-%g' 20000 20019 | paste -sd, -)
unpack $BOOK $OUT
for lam in 0.01 0.03 0.1 0.3 1.0; do
  evaluate_into "$OUT/lp-0.3-T17-t$lam" --method lp --T 17 --sigma-max 0.3 --tracks "$VAL20" --temperature "$lam"
done
for lam in 0.01 0.03 0.1 0.3; do
  evaluate_into "$OUT/vp-T17-t$lam" --method vp --T 17 --tracks "$VAL20" --temperature "$lam"
done
evaluate_into $OUT/cem-T17 --method cem --T 17 --tracks "$VAL20"
pack $BOOK $OUT

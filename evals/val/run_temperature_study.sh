#!/usr/bin/env bash
# The temperature study on the 20 validation tracks (never the test set): every softmax method's
# reward depends on lambda; CEM (elite mean) does not use it. Run from the repository root.
set -euo pipefail
for lam in 0.01 0.03 0.1 0.3 1.0; do
  alpmbd evaluate --method lp --T 17 --sigma-max 0.3 --tracks val --temperature "$lam" --quiet --out "evals/val/lp-0.3-T17-t$lam"
done
for lam in 0.01 0.03 0.1 0.3; do
  alpmbd evaluate --method vp --T 17 --tracks val --temperature "$lam" --quiet --out "evals/val/vp-T17-t$lam"
done
alpmbd evaluate --method cem --T 17 --tracks val --quiet --out evals/val/cem-T17

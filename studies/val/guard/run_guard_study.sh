#!/usr/bin/env bash
# The guard's settings, chosen on the 50 validation tracks: the shipped policy without a guard, and with
# guards at threshold -1.5 and fallback sigma_max 0.3 / 0.5 / 0.8, and at thresholds -1 and -2 with 0.5
# (fallback T 25 throughout). `choose_guard.py` then applies its rule (written after a first, identical run had been read):
# the highest mean validation reward, ties within 0.05 going to the lower mean T. Run from the
# repository root, with nothing else running (the ms/step columns are measured).
set -euo pipefail
source studies/lib.sh
BOOK=results/evals/val/guard/evaluations.jsonl
OUT=runs/studies/val-guard
P=alpmbd/policies/alp-tracks
unpack $BOOK $OUT
evaluate_into $OUT/no-guard --policy $P --tracks val
for s in 0.3 0.5 0.8; do
  evaluate_into $OUT/guard-th-1.5-s$s --policy $P --tracks val --guard --guard-threshold -1.5 --guard-T 25 --guard-sigma-max $s
done
for th in -1 -2; do
  evaluate_into $OUT/guard-th$th-s0.5 --policy $P --tracks val --guard --guard-threshold $th --guard-T 25 --guard-sigma-max 0.5
done
pack $BOOK $OUT
python studies/val/guard/choose_guard.py

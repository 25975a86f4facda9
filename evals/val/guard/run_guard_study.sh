#!/usr/bin/env bash
# The guard's settings, chosen on the 50 validation tracks: the shipped policy without a guard, and with
# guards at threshold -1.5 and fallback sigma_max 0.3 / 0.5 / 0.8, and at thresholds -1 and -2 with 0.5
# (fallback T 25 throughout). `choose_guard.py` then applies its rule (written after a first, identical run had been read):
# the highest mean validation reward, ties within 0.05 going to the lower mean T. Run from the
# repository root, with nothing else running (the ms/step columns are measured).
set -euo pipefail
OUT=evals/val/guard
P=alpmbd/policies/alp-tracks
alpmbd evaluate --policy $P --tracks val --quiet --out $OUT/no-guard
for s in 0.3 0.5 0.8; do
  alpmbd evaluate --policy $P --tracks val --guard --guard-threshold -1.5 --guard-T 25 --guard-sigma-max $s --quiet --out $OUT/guard-th-1.5-s$s
done
for th in -1 -2; do
  alpmbd evaluate --policy $P --tracks val --guard --guard-threshold $th --guard-T 25 --guard-sigma-max 0.5 --quiet --out $OUT/guard-th$th-s0.5
done
python evals/val/guard/choose_guard.py

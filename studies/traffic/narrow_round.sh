#!/usr/bin/env bash
# Round 4 of choosing an ALP-MBD recipe for traffic, on `val` only. Round 3 (guard_round.sh) left two questions:
# 1. The guard pays and the learned sigma_max does not: with the guard, fixed LP-MBD at sigma_max 0.1 is the best
#    controller of val at every T from 9 up, and every learned scheduler (sigma_max 0.14-0.4) trails it. Does a
#    scheduler that picks only T, with sigma_max held near 0.1, add to the guard? The first recipe trained with
#    --sigma-range 0.08,0.12 --sigma-init 0.1 (`narrow`), seeds 0-2, run with the guard.
# 2. Unguarded CEM at T 17 is the best fixed point of val's overtakes by far. Is the guarded front higher with
#    CEM? Guarded CEM at T 9, 17 and 25 join the guarded fixed front.
# Every run drives the 200 val scenarios once each, paired with the sweep's episodes. The guard is round 3's
# (the vehicle's settings, unchanged). Run from the repository root of a clean checkout; finished runs and
# evaluations are skipped. About 35 min on a 2-core CPU (three trainings of 240 iterations, six evaluations). Then
# the choice (choose_round4.py, val only), which also says whether the winner is worth fresh sealed sets.
set -euo pipefail
source studies/lib.sh
BOOK=results/evals/traffic-val/evaluations.jsonl
E=runs/studies/traffic-val
ON=(--task traffic --task-option scenarios=val --task-option count=200 --episodes 200 --guard)
C=(--task traffic --task-option count=256 --sigma-init 0.1 --sigma-range 0.08,0.12 --steps 122880 --quiet)
unpack $BOOK $E
for SEED in 0 1 2; do
  RUN=traffic-narrow-s$SEED
  if ! has_record $TRAFFIC_RUNS $RUN; then
    [ -f runs/$RUN/policy.json ] || alpmbd train "${C[@]}" --seed $SEED --out runs/$RUN
    python studies/pack_training.py --book $TRAFFIC_RUNS runs/$RUN
  fi
  evaluate_into $E/guard-$RUN --policy $TRAFFIC_RUNS#$RUN "${ON[@]}"
done
for T in 9 17 25; do
  evaluate_into $E/guard-cem-T$T --method cem --T $T "${ON[@]}"
done
pack $BOOK $E
python studies/traffic/guard_table.py $BOOK results/sweeps/traffic-val  # both fronts, every candidate of val
python studies/traffic/choose_round4.py $BOOK results/sweeps/traffic-val results/evals/traffic-val/choice-round4.json

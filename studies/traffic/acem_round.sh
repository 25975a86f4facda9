#!/usr/bin/env bash
# Round 5 of choosing a scheduler for traffic, on `val` only. Round 4 found guarded fixed CEM the best controller
# of val (T 9: -16.51, T 25: -12.46), above every learned LP-MBD scheduler. Does choosing T per step pay for CEM?
# Adaptive CEM (--scheduler acem: T and CEM's initial std, solved by CEM's elites) trained as round 4's T-only
# recipe, with CEM's std held in [0.25, 0.35] around fixed CEM's 0.3, seeds 0-2, run with the guard.
# Every run drives the 200 val scenarios once each, paired with the sweep's episodes. The guard is round 3's.
# Run from the repository root of a clean checkout; finished runs and evaluations are skipped. Then the choice
# (choose_round5.py, val only), which also says whether the winner is worth fresh sealed sets.
set -euo pipefail
source studies/lib.sh
BOOK=results/evals/traffic-val/evaluations.jsonl
E=runs/studies/traffic-val
ON=(--task traffic --task-option scenarios=val --task-option count=200 --episodes 200 --guard)
C=(--scheduler acem --task traffic --task-option count=256 --sigma-init 0.3 --sigma-range 0.25,0.35 --steps 122880
  --quiet)
unpack $BOOK $E
for SEED in 0 1 2; do
  RUN=traffic-acem-s$SEED
  if ! has_record $TRAFFIC_RUNS $RUN; then
    [ -f runs/$RUN/policy.json ] || alpmbd train "${C[@]}" --seed $SEED --out runs/$RUN
    python studies/pack_training.py --book $TRAFFIC_RUNS runs/$RUN
  fi
  evaluate_into $E/guard-$RUN --policy $TRAFFIC_RUNS#$RUN "${ON[@]}"
done
pack $BOOK $E
python studies/traffic/guard_table.py $BOOK results/sweeps/traffic-val  # both fronts, every candidate of val
python studies/traffic/choose_round5.py $BOOK results/sweeps/traffic-val results/evals/traffic-val/choice-round5.json

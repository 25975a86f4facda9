#!/usr/bin/env bash
# Round 1 of choosing an ALP-MBD recipe for traffic, on `val` only. Each variant changes one thing (or two) of
# the first recipe (train_alp.sh: 256 train scenarios, sigma_init 0.3, 240 iterations, seed 0), then drives the
# 200 val scenarios once each (the same scenarios and keys as every fixed point of the val sweep). The
# variants address what the first recipe did wrong (it drove sigma_max to 0.1-0.2 and collided):
#   lr1e-3          a lower learning rate;
#   floor0.2        sigma_max kept >= 0.2 (--sigma-range 0.2,3.0);
#   floor0.2-lr1e-3 both;
#   rs0.05          rewards x 0.05 before GAE, so collision penalties do not fill the shared gradient clip.
# Round 2, after round 1 on val (floor0.2 never collided; rs0.05 was the only variant whose T and sigma_max
# differed by kind, but it collided in cut-ins):
#   rs0.05-floor0.2 both.
# Run from the repository root of a clean checkout; finished runs and evaluations are skipped.
set -euo pipefail
source studies/lib.sh
COMMON=(--task traffic --task-option count=256 --sigma-init 0.3 --steps 122880 --quiet)
declare -A VARIANTS=(
  [lr1e-3]="--lr 1e-3"
  [floor0.2]="--sigma-range 0.2,3.0"
  [floor0.2-lr1e-3]="--sigma-range 0.2,3.0 --lr 1e-3"
  [rs0.05]="--reward-scale 0.05"
  [rs0.05-floor0.2]="--reward-scale 0.05 --sigma-range 0.2,3.0"
)
SEEDS=${SEEDS:-0}
NAMES=${NAMES:-"lr1e-3 floor0.2 floor0.2-lr1e-3 rs0.05 rs0.05-floor0.2"}
BOOK=results/evals/traffic-val/evaluations.jsonl
E=runs/studies/traffic-val
unpack $BOOK $E
for V in $NAMES; do
  for SEED in $SEEDS; do
    RUN=runs/traffic-$V-s$SEED
    if ! has_record results/training/traffic.jsonl traffic-$V-s$SEED; then
      [ -f $RUN/policy.json ] || alpmbd train "${COMMON[@]}" ${VARIANTS[$V]} --seed $SEED --out $RUN
      python studies/pack_training.py --book results/training/traffic.jsonl $RUN
    fi
    evaluate_into $E/traffic-$V-s$SEED --policy results/training/traffic.jsonl#traffic-$V-s$SEED --task traffic \
      --task-option scenarios=val --task-option count=200 --episodes 200
  done
done
pack $BOOK $E
REFS=$(for V in $NAMES; do for SEED in $SEEDS; do printf "$BOOK#traffic-$V-s$SEED,"; done; done)
REFS="$REFS$BOOK#traffic-alp-s0,$BOOK#traffic-alp-s1,$BOOK#traffic-alp-s2,"  # the first recipe (train_alp.sh)
alpmbd sweep --task traffic --task-option scenarios=val --task-option count=200 --episodes 200 --quiet \
  --out results/sweeps/traffic-val --policies "${REFS%,}"
python studies/traffic/candidates.py $BOOK results/sweeps/traffic-val  # the table in docs/traffic.md
python studies/traffic/choose.py results/sweeps/traffic-val results/evals/traffic-val/choice.json

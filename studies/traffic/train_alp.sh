#!/usr/bin/env bash
# ALP-MBD on traffic's train scenarios (a bank of 256), 3 seeds; their policies committed compactly
# (studies/pack_training.py); then each on the val scenarios of the val sweep (run_val_sweep.sh).
# sigma_init 0.3: the best LP-MBD sigma_max over all kinds at every T of the first val sweep (100 episodes
# that drew val scenarios with replacement; the same holds on the sweep of run_val_sweep.sh). Everything else is the
# training command's default (chosen on no traffic data). Run from the repository root of a clean checkout.
set -euo pipefail
for SEED in 0 1 2; do
  O=runs/traffic-alp-s$SEED
  [ -f $O/policy.json ] || alpmbd train --task traffic --task-option count=256 --sigma-init 0.3 --steps 122880 \
    --seed $SEED --quiet --out $O
done
python studies/pack_training.py --book results/training/traffic.jsonl runs/traffic-alp-s{0,1,2}
# each policy on the 200 val scenarios, once each (the episodes of results/sweeps/traffic-val); recipe.sh places
# them on the val sweep beside the later variants
source studies/lib.sh
BOOK=results/evals/traffic-val/evaluations.jsonl
E=runs/studies/traffic-val
unpack $BOOK $E
for SEED in 0 1 2; do
  evaluate_into $E/traffic-alp-s$SEED --policy results/training/traffic.jsonl#traffic-alp-s$SEED --task traffic \
    --task-option scenarios=val --task-option count=200 --episodes 200
done
pack $BOOK $E

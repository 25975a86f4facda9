#!/usr/bin/env bash
# ALP-MBD on traffic's train scenarios (a bank of 256), 3 seeds; their policies committed compactly
# (studies/pack_training.py); then every fixed schedule and the three policies on the same val episodes (the
# sweep of run_val_sweep.sh, resumed: its fixed points are read back, the policies evaluated).
# sigma_init 0.3: the best LP-MBD sigma_max over all kinds at every T of that val sweep. Everything else is the
# training command's default (chosen on no traffic data). Run from the repository root of a clean checkout.
set -euo pipefail
for SEED in 0 1 2; do
  O=runs/traffic-alp-s$SEED
  [ -f $O/policy.json ] || alpmbd train --task traffic --task-option count=256 --sigma-init 0.3 --steps 122880 \
    --seed $SEED --quiet --out $O
done
python studies/pack_training.py runs/traffic-alp-s0 runs/traffic-alp-s1 runs/traffic-alp-s2
P=results/training
alpmbd sweep --task traffic --task-option scenarios=val --task-option count=100 --episodes 100 --quiet \
  --out results/sweeps/traffic-val --policies $P/traffic-alp-s0,$P/traffic-alp-s1,$P/traffic-alp-s2
python studies/traffic/summarize.py results/sweeps/traffic-val

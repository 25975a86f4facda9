#!/usr/bin/env bash
# Table I's temperatures, chosen on seeds that are never reported (100-104), at the quick budget on `mujoco`:
# every softmax method (MPPI, VP-MBD, LP-MBD) at each lambda of the grid; CEM does not use a temperature.
# `choose_temperatures.py` then picks, per task, the lambda with the highest mean score over the three methods
# and the five seeds, and writes results/table1-temperatures/choice.json (the tasks' `temperature` fields
# hold it; tests/test_brax_tasks.py checks that they agree). Run from the repository root; rerun to resume.
set -euo pipefail
OUT=results/table1-temperatures
for lam in 0.1 0.3 1.0 3.0; do
  alpmbd table1 --scale quick --backend mujoco --seeds 100:105 --methods mppi,vp,lp --temperature "$lam" \
    --no-render --out "runs/table1-temperatures/lambda$lam" --records "$OUT/lambda$lam/records"
done
python studies/table1/choose_temperatures.py "$OUT"

#!/usr/bin/env bash
# Table I's temperatures, chosen on seeds that are never reported (100-104), at the quick budget on `mujoco`:
# every softmax method (MPPI, VP-MBD, LP-MBD) at each lambda of the grid; CEM does not use a temperature.
# The study's cells live in one book, results/table1-temperatures/cells.jsonl: it is unpacked into runs/ (so
# the finished cells are not run again), the runs go on, the book is packed again, and the rule
# (`choose_temperatures.py choose`) prints its table and the choice. The tasks' `temperature` fields hold the
# choice; tests/test_table1.py applies the rule to the book again and checks that they agree. Run from the
# repository root; rerun to resume.
set -euo pipefail
BOOK=results/table1-temperatures/cells.jsonl
RUNS=runs/table1-temperatures
[ ! -f "$BOOK" ] || python studies/table1/choose_temperatures.py unpack "$BOOK" "$RUNS"
for lam in 0.1 0.3 1.0 3.0; do
  alpmbd table1 --scale quick --backend mujoco --seeds 100:105 --methods mppi,vp,lp --temperature "$lam" \
    --no-render --out "$RUNS/lambda$lam" --records "$RUNS/lambda$lam/records"
done
python studies/table1/choose_temperatures.py pack "$RUNS" "$BOOK"
python studies/table1/choose_temperatures.py choose "$BOOK"

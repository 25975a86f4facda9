#!/usr/bin/env bash
# The look-ahead oracle over guarded CEM's T on test3, the yardstick the issue's last target needs for round 5's
# ACEM recipe (the look-ahead oracle of sealed3.sh is LP-MBD's, without the guard: no yardstick for a guarded CEM
# scheduler). Written after test3 was opened, so it makes no choice: its grid and rule are those of sealed3.sh's
# oracle (T in 3, 5, 9, 13, 17, 25; one probe; segments of 20 steps judged on 40; tolerance 0), its solver is
# the one of guarded fixed CEM on test3 (CEM's sampler, initial std 0.3, the guard's defaults, as `--guard`).
# Run from the repository root of a clean checkout with nothing else running (about 15 min; resumes batch by
# batch): bash studies/traffic/cem_oracle.sh; then python studies/traffic/oracle_saving.py (the saving table).
set -euo pipefail
source studies/lib.sh
BOOK=results/evals/traffic-test3/evaluations.jsonl
E=runs/studies/traffic-test3
unpack $BOOK $E
evaluate_into $E/guard-oracle-cem --oracle --oracle-outcome lookahead --oracle-method cem --oracle-probes 1 \
  --oracle-segment 20 --oracle-window 40 --oracle-tolerance 0.0 --guard \
  --task traffic --task-option scenarios=test3 --task-option count=200 --episodes 200
pack $BOOK $E

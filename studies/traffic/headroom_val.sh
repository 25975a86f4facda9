#!/usr/bin/env bash
# Is there compute to save on traffic at all? The look-ahead oracle over guarded CEM's T on val, with the grid's
# own defaults (two probes per point, tolerance 0.02: a choice is the cheapest T within 2% of the best of the
# probes' means), less noisy (at about 2.7x the time) than the one-probe, tolerance-0 oracle of cem_oracle.sh
# on test3. A diagnostic on val; it chooses nothing. Run from the repository root with nothing else running
# (about 22 min; resumes batch by batch): bash studies/traffic/headroom_val.sh; then
#   python studies/traffic/oracle_saving.py results/evals/traffic-val/evaluations.jsonl guard-oracle-cem-p2 \
#     guard-traffic-acem-s0,guard-traffic-acem-s1,guard-traffic-acem-s2
set -euo pipefail
source studies/lib.sh
BOOK=results/evals/traffic-val/evaluations.jsonl
E=runs/studies/traffic-val-headroom
unpack $BOOK $E
evaluate_into $E/guard-oracle-cem-p2 --oracle --oracle-outcome lookahead --oracle-method cem --oracle-probes 2 \
  --oracle-segment 20 --oracle-window 40 --oracle-tolerance 0.02 --guard \
  --task traffic --task-option scenarios=val --task-option count=200 --episodes 200
pack $BOOK $E

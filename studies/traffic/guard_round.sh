#!/usr/bin/env bash
# Round 3 of choosing an ALP-MBD recipe for traffic, on `val` only: the guard (`alpmbd evaluate --guard`, the
# vehicle's settings: threshold -1.5, fallback LP-MBD at T = 25 and sigma_max 0.8, all chosen on the vehicle's
# val and not changed here). When a plan's planning reward is below the threshold (a predicted collision step
# costs w_col / H = 2), the step solves again with the fallback and applies the better plan; the fallback's
# levels count in the step's T. Applied to every policy of rounds 1-2 (no new training), and, as the
# comparators that say what the guard buys without a learned scheduler, to fixed LP-MBD schedules at the
# sigma_max values the policies use (0.1, 0.2) and the best one of val (0.3). Every run drives the 200 val
# scenarios once each, on the episodes of the fixed points of results/sweeps/traffic-val. Then one new recipe:
# the first recipe trained with the guard in the loop (`alpmbd train --guard`, its fallback levels in the compute
# penalty), seeds 0-2, run with the same guard. Then the choice (choose_guard.py, val only).
# Run from the repository root of a clean checkout; finished runs and evaluations are skipped.
set -euo pipefail
source studies/lib.sh
BOOK=results/evals/traffic-val/evaluations.jsonl
E=runs/studies/traffic-val
ON=(--task traffic --task-option scenarios=val --task-option count=200 --episodes 200 --guard)
POLICIES=${POLICIES:-"traffic-alp-s0 traffic-alp-s1 traffic-alp-s2 traffic-rs0.05-s0 traffic-lr1e-3-s0 traffic-floor0.2-s0"}
FIXED=${FIXED:-"0.1:5 0.1:9 0.1:17 0.1:25 0.2:9 0.2:17 0.2:25 0.3:17 0.3:25"}
unpack $BOOK $E
for P in $POLICIES; do
  evaluate_into $E/guard-$P --policy results/training/traffic.jsonl#$P "${ON[@]}"
done
for F in $FIXED; do
  S=${F%%:*}; T=${F##*:}
  evaluate_into $E/guard-lp-sigma$S-T$T --method lp --sigma-max $S --T $T "${ON[@]}"
done
C=(--task traffic --task-option count=256 --sigma-init 0.3 --steps 122880 --guard --quiet)
for SEED in 0 1 2; do  # the guard-trained recipe
  RUN=traffic-guard-s$SEED
  if ! has_record $TRAFFIC_RUNS $RUN; then
    [ -f runs/$RUN/policy.json ] || alpmbd train "${C[@]}" --seed $SEED --out runs/$RUN
    python studies/pack_training.py --book $TRAFFIC_RUNS runs/$RUN
  fi
  evaluate_into $E/guard-$RUN --policy $TRAFFIC_RUNS#$RUN "${ON[@]}"
done
pack $BOOK $E
python studies/traffic/guard_table.py $BOOK results/sweeps/traffic-val  # the table in docs/traffic.md
python studies/traffic/choose_guard.py $BOOK results/sweeps/traffic-val results/evals/traffic-val/choice-guard.json

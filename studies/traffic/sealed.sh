#!/usr/bin/env bash
# The one evaluation of traffic's sealed sets (test and ood: 200 scenarios each, each driven once), for the
# recipe chosen on val (studies/traffic/recipe.sh; the choice is recorded in docs/traffic.md). Every fixed
# schedule of the sweep grid, the chosen recipe's training seeds, its runs at other compute weights w_T, and
# on test the closed-loop look-ahead oracle, all on the same scenarios and keys. Then the candidates by kind,
# the Table II-style summary on scenario (b), ALP's curve over w_T, T and sigma_max against time to collision,
# and a GIF of the first overtake scenario. Run from the repository root of a clean checkout, with nothing
# else running; every command resumes where it stopped.
set -euo pipefail
source studies/lib.sh
RECIPE=${RECIPE:?set RECIPE to the chosen variant of recipe.sh, e.g. floor0.2}
SEEDS=(0 1 2)
WT_RUNS=${WT_RUNS:-}            # e.g. "0.1:traffic-RECIPE-wT0.1-s0 0.3:traffic-RECIPE-wT0.3-s0"
ORACLE_SIGMAS=${ORACLE_SIGMAS:?set ORACLE_SIGMAS to the oracle sigma_max values chosen on val, e.g. 0.1,0.3}
COUNT=200
POLICIES=()
for S in "${SEEDS[@]}"; do POLICIES+=(traffic-$RECIPE-s$S); done
for W in $WT_RUNS; do POLICIES+=(${W#*:}); done
for SET in test ood; do
  BOOK=results/evals/traffic-$SET/evaluations.jsonl
  E=runs/studies/traffic-$SET
  ON=(--task traffic --task-option scenarios=$SET --task-option count=$COUNT --episodes $COUNT)
  unpack $BOOK $E
  for P in "${POLICIES[@]}"; do evaluate_into $E/$P --policy results/training/$P "${ON[@]}"; done
  REFS=$(printf "$BOOK#%s," "${POLICIES[@]}")
  if [ $SET = test ]; then
    evaluate_into $E/oracle --oracle --oracle-outcome lookahead --oracle-probes 1 --oracle-segment 20 \
      --oracle-window 40 --oracle-tolerance 0.0 --oracle-sigmas $ORACLE_SIGMAS "${ON[@]}"
    REFS="$REFS$BOOK#oracle,"
  fi
  pack $BOOK $E
  alpmbd sweep "${ON[@]}" --quiet --out results/sweeps/traffic-$SET --policies "${REFS%,}"
  python studies/traffic/candidates.py $BOOK results/sweeps/traffic-$SET > results/sweeps/traffic-$SET/candidates.md
done
MAIN=$(IFS=,; echo "${POLICIES[*]:0:3}")
mkdir -p results/traffic
python studies/traffic/overtake_table.py results/evals/traffic-test/evaluations.jsonl results/sweeps/traffic-test \
  --alp $MAIN --fixed lp-sigma0.3-T17,vp-T17,cem-T17,mppi-T17 > results/traffic/overtake-table.md
python studies/traffic/wt_curve.py results/sweeps/traffic-test results/evals/traffic-test/evaluations.jsonl \
  --runs 0.02:$MAIN $WT_RUNS --out results/traffic/wt-curve.png > results/traffic/wt-curve.md
MAIN_DIRS=("${POLICIES[@]:0:3}")
python studies/traffic/compute_vs_ttc.py "${MAIN_DIRS[@]/#/results/training/}" --set test --count $COUNT \
  --out results/traffic/compute-vs-ttc
python studies/traffic/overtake_gif.py results/training/traffic-$RECIPE-s0 --set test --count $COUNT --index 1 \
  --out results/traffic/overtake-test-1.gif

#!/usr/bin/env bash
# The one evaluation of traffic's sealed sets (test and ood: 200 scenarios each, each driven once), for the
# recipe chosen on val (studies/traffic/recipe.sh, then choose.py's rule: results/evals/traffic-val/choice.json).
# Every fixed schedule of the sweep grid, the chosen recipe's training seeds, its runs at other compute weights w_T, and
# on test the closed-loop look-ahead oracle, all on the same scenarios and keys. Then the candidates by kind,
# the Table II-style summary on scenario (b), ALP's curve over w_T, T and sigma_max against time to collision,
# and a GIF of the first overtake scenario. Run from the repository root of a clean checkout, with nothing
# else running; every command resumes where it stopped.
set -euo pipefail
source studies/lib.sh
CHOICE=results/evals/traffic-val/choice.json  # made on val by studies/traffic/choose.py
RECIPE=$(python -c "import json; print(json.load(open('$CHOICE'))['recipe']['variant'])")
ORACLE_SIGMAS=$(python -c "import json; print(','.join(map(str, json.load(open('$CHOICE'))['oracle_sigmas']['values'])))")
COUNT=200
MAIN=(traffic-$RECIPE-s0 traffic-$RECIPE-s1 traffic-$RECIPE-s2)  # the recipe's three training seeds (w_T 0.02)
WT=(traffic-$RECIPE-wT0.1-s0 traffic-$RECIPE-wT0.3-s0)           # the recipe at two more compute weights
C=(--task traffic --task-option count=256 --sigma-init 0.3 --sigma-range 0.2,3.0 --steps 122880 --quiet)
for RUN in "${MAIN[@]}" "${WT[@]}"; do  # train what is not committed yet (recipe.sh trained seed 0)
  has_record results/training/traffic.jsonl $RUN && continue
  SEED=${RUN##*-s}; W=$(echo $RUN | sed -n 's/.*-wT\([0-9.]*\)-s.*/\1/p')
  [ -f runs/$RUN/policy.json ] || alpmbd train "${C[@]}" --seed $SEED ${W:+--w-T $W} --out runs/$RUN
  python studies/pack_training.py --book results/training/traffic.jsonl runs/$RUN
done
for SET in test ood; do
  BOOK=results/evals/traffic-$SET/evaluations.jsonl
  E=runs/studies/traffic-$SET
  ON=(--task traffic --task-option scenarios=$SET --task-option count=$COUNT --episodes $COUNT)
  unpack $BOOK $E
  POLICIES=("${MAIN[@]}")
  [ $SET = test ] && POLICIES+=("${WT[@]}")  # the w_T curve is drawn on test only
  for P in "${POLICIES[@]}"; do evaluate_into $E/$P --policy results/training/traffic.jsonl#$P "${ON[@]}"; done
  REFS=$(printf "$BOOK#%s," "${POLICIES[@]}")
  if [ $SET = test ]; then
    evaluate_into $E/oracle --oracle --oracle-outcome lookahead --oracle-probes 1 --oracle-segment 20 \
      --oracle-window 40 --oracle-tolerance 0.0 --oracle-sigmas $ORACLE_SIGMAS "${ON[@]}"
    REFS="$REFS$BOOK#oracle,"
  fi
  pack $BOOK $E
  alpmbd sweep "${ON[@]}" --quiet --out results/sweeps/traffic-$SET --policies "${REFS%,}"
done
JOINED=$(IFS=,; echo "${MAIN[*]}")
mkdir -p results/traffic
{
  echo "# Traffic: the sealed evaluation (made by studies/traffic/sealed.sh)"
  echo
  for SET in test ood; do
    python studies/traffic/candidates.py results/evals/traffic-$SET/evaluations.jsonl results/sweeps/traffic-$SET
    echo
  done
  python studies/traffic/overtake_table.py results/evals/traffic-test/evaluations.jsonl results/sweeps/traffic-test \
    --alp $JOINED --fixed lp-sigma0.3-T17,vp-T17,cem-T17,mppi-T17
  echo
  python studies/traffic/wt_curve.py results/sweeps/traffic-test results/evals/traffic-test/evaluations.jsonl \
    --runs 0.02:$JOINED 0.1:${WT[0]} 0.3:${WT[1]} --out results/traffic/wt-curve.png
} > results/traffic/sealed.md
python studies/traffic/compute_vs_ttc.py "${MAIN[@]/#/results/training/traffic.jsonl#}" --set test \
  --count $COUNT --out results/traffic/compute-vs-ttc
python studies/traffic/overtake_gif.py results/training/traffic.jsonl#traffic-$RECIPE-s0 --set test \
  --count $COUNT --index 1 --out results/traffic/overtake-test-1.gif

#!/usr/bin/env bash
# The one evaluation of traffic's third sealed sets (test3: seeds 70,000+, ood3: 80,000+ with the shifted ranges;
# 200 scenarios each, each driven once) for round 5's choice on val (studies/traffic/acem_round.sh, then
# choose_round5.py's rule: results/evals/traffic-val/choice-round5.json). test/ood and test2/ood2 were opened for
# earlier choices and are not used again. Everything below was written before test3 or ood3 was opened.
# On both sets: the chosen recipe's three training seeds with the guard; guarded CEM at T 5, 9, 13 (the two not
# on val's front: ACEM's mean T on val, 10.95-13.05, lies between its points) and every guarded fixed run of val's
# book (choice-round5.json's guarded_fixed). On test3 also the recipe at two more compute weights w_T (seed 0,
# with the guard) and the closed-loop look-ahead oracle of sealed2.sh. Then the fixed sweeps (each candidate
# placed on it) and the tables. Run from the repository root of a clean checkout with nothing else running:
#   bash studies/traffic/sealed3.sh [evals|oracle|sweeps|tables|all]   (default all, in that order)
# Every part resumes where it stopped (an evaluation batch by batch, a sweep point by point). About 35 min for
# evals (two trainings, 42 evaluations), 15 for the oracle, 35-60 per sweep, a few minutes for the tables.
set -euo pipefail
source studies/lib.sh
PART=${1:-all}
CHOICE=results/evals/traffic-val/choice-round5.json  # made on val by studies/traffic/choose_round5.py
read -r -a MAIN <<< "$(python -c "
import json; c = json.load(open('$CHOICE')); r = next(r for r in c['recipes'] if r['recipe'] == c['recipe'])
print(' '.join(n.removeprefix('guard-') for n in r['runs']))")"
read -r -a GUARDED <<< "$(python -c "import json; print(' '.join(json.load(open('$CHOICE'))['guarded_fixed']))")"
GUARDED=(guard-cem-T5 guard-cem-T13 "${GUARDED[@]}")  # CEM's first: val's best guarded fixed method
[ "$(python -c "import json; print(json.load(open('$CHOICE'))['recipe'])")" = acem+guard ] || {
  echo "sealed3.sh evaluates round 5's ACEM recipe; $CHOICE chose another." >&2; exit 2; }
TRAIN=(--scheduler acem --task traffic --task-option count=256 --sigma-init 0.3 --sigma-range 0.25,0.35
  --steps 122880 --quiet)
STEM=${MAIN[0]%-s0}
WT=($STEM-wT0.1-s0 $STEM-wT0.3-s0)  # the recipe at two more compute weights (seed 0)
COUNT=200
ORACLE_SIGMAS=$(python -c "import json; print(','.join(map(str, json.load(open('results/evals/traffic-val/choice.json'))['oracle_sigmas']['values'])))")
book() { echo results/evals/traffic-$1/evaluations.jsonl; }
on() { echo --task traffic --task-option scenarios=$1 --task-option count=$COUNT --episodes $COUNT; }
policies() { echo "${MAIN[@]}"; [ $1 = test3 ] && echo "${WT[@]}"; true; }  # the w_T curve is drawn on test3 only

evals() {
  for RUN in "${WT[@]}"; do
    has_record $TRAFFIC_RUNS $RUN && continue
    W=$(echo $RUN | sed -n 's/.*-wT\([0-9.]*\)-s.*/\1/p')
    [ -f runs/$RUN/policy.json ] || alpmbd train "${TRAIN[@]}" --seed 0 --w-T $W --out runs/$RUN
    python studies/pack_training.py --book $TRAFFIC_RUNS runs/$RUN
  done
  for SET in test3 ood3; do
    local BOOK E P G T S
    BOOK=$(book $SET); E=runs/studies/traffic-$SET
    unpack $BOOK $E
    for P in $(policies $SET); do
      evaluate_into $E/guard-$P --policy "$(training_ref $P)" $(on $SET) --guard
    done
    for G in "${GUARDED[@]}"; do  # guard-lp-sigma<S>-T<T> or guard-cem-T<T>
      T=${G##*-T}
      if [[ $G == guard-cem-* ]]; then
        evaluate_into $E/$G --method cem --T $T $(on $SET) --guard
      else
        S=$(echo $G | sed -n 's/guard-lp-sigma\([0-9.]*\)-T.*/\1/p')
        evaluate_into $E/$G --method lp --sigma-max $S --T $T $(on $SET) --guard
      fi
    done
    pack $BOOK $E
  done
}

oracle() {  # the look-ahead oracle on test3 (resumes at its first unfinished batch)
  local BOOK=$(book test3) E=runs/studies/traffic-test3
  unpack $BOOK $E
  evaluate_into $E/oracle --oracle --oracle-outcome lookahead --oracle-probes 1 --oracle-segment 20 \
    --oracle-window 40 --oracle-tolerance 0.0 --oracle-sigmas "$ORACLE_SIGMAS" $(on test3)
  pack $BOOK $E
}

sweeps() {  # every fixed schedule, the candidates placed on the front
  local SET REFS P
  for SET in test3 ood3; do
    REFS=$(for P in $(policies $SET); do printf "%s#guard-%s," "$(book $SET)" $P; done)
    [ $SET = test3 ] && REFS="$REFS$(book $SET)#oracle,"
    alpmbd sweep $(on $SET) --quiet --out results/sweeps/traffic-$SET --policies "${REFS%,}"
  done
}

tables() {
  local SET JOINED
  mkdir -p results/traffic
  JOINED=$(IFS=,; echo "${MAIN[*]/#/guard-}")  # the recipe's seeds, run with the guard
  {
    echo "# Traffic: the sealed evaluation of round 5 (made by studies/traffic/sealed3.sh)"
    echo
    for SET in test3 ood3; do
      python studies/traffic/candidates.py $(book $SET) results/sweeps/traffic-$SET
      echo
      python studies/traffic/guard_table.py $(book $SET) results/sweeps/traffic-$SET
      echo
    done
    python studies/traffic/overtake_table.py "$(book test3)" results/sweeps/traffic-test3 --alp "$JOINED" \
      --fixed cem-T17,guard-cem-T9,guard-cem-T13,guard-cem-T17,guard-cem-T25
    echo
    python studies/traffic/wt_curve.py results/sweeps/traffic-test3 "$(book test3)" --guarded \
      --runs 0.02:"$JOINED" 0.1:guard-${WT[0]} 0.3:guard-${WT[1]} --out results/traffic/wt-curve-test3.png
  } > results/traffic/sealed3.md
  # where the recipe's seeds (with the guard) spend compute on test3: T and CEM's std against time to collision
  python studies/traffic/compute_vs_ttc.py "${MAIN[@]/#/$TRAFFIC_RUNS#}" --set test3 --count $COUNT --guard \
    --out results/traffic/compute-vs-ttc-test3
}

case $PART in
  evals) evals ;;
  oracle) oracle ;;
  sweeps) sweeps ;;
  tables) tables ;;
  all) evals; oracle; sweeps; tables ;;
  *) echo "sealed3.sh: unknown part '$PART'; allowed: evals, oracle, sweeps, tables, all." >&2; exit 2 ;;
esac

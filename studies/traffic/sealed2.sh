#!/usr/bin/env bash
# The one evaluation of traffic's fresh sealed sets (test2: seeds 50,000+, ood2: 60,000+ with the shifted ranges;
# 200 scenarios each, each driven once) for round 3's recipe chosen on val (studies/traffic/guard_round.sh, then
# choose_guard.py's rule: results/evals/traffic-val/choice-guard.json). test and ood were opened for the first
# recipe and are not used again. On both sets: every fixed schedule of the sweep grid, the chosen recipe's three
# training seeds with the guard, and every guarded fixed LP-MBD point of round 3; on test2 also the recipe at two
# more compute weights w_T (with the guard) and the closed-loop look-ahead oracle of sealed.sh (same settings).
# Then the fixed sweeps (each candidate placed on it) and the tables of candidates.py and guard_table.py. Run from
# the repository root of a clean checkout, with nothing else running; every command resumes where it stopped (the
# oracle batch by batch, a sweep point by point, its points book committed as it grows). In order: the
# evaluations (about 25 min on a 2-core CPU), the oracle (about 15 min), the two sweeps (35-60 min each), then
# the tables (results/traffic/sealed2.md), the w_T curve and where the policies spend compute (a few minutes).
set -euo pipefail
source studies/lib.sh
CHOICE=results/evals/traffic-val/choice-guard.json  # made on val by studies/traffic/choose_guard.py
read -r -a MAIN <<< "$(python -c "
import json; c = json.load(open('$CHOICE')); r = next(r for r in c['recipes'] if r['recipe'] == c['recipe'])
print(' '.join(n.removeprefix('guard-') for n in r['runs']))")"
read -r -a GUARDED <<< "$(python -c "import json; print(' '.join(json.load(open('$CHOICE'))['guarded_fixed']))")"
TRAIN=(--task traffic --task-option count=256 --sigma-init 0.3 --steps 122880 --quiet)
[ "$(python -c "import json; print(json.load(open('$CHOICE'))['recipe'])")" = guard-trained ] && TRAIN+=(--guard)
STEM=${MAIN[0]%-s0}
WT=($STEM-wT0.1-s0 $STEM-wT0.3-s0)  # the recipe at two more compute weights (seed 0)
for RUN in "${WT[@]}"; do
  has_record $TRAFFIC_RUNS $RUN && continue
  W=$(echo $RUN | sed -n 's/.*-wT\([0-9.]*\)-s.*/\1/p')
  [ -f runs/$RUN/policy.json ] || alpmbd train "${TRAIN[@]}" --seed 0 --w-T $W --out runs/$RUN
  python studies/pack_training.py --book $TRAFFIC_RUNS runs/$RUN
done
COUNT=200
ORACLE_SIGMAS=$(python -c "import json; print(','.join(map(str, json.load(open('results/evals/traffic-val/choice.json'))['oracle_sigmas']['values'])))")
book() { echo results/evals/traffic-$1/evaluations.jsonl; }
on() { echo --task traffic --task-option scenarios=$1 --task-option count=$COUNT --episodes $COUNT; }
policies() { echo "${MAIN[@]}"; [ $1 = test2 ] && echo "${WT[@]}"; true; }  # the w_T curve is drawn on test2 only
for SET in test2 ood2; do  # the candidates and the guarded fixed points
  BOOK=$(book $SET); E=runs/studies/traffic-$SET
  unpack $BOOK $E
  for P in $(policies $SET); do
    evaluate_into $E/guard-$P --policy "$(training_ref $P)" $(on $SET) --guard
  done
  for G in "${GUARDED[@]}"; do  # guard-lp-sigma<S>-T<T>
    S=$(echo $G | sed -n 's/guard-lp-sigma\([0-9.]*\)-T.*/\1/p'); T=${G##*-T}
    evaluate_into $E/$G --method lp --sigma-max $S --T $T $(on $SET) --guard
  done
  pack $BOOK $E
done
# the look-ahead oracle on test2 (resumes at its first unfinished batch)
BOOK=$(book test2); E=runs/studies/traffic-test2
evaluate_into $E/oracle --oracle --oracle-outcome lookahead --oracle-probes 1 --oracle-segment 20 \
  --oracle-window 40 --oracle-tolerance 0.0 --oracle-sigmas "$ORACLE_SIGMAS" $(on test2)
pack $BOOK $E
for SET in test2 ood2; do  # every fixed schedule, the candidates placed on the front
  REFS=$(for P in $(policies $SET); do printf "%s#guard-%s," "$(book $SET)" $P; done)
  [ $SET = test2 ] && REFS="$REFS$(book $SET)#oracle,"
  alpmbd sweep $(on $SET) --quiet --out results/sweeps/traffic-$SET --policies "${REFS%,}"
done
mkdir -p results/traffic
{
  echo "# Traffic: the sealed evaluation of round 3 (made by studies/traffic/sealed2.sh)"
  echo
  for SET in test2 ood2; do
    python studies/traffic/candidates.py results/evals/traffic-$SET/evaluations.jsonl results/sweeps/traffic-$SET
    echo
    python studies/traffic/guard_table.py results/evals/traffic-$SET/evaluations.jsonl results/sweeps/traffic-$SET
    echo
  done
  JOINED=$(IFS=,; echo "${MAIN[*]/#/guard-}")  # the recipe's seeds, run with the guard
  python studies/traffic/overtake_table.py "$(book test2)" results/sweeps/traffic-test2 --alp "$JOINED" \
    --fixed lp-sigma0.1-T17,lp-sigma0.3-T17,cem-T17,guard-lp-sigma0.1-T17,guard-lp-sigma0.1-T25
  echo
  python studies/traffic/wt_curve.py results/sweeps/traffic-test2 "$(book test2)" \
    --runs 0.02:"$JOINED" 0.1:guard-${WT[0]} 0.3:guard-${WT[1]} --out runs/studies/wt-curve-test2-unguarded.png
  echo
  python studies/traffic/wt_curve.py results/sweeps/traffic-test2 "$(book test2)" --guarded \
    --runs 0.02:"$JOINED" 0.1:guard-${WT[0]} 0.3:guard-${WT[1]} --out results/traffic/wt-curve-test2.png
} > results/traffic/sealed2.md
# where the recipe's seeds (with the guard) spend compute on test2: T and sigma_max against time to collision
python studies/traffic/compute_vs_ttc.py "${MAIN[@]/#/results/training/traffic.jsonl#}" --set test2 \
  --count $COUNT --guard --out results/traffic/compute-vs-ttc-test2

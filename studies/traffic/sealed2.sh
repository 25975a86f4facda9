#!/usr/bin/env bash
# The one evaluation of traffic's fresh sealed sets (test2: seeds 50,000+, ood2: 60,000+ with the shifted ranges;
# 200 scenarios each, each driven once) for round 3's recipe chosen on val (studies/traffic/guard_round.sh, then
# choose_guard.py's rule: results/evals/traffic-val/choice-guard.json). test and ood were opened for the first
# recipe and are not used again. On both sets: every fixed schedule of the sweep grid, the chosen recipe's three
# training seeds with the guard, and every guarded fixed LP-MBD point of round 3; on test2 also the recipe at two
# more compute weights w_T (with the guard) and the closed-loop look-ahead oracle of sealed.sh (same settings).
# Then the tables of candidates.py and guard_table.py. Run from the repository root of a clean checkout, with
# nothing else running; every command resumes where it stopped. About 2 h on a 2-core CPU.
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
  has_record results/training/traffic.jsonl $RUN && continue
  W=$(echo $RUN | sed -n 's/.*-wT\([0-9.]*\)-s.*/\1/p')
  [ -f runs/$RUN/policy.json ] || alpmbd train "${TRAIN[@]}" --seed 0 --w-T $W --out runs/$RUN
  python studies/pack_training.py --book results/training/traffic.jsonl runs/$RUN
done
COUNT=200
for SET in test2 ood2; do
  BOOK=results/evals/traffic-$SET/evaluations.jsonl
  E=runs/studies/traffic-$SET
  ON=(--task traffic --task-option scenarios=$SET --task-option count=$COUNT --episodes $COUNT)
  unpack $BOOK $E
  POLICIES=("${MAIN[@]}")
  [ $SET = test2 ] && POLICIES+=("${WT[@]}")  # the w_T curve is drawn on test2 only
  for P in "${POLICIES[@]}"; do evaluate_into $E/guard-$P --policy results/training/traffic.jsonl#$P "${ON[@]}" --guard; done
  for G in "${GUARDED[@]}"; do  # guard-lp-sigma<S>-T<T>
    S=$(echo $G | sed -n 's/guard-lp-sigma\([0-9.]*\)-T.*/\1/p'); T=${G##*-T}
    evaluate_into $E/$G --method lp --sigma-max $S --T $T "${ON[@]}" --guard
  done
  REFS=$(printf "$BOOK#guard-%s," "${POLICIES[@]}")
  if [ $SET = test2 ]; then
    evaluate_into $E/oracle --oracle --oracle-outcome lookahead --oracle-probes 1 --oracle-segment 20 \
      --oracle-window 40 --oracle-tolerance 0.0 \
      --oracle-sigmas "$(python -c "import json; print(','.join(map(str, json.load(open('results/evals/traffic-val/choice.json'))['oracle_sigmas']['values'])))")" \
      "${ON[@]}"
    REFS="$REFS$BOOK#oracle,"
  fi
  pack $BOOK $E
  alpmbd sweep "${ON[@]}" --quiet --out results/sweeps/traffic-$SET --policies "${REFS%,}"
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
} > results/traffic/sealed2.md

#!/usr/bin/env bash
# The one evaluation of the sealed sets (test: 100 tracks, ood: 40), for the final candidate only.
# The candidate is the shipped `alp-tracks` policy with the guard chosen on val
# (results/evals/val/guard/choice.json, made by studies/val/guard/run_guard_study.sh, which must run first).
# Comparators on the same episodes: every fixed schedule of the sweep grid, the policy without its
# guard, the oracle, and best-of-K fixed points. Run from the repository root of a clean checkout,
# with nothing else running; every command writes into its own folder and resumes where it stopped.
set -euo pipefail
source studies/lib.sh
P=alpmbd/policies/alp-tracks
read -r TH GT GS < <(python -c "import json; g = json.load(open('results/evals/val/guard/choice.json'))['chosen']['guard']; print(g['threshold'], g['T'], g['sigma_max'])")
for SET in test ood; do
  BOOK=results/evals/$SET/evaluations.jsonl
  E=runs/studies/$SET
  unpack $BOOK $E
  evaluate_into $E/alp-tracks-guard --policy $P --tracks $SET --guard --guard-threshold "$TH" --guard-T "$GT" --guard-sigma-max "$GS"
  evaluate_into $E/alp-tracks --policy $P --tracks $SET
  evaluate_into $E/oracle --oracle --tracks $SET
  evaluate_into $E/lp0.3-T5-best3 --method lp --sigma-max 0.3 --T 5 --best-of 3 --tracks $SET
  evaluate_into $E/lp0.3-T9-best2 --method lp --sigma-max 0.3 --T 9 --best-of 2 --tracks $SET
  pack $BOOK $E
  alpmbd sweep --tracks $SET --quiet --out results/sweeps/$SET \
    --policies $BOOK#alp-tracks-guard,$BOOK#alp-tracks,$BOOK#oracle,$BOOK#lp0.3-T5-best3,$BOOK#lp0.3-T9-best2
done
# Where the compute goes, on the first two test tracks (in seed order) with at least two obstacles:
# the path coloured by T and by sigma_max, and the oracle's choice at the same states.
G=runs/studies/generalize
unpack results/generalize/runs.jsonl $G
for T in gen-30000 gen-30006; do
  [ -f $G/test-$T/generalization.json ] || alpmbd generalize --track $T --seeds 1 --oracle --quiet --out $G/test-$T
  mkdir -p results/generalize/test-$T && cp $G/test-$T/*.png results/generalize/test-$T/
done
alpmbd book pack results/generalize/runs.jsonl $G/test-gen-30000 $G/test-gen-30006

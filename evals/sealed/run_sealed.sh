#!/usr/bin/env bash
# The one evaluation of the sealed sets (test: 100 tracks, ood: 40), for the final candidate only.
# The candidate is the shipped `alp-tracks` policy with the guard chosen on val
# (evals/val/guard/choice.json, made by evals/val/guard/run_guard_study.sh, which must run first).
# Comparators on the same episodes: every fixed schedule of the sweep grid, the policy without its
# guard, the oracle, and best-of-K fixed points. Run from the repository root of a clean checkout,
# with nothing else running; every command writes into its own folder and resumes where it stopped.
set -euo pipefail
P=alpmbd/policies/alp-tracks
read -r TH GT GS < <(python -c "import json; g = json.load(open('evals/val/guard/choice.json'))['chosen']['guard']; print(g['threshold'], g['T'], g['sigma_max'])")
for SET in test ood; do
  E=evals/$SET
  [ -f $E/alp-tracks-guard/summary.json ] || alpmbd evaluate --policy $P --tracks $SET --guard --guard-threshold "$TH" --guard-T "$GT" --guard-sigma-max "$GS" --quiet --out $E/alp-tracks-guard
  [ -f $E/alp-tracks/summary.json ] || alpmbd evaluate --policy $P --tracks $SET --quiet --out $E/alp-tracks
  [ -f $E/oracle/summary.json ] || alpmbd evaluate --oracle --tracks $SET --quiet --out $E/oracle
  [ -f $E/lp0.3-T5-best3/summary.json ] || alpmbd evaluate --method lp --sigma-max 0.3 --T 5 --best-of 3 --tracks $SET --quiet --out $E/lp0.3-T5-best3
  [ -f $E/lp0.3-T9-best2/summary.json ] || alpmbd evaluate --method lp --sigma-max 0.3 --T 9 --best-of 2 --tracks $SET --quiet --out $E/lp0.3-T9-best2
  alpmbd sweep --tracks $SET --quiet --out sweeps/$SET \
    --policies $E/alp-tracks-guard,$E/alp-tracks,$E/oracle,$E/lp0.3-T5-best3,$E/lp0.3-T9-best2
done
# Where the compute goes, on the first two test tracks (in seed order) with at least two obstacles:
# the path coloured by T and by sigma_max, and the oracle's choice at the same states.
for T in gen-30000 gen-30006; do
  [ -f results/generalize-test-$T/generalization.json ] || alpmbd generalize --track $T --seeds 1 --oracle --quiet --out results/generalize-test-$T
done

#!/usr/bin/env bash
# Every fixed schedule of the sweep grid on traffic's `val` scenarios: 100 episodes, each drawing one of the
# first 100 val scenarios (the same draws and keys for every point). Run from the repository root of a clean
# checkout, with nothing else timed beside it; finished points are skipped (resume).
set -euo pipefail
alpmbd sweep --task traffic --task-option scenarios=val --task-option count=100 --episodes 100 --quiet \
  --out results/sweeps/traffic-val
python studies/traffic/summarize.py results/sweeps/traffic-val

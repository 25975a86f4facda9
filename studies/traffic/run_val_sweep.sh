#!/usr/bin/env bash
# Every fixed schedule of the sweep grid on traffic's `val` scenarios: the first 200, each driven once (the same
# scenarios and keys for every point). Run from the repository root of a clean checkout, with nothing else
# timed beside it; finished points are skipped (resume).
set -euo pipefail
alpmbd sweep --task traffic --task-option scenarios=val --task-option count=200 --episodes 200 --quiet \
  --out results/sweeps/traffic-val
python studies/traffic/summarize.py results/sweeps/traffic-val

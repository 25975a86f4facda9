#!/usr/bin/env bash
# Is the paper's hopper score (2.74) a matter of the Brax version? The MBD reference code's hopper under the
# Brax release current when its planner appeared (May 2024: brax 0.10.4, jax 0.4.28, mujoco 3.1.5) and under
# this project's pins (brax 0.14.2, jax 0.10.2): the physics from one state, and the reference planner at a
# small budget, with the old JAX's own random bits and with the new JAX's. Writes
# results/table1-brax-versions.json (docs/brax.md, "Which Brax did the paper run?").
# Usage, from the repository root: MBD_REFERENCE=DIR studies/table1/brax_versions/run.sh [OLD_VENV]
# (DIR: a checkout of LeCAR-Lab/model-based-diffusion; OLD_VENV is made if missing).
set -euo pipefail
OLD=${1:-runs/brax-0.10.4-venv}
OUT=runs/brax-versions
HERE=studies/table1/brax_versions
mkdir -p "$OUT"
if [ ! -x "$OLD/bin/python" ]; then
  python -m venv "$OLD"
  "$OLD/bin/pip" install -q "jax==0.4.28" "jaxlib==0.4.28" "brax==0.10.4" "flax==0.8.4" "optax==0.2.2" \
    "chex==0.1.86" "mujoco==3.1.5" "mujoco-mjx==3.1.5" "numpy<2" "scipy<1.14" "orbax-checkpoint==0.5.14" \
    tyro tqdm matplotlib
fi
# the reference package imports tyro, which this project does not depend on: a side folder for the new side
[ -d "$OUT/tyro" ] || pip install -q --target "$OUT/tyro" tyro
"$OLD/bin/python" $HERE/hopper_check.py "$OUT/old.json" 256 20
THREEFRY_PARTITIONABLE=1 "$OLD/bin/python" $HERE/hopper_check.py "$OUT/old-new-bits.json" 256 20
PYTHONPATH="$OUT/tyro" python $HERE/hopper_check.py "$OUT/new.json" 256 20
python $HERE/combine.py "$OUT" results/table1-brax-versions.json

"""Hopper of the MBD reference code under one JAX and Brax: its physics and its planner, for run.sh.

Usage: ``MBD_REFERENCE=DIR python hopper_check.py OUT.json [N T]`` in the environment to measure, where
``DIR`` is a checkout of LeCAR-Lab/model-based-diffusion (the reference's ``mbd`` package, imported as it
is). ``THREEFRY_PARTITIONABLE=1`` draws random numbers as JAX 0.5 and later do by default, so an older
JAX draws the same reset state and the same samples.

Written to ``OUT.json``: the versions; the reset state of seed 0 (``q0``, as the reference's planner draws
it) and the mean reward of zero actions from it; the per-step rewards of one fixed action sequence from that
reset (``rewards_random``) and from one fixed state built from NumPy draws (``rewards_fixed_state``, the
same state under every JAX); with ``N T``, the reference planner's final reward at seed 0 with ``N``
samples and ``T`` diffusion steps (horizon 50, the reference's temperature).
"""

from __future__ import annotations

import json
import os
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np


def main(argv: list[str]) -> int:
    sys.path.insert(0, os.environ["MBD_REFERENCE"])
    import brax
    import mbd
    from mbd.envs.hopper import Hopper

    if os.environ.get("THREEFRY_PARTITIONABLE"):
        jax.config.update("jax_threefry_partitionable", True)
    out = {"jax": jax.__version__, "brax": brax.__version__}
    env = Hopper()
    _, rng_reset = jax.random.split(jax.random.PRNGKey(0))  # as mbd_planner.run_diffusion at seed 0
    state = jax.jit(env.reset)(rng_reset)
    out["q0"] = np.asarray(state.pipeline_state.q).tolist()
    out["threefry_partitionable"] = bool(jax.config.jax_threefry_partitionable)
    noise = np.random.RandomState(1)
    q_fixed = np.asarray(env.sys.init_q) + noise.uniform(-5e-3, 5e-3, env.sys.q_size())
    qd_fixed = noise.uniform(-5e-3, 5e-3, env.sys.qd_size())
    fixed = jax.jit(env.pipeline_init)(jnp.asarray(q_fixed, jnp.float32), jnp.asarray(qd_fixed, jnp.float32))
    state_fixed = state.replace(pipeline_state=fixed)
    U = jnp.asarray(np.random.RandomState(0).uniform(-1, 1, (50, env.action_size)).astype(np.float32))
    rollout = jax.jit(lambda s, us: mbd.utils.rollout_us(jax.jit(env.step), s, us)[0])
    out["rewards_random"] = np.asarray(rollout(state, U)).tolist()
    out["score_zero"] = float(rollout(state, jnp.zeros_like(U)).mean())
    out["score_random"] = float(np.mean(out["rewards_random"]))
    out["rewards_fixed_state"] = np.asarray(rollout(state_fixed, U)).tolist()
    if len(argv) > 2:
        from mbd.planners import mbd_planner

        N, T = int(argv[2]), int(argv[3])
        start = time.perf_counter()
        args = mbd_planner.Args(env_name="hopper", Nsample=N, Ndiffuse=T, not_render=True, seed=0)
        score = float(mbd_planner.run_diffusion(args))
        out["planner"] = {"N": N, "T": T, "H": 50, "seed": 0, "score": score, "seconds": time.perf_counter() - start}
    with open(argv[1], "w") as f:
        json.dump(out, f, indent=1)
    print({k: v for k, v in out.items() if not k.startswith(("q0", "rewards"))})
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

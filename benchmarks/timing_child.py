"""One timing of :mod:`side_by_side`, with whichever ``alpmbd`` is on ``PYTHONPATH``; prints one JSON line.

* ``control-step``: the public LP-MBD vehicle control step (S track, ``T = 17``, ``N = 100``, ``H = 50``,
  ``sigma_max = 1.8``), keys split ahead of time, median over ``--repeats`` calls after compile; ``check``:
  the first call's plan sum (the two sides' numbers, to compare).
* ``ppo``: environment steps per second of the default training config's PPO iteration (8 x 64 steps,
  random tracks), median over ``--iterations`` after compile; ``check``: the first iteration's mean reward.

Uses only API that every commit since the cluster/speed issue's start has.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time


def control_step(repeats: int) -> dict:
    import jax
    import numpy as np

    from alpmbd import methods, mpc
    from alpmbd.tasks import vehicle

    task = vehicle.make_task("s")
    lp = methods.lp_mbd(1.8, num_samples=100)
    ctrl = mpc.Controller(task, mpc.MPCConfig(horizon=50, sampler=lp.config))
    state, plan = task.reset(), ctrl.initial_plan()
    keys = list(jax.random.split(jax.random.key(0), repeats + 2))
    first = ctrl(keys[0], state, plan, 17, lp.schedule)[1]
    ctrl(keys[1], state, plan, 17, lp.schedule)[0].block_until_ready()
    times = []
    for key in keys[2:]:
        start = time.perf_counter()
        ctrl(key, state, plan, 17, lp.schedule)[0].block_until_ready()
        times.append((time.perf_counter() - start) * 1e3)
    return {"median_ms": statistics.median(times), "repeats": repeats, "check": float(np.asarray(first).sum())}


def ppo_steps(iterations: int) -> dict:
    import jax

    from alpmbd.adaptive import ppo
    from alpmbd.experiments import train_scheduler as ts

    config = ts.TrainConfig()
    env, policy = config.build()
    iteration = jax.jit(ppo.make_iteration(env, policy, config.ppo))
    state, metrics = iteration(ppo.init_state(env, policy, config.ppo))
    check = float(metrics.reward)
    times = []
    for _ in range(iterations):
        start = time.perf_counter()
        state, metrics = iteration(state)
        jax.block_until_ready(metrics)
        times.append(time.perf_counter() - start)
    steps = config.ppo.steps_per_iteration
    return {"env_steps_per_s": steps / statistics.median(times), "iterations": iterations, "check": check}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=("control-step", "ppo"))
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--iterations", type=int, default=3)
    args = parser.parse_args()
    result = control_step(args.repeats) if args.what == "control-step" else ppo_steps(args.iterations)
    print(json.dumps(result))


if __name__ == "__main__":
    main()

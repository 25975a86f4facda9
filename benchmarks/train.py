"""Benchmark: the PPO scheduler-training loop and the policy's overhead at control time.

Prints one JSON object with
* environment steps per second of a PPO iteration (rollout of ``num_envs`` x ``num_steps``
  MPC solves with sampled ``T`` + the whole update, one compiled call), median over
  iterations after compile, for the training config's default sizes;
* the policy forward pass alone (observation -> ``(T, sigma_max)``), one LP-MBD control
  step at ``T = 17`` (baseline, same process; the public call, which also checks its
  inputs in Python, and the compiled call alone), and one ALP-MBD step (policy + solve in
  one compiled call, the policy's action fixed to ``T = 17, sigma_max = 1.8`` so that only
  the overhead differs), and the overhead as a fraction of the LP-MBD step.

    python benchmarks/train.py [--iterations 6] [--repeats 200]
"""

from __future__ import annotations

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
from common import median_ms  # noqa: E402

from alpmbd import mpc  # noqa: E402
from alpmbd.adaptive import ppo  # noqa: E402
from alpmbd.adaptive.controller import AdaptiveController  # noqa: E402
from alpmbd.experiments import train_scheduler as ts  # noqa: E402
from alpmbd.schedules import LPSchedule  # noqa: E402


def _fixed_T_params(policy, params, T: int, sigma_max: float):
    """Parameters whose most likely action is ``(T, sigma_max)`` everywhere (for a fair timing)."""
    actor = jax.tree_util.tree_map(jnp.zeros_like, params["actor"])
    logits_bias = jnp.full((policy.space.num_T,), -10.0).at[T - policy.space.T_min].set(10.0)
    actor["logits"]["bias"] = logits_bias
    actor["mean"]["bias"] = jnp.asarray([sigma_max]) - jnp.asarray(policy.space.init_mean())  # net adds init_mean
    actor["log_std"] = params["actor"]["log_std"]
    return {"actor": actor, "critic": params["critic"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=6, help="timed PPO iterations (after 1 compile call)")
    parser.add_argument("--repeats", type=int, default=200, help="timed control steps")
    args = parser.parse_args()

    config = ts.TrainConfig()
    env, policy = config.build()
    state = ppo.init_state(env, policy, config.ppo)
    iteration = jax.jit(ppo.make_iteration(env, policy, config.ppo))

    def one():
        nonlocal state
        state, m = iteration(state)
        jax.block_until_ready(m)

    it_stats = median_ms(one, args.iterations, warmup=1)
    steps = config.ppo.steps_per_iteration

    task = env.task
    mpc_config = env.mpc_config
    controller = mpc.Controller(task, mpc_config)
    params = _fixed_T_params(policy, state.params, 17, 1.8)
    adaptive = AdaptiveController(task, mpc_config, policy, params)
    s0, plan = task.reset(), controller.initial_plan()
    key = jax.random.key(0)
    schedule = LPSchedule(1.8)
    lp = median_ms(lambda: jax.block_until_ready(controller(key, s0, plan, 17, schedule)[0]), args.repeats)
    # the compiled LP step alone (the public call also checks its inputs in Python every call)
    T17, sched32 = jnp.int32(17), LPSchedule(jnp.float32(1.8))
    lp_compiled = median_ms(
        lambda: jax.block_until_ready(controller._step(key, s0, plan, T17, sched32)[0]), args.repeats
    )
    alp = median_ms(lambda: jax.block_until_ready(adaptive(key, s0, plan)[0]), args.repeats)
    fwd = median_ms(lambda: jax.block_until_ready(adaptive.schedule_only(key, s0)[0]), args.repeats)
    chosen = adaptive.schedule_only(key, s0)
    print(
        json.dumps(
            {
                "device": str(jax.devices()[0]),
                "ppo": {
                    "num_envs": config.ppo.num_envs,
                    "num_steps": config.ppo.num_steps,
                    "steps_per_iteration": steps,
                    "iteration_median_ms": it_stats["median_ms"],
                    "env_steps_per_s": steps / (it_stats["median_ms"] / 1e3),
                    "iterations_timed": args.iterations,
                },
                "control_step": {
                    "T": int(chosen[0]),
                    "sigma_max": float(chosen[1].sigma_max),
                    "lp_mbd_step_ms": lp["median_ms"],
                    "lp_mbd_compiled_step_ms": lp_compiled["median_ms"],
                    "alp_mbd_step_ms": alp["median_ms"],
                    "policy_forward_alone_ms": fwd["median_ms"],
                    "overhead_fraction_vs_compiled_lp_step": (alp["median_ms"] - lp_compiled["median_ms"])
                    / lp_compiled["median_ms"],
                    "forward_alone_fraction_of_lp_step": fwd["median_ms"] / lp["median_ms"],
                    "repeats": args.repeats,
                },
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()

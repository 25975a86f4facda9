"""Benchmark: the PPO scheduler-training loop and the policy's overhead at control time.

Prints one JSON object with
* environment steps per second of a PPO iteration (rollout of ``num_envs`` x ``num_steps``
  MPC solves with sampled ``T`` + the whole update, one compiled call), median over
  iterations after compile, for the training config's default sizes: on the distribution
  of generated tracks (the default, a new track per episode) and on the fixed S track
  (baseline, same process), and their ratio;
* the policy forward pass alone (observation -> ``(T, sigma_max)``), one LP-MBD control
  step at ``T = 17`` (baseline, same process; the public call, which also checks its
  inputs in Python, and the compiled call alone), and one ALP-MBD step (policy + solve in
  one compiled call, the policy's action fixed to ``T = 17, sigma_max = 1.8`` so that only
  the overhead differs), and the overhead as a fraction of the LP-MBD step.

* the wall time of ``alpmbd evaluate``'s batched episodes on the 50 validation tracks
  (LP-MBD ``T = 17, sigma_max = 0.3``, one seed per track; compile, episodes and the
  latency timing separately), unless ``--no-evaluate``.

    python benchmarks/train.py [--iterations 6] [--repeats 200] [--no-evaluate]

* side by side (first): PPO environment steps per second of this tree against an older commit's
  (``--baseline``, default the speed work's starting point), interleaved processes (:mod:`side_by_side`).

(``--iterations`` is per track setting; the two settings alternate, so drift hits both.)
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import side_by_side  # noqa: E402
from common import median_ms, time_iterations  # noqa: E402

from alpmbd import mpc  # noqa: E402
from alpmbd.adaptive import ppo  # noqa: E402
from alpmbd.adaptive.controller import AdaptiveController  # noqa: E402
from alpmbd.experiments import train_scheduler as ts  # noqa: E402
from alpmbd.schedules import LPSchedule  # noqa: E402


def _fixed_T_params(policy, params, T: int):
    """Parameters whose most likely action is ``(T, sigma_init)`` everywhere (for a fair timing)."""
    actor = jax.tree_util.tree_map(jnp.zeros_like, params["actor"])
    logits_bias = jnp.full((policy.space.num_T,), -10.0).at[T - policy.space.T_min].set(10.0)
    actor["logits"]["bias"] = logits_bias  # the mean head's bias stays 0: the net adds init_mean, i.e. sigma_init
    actor["log_std"] = params["actor"]["log_std"]
    return {"actor": actor, "critic": params["critic"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=6, help="timed PPO iterations (after 1 compile call)")
    parser.add_argument("--repeats", type=int, default=200, help="timed control steps")
    parser.add_argument("--no-evaluate", action="store_true", help="skip timing the validation-set evaluation")
    parser.add_argument(
        "--baseline", default=side_by_side.BASELINE, help="older commit timed side by side ('none': skip)"
    )
    parser.add_argument("--baseline-rounds", type=int, default=3, help="interleaved rounds of the side-by-side")
    args = parser.parse_args()
    side = None
    if args.baseline != "none":  # first, while nothing of this process runs beside the children
        side = side_by_side.compare("ppo", args.baseline, args.baseline_rounds, ["--iterations", "4"])

    config = ts.TrainConfig()
    settings = {"random": config, "s": dataclasses.replace(config, track="s")}
    runs = {}
    for name, cfg in settings.items():
        env_i, policy_i = cfg.build()
        runs[name] = (jax.jit(ppo.make_iteration(env_i, policy_i, cfg.ppo)), ppo.init_state(env_i, policy_i, cfg.ppo))
    median_s, states = time_iterations(runs, args.iterations)
    steps = config.ppo.steps_per_iteration
    env, policy = config.build()
    state = states["random"]

    task = env.task
    mpc_config = env.mpc_config
    controller = mpc.Controller(task, mpc_config)
    params = _fixed_T_params(policy, state.params, 17)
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
    evaluation = None
    if not args.no_evaluate:
        from alpmbd.experiments import evaluate
        from alpmbd.tasks.vehicle import seed_sets

        tracks = seed_sets.validation_tracks()  # never a sealed set
        scheduler = evaluate.fixed_scheduler("lp", 17, {"sigma_max": 0.3})
        result = evaluate.evaluate_episodes(tracks, scheduler, seeds=1)
        evaluation = {
            "episodes": result["num_episodes"],
            "method": "LP-MBD T=17 sigma_max=0.3",
            "wall_s": result["wall_s"],
            "driven_steps": int(sum(e["steps"] for e in result["episodes"])),
        }
    print(
        json.dumps(
            {
                "device": str(jax.devices()[0]),
                "side_by_side": side,
                "ppo": {
                    "num_envs": config.ppo.num_envs,
                    "num_steps": config.ppo.num_steps,
                    "steps_per_iteration": steps,
                    "iterations_timed": args.iterations,
                    "random_tracks": {
                        "train_tracks": config.train_tracks,
                        "iteration_median_ms": 1e3 * median_s["random"],
                        "env_steps_per_s": steps / median_s["random"],
                    },
                    "s_track": {
                        "iteration_median_ms": 1e3 * median_s["s"],
                        "env_steps_per_s": steps / median_s["s"],
                    },
                    "random_over_s_steps_per_s": median_s["s"] / median_s["random"],
                    "note": "the sampled T differs between the two settings' iterations, so the ratio "
                    "also reflects the (random) policies' T",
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
                "evaluate_test_set": evaluation,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()

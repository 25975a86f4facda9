"""Benchmark: the traffic task's control step and training throughput against the static-track vehicle.

Prints one JSON object with
* the median / p95 latency after compile of one LP-MBD control step (``T = 17``, ``N = 100``,
  ``H = 50``; the compiled call) on a traffic scenario with 0, 2, 4 and 8 other vehicles
  (each padded to exactly that many, so the collision test runs over that many rows; 0: one empty row), and on
  the vehicle task's S track (one static obstacle; the baseline, same process), and each
  ratio to the baseline;
* environment steps per second of a PPO iteration (rollout of ``num_envs x num_steps`` MPC
  solves with sampled ``T`` + the update, one compiled call) on the traffic bank and on the
  S track (the training config's default sizes; the same process, alternating), and their ratio.

    python benchmarks/traffic.py [--repeats 100] [--iterations 4]
"""

from __future__ import annotations

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
from common import median_ms, time_iterations  # noqa: E402

from alpmbd import methods, mpc, schedules  # noqa: E402
from alpmbd.adaptive import ALPSpace, PolicyConfig, SchedulerEnv, SchedulerPolicy, ppo  # noqa: E402
from alpmbd.experiments import train_scheduler as ts  # noqa: E402
from alpmbd.tasks import traffic, vehicle  # noqa: E402

T, N, H = 17, 100, 50


def _crowd(k: int) -> traffic.TrafficTask:
    """A two-lane road with ``k`` other vehicles spread over both lanes, padded to exactly ``k`` rows."""
    cars = tuple(traffic.OtherVehicle(x=4.0 + 3.0 * i, lane=i % 2, v=1.5 + 0.2 * (i % 3)) for i in range(k))
    scenario = traffic.Scenario(f"crowd-{k}", "overtake" if k else "free", vehicles=cars)
    return traffic.TrafficTask(scenario, traffic.TrafficParams(max_vehicles=max(k, 1)))


def _step_ms(task, repeats: int) -> dict:
    method = methods.lp_mbd(sigma_max=0.3, num_samples=N, temperature=0.03)
    controller = mpc.Controller(task, mpc.MPCConfig(horizon=H, sampler=method.config))
    state, plan, key = task.reset(), controller.initial_plan(), jax.random.key(0)
    T32, schedule = jnp.int32(T), schedules.LPSchedule(jnp.float32(0.3))
    return median_ms(lambda: jax.block_until_ready(controller._step(key, state, plan, T32, schedule)[0]), repeats)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=100, help="timed control steps per task")
    parser.add_argument("--iterations", type=int, default=4, help="timed PPO iterations per task (after 1 compile)")
    args = parser.parse_args()

    static = _step_ms(vehicle.make_task("s"), args.repeats)
    steps = {k: _step_ms(_crowd(k), args.repeats) for k in (0, 2, 4, 8)}

    config = ts.TrainConfig(track="s")
    env_s, policy_s = config.build()
    bank = traffic.scenario_set("train", 64)
    task = traffic.TrafficTask(bank[0], train_scenarios=bank)
    env_t = SchedulerEnv(task, env_s.mpc_config, ALPSpace(), w_T=config.w_T)
    policy_t = SchedulerPolicy(ALPSpace(), PolicyConfig.for_task(task))
    runs = {
        name: (jax.jit(ppo.make_iteration(env, policy, config.ppo)), ppo.init_state(env, policy, config.ppo))
        for name, (env, policy) in {"s_track": (env_s, policy_s), "traffic": (env_t, policy_t)}.items()
    }
    median_s, states = time_iterations(runs, args.iterations)
    per_iteration = config.ppo.steps_per_iteration
    rate = {name: per_iteration / seconds for name, seconds in median_s.items()}
    print(
        json.dumps(
            {
                "device": str(jax.devices()[0]),
                "control_step": {
                    "method": f"LP-MBD T={T} N={N} H={H} sigma_max=0.3",
                    "static_s_track": static,
                    "traffic": {str(k): v for k, v in steps.items()},
                    "traffic_over_static": {str(k): v["median_ms"] / static["median_ms"] for k, v in steps.items()},
                },
                "ppo": {
                    "num_envs": config.ppo.num_envs,
                    "num_steps": config.ppo.num_steps,
                    "iterations_timed": args.iterations,
                    "env_steps_per_s": rate,
                    "traffic_over_s_track": rate["traffic"] / rate["s_track"],
                    "note": "the sampled T differs between the two tasks' iterations (random policies), so the "
                    "ratio also reflects their T",
                },
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()

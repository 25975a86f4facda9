"""Benchmark: the cost of the safety guard and of the oracle, against a plain control step in the same process.

Prints one JSON object with, for the vehicle task (``N = 100``, ``H = 50``, the shipped
``alp-tracks`` policy, the guard of ``alpmbd.evaluation.batched_episodes`` defaults unless
given):

* ``alp_step``: one ALP-MBD control step without and with the guard, at the start of a free
  road (the guard checks and does not fire) and with an obstacle dead ahead (where it fires
  on the share ``fired_share`` of the timed keys and re-solves), medians after compile, and
  the ratios to the unguarded step;
* ``oracle_step``: one oracle step (probes included) at the start of the S track, with 1
  and 2 probes per grid point, against one LP-MBD step at ``T = 17`` (baseline), and the
  probe levels per step;
* ``lookahead_segment``: the closed-loop look-ahead oracle's choice for one segment (its probes:
  every grid point, 2 probes of 40 closed-loop steps) at the start of the S track, per segment and
  per applied step, against the LP-MBD step at ``T = 17``;
* ``fire_rate``: the guard's firing and fallback rates over the batched episodes of the
  first ``--tracks`` validation tracks (``alpmbd evaluate``'s records).

    python benchmarks/safety.py [--repeats 100] [--tracks 10] [--guard-threshold -1.5]
"""

from __future__ import annotations

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from common import median_ms  # noqa: E402

from alpmbd import mpc, schedules  # noqa: E402
from alpmbd.adaptive import AdaptiveController  # noqa: E402
from alpmbd.evaluation import batched_episodes as be  # noqa: E402
from alpmbd.evaluation import lookahead_oracle
from alpmbd.experiments import oracle  # noqa: E402
from alpmbd.policies import SHIPPED_POLICY  # noqa: E402
from alpmbd.tasks import vehicle  # noqa: E402
from alpmbd.tasks.vehicle import seed_sets, tracks  # noqa: E402

AHEAD = tracks.Track(
    name="ahead",
    start=(0.0, 0.0, 0.0),
    segments=((40.0, 0.0),),
    obstacles=(tracks.Obstacle(4.0, 0.0, 0.8, 0.6, 0.0),),
)
FREE = tracks.Track(name="free", start=(0.0, 0.0, 0.0), segments=((40.0, 0.0),))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=100, help="timed calls per step kind")
    parser.add_argument("--tracks", type=int, default=10, help="validation tracks for the fire rate (0: skip)")
    parser.add_argument("--guard-threshold", type=float, default=be.GUARD_THRESHOLD)
    args = parser.parse_args()

    guard = mpc.Guard(args.guard_threshold, be.GUARD_T, schedules.LPSchedule(be.GUARD_SIGMA_MAX))
    scheduler = be.policy_scheduler(SHIPPED_POLICY, guard=guard)
    config = mpc.MPCConfig(horizon=50, sampler=scheduler.sampler)
    keys = jax.random.split(jax.random.key(0), args.repeats + 4)
    out: dict = {"backend": jax.default_backend(), "guard": guard.describe(), "repeats": args.repeats}

    steps = {}
    for name, track in (("free_road", FREE), ("obstacle_ahead", AHEAD)):
        task = vehicle.make_task(track, observation=scheduler.observation)
        state = task.reset()
        row = {}
        for label, g in (("no_guard", None), ("guard", guard)):
            ctrl = AdaptiveController(task, config, scheduler.policy, scheduler.params, guard=g)
            plan = ctrl.initial_plan()
            ctrl(keys[0], state, plan)  # compile
            calls = iter(range(args.repeats + 2))

            def call(c=ctrl, p=plan, s=state, it=calls):
                return jax.block_until_ready(c(keys[1 + next(it) % (len(keys) - 1)], s, p)[0])

            row[label] = median_ms(call, args.repeats)
            fired = [int(ctrl(keys[1 + i % (len(keys) - 1)], state, plan)[2].extra_T) > 0 for i in range(args.repeats)]
            row[label]["fired_share"] = float(np.mean(fired))  # of calls with the timed keys
        row["ratio_guard_to_no_guard"] = row["guard"]["median_ms"] / row["no_guard"]["median_ms"]
        steps[name] = row
    out["alp_step"] = steps

    task = vehicle.make_task("s")
    state = task.reset()
    plan = jnp.zeros((50, task.control_dim), jnp.float32)
    lp = jax.jit(
        lambda k: mpc.plan_step(task, config, k, state, plan, 17, schedules.LPSchedule(0.3))[0],
        compiler_options=mpc.step_compiler_options(),
    )
    base = median_ms(lambda: jax.block_until_ready(lp(keys[1])), args.repeats)
    row = {"lp_T17": base}
    for probes in (1, 2):
        grid = oracle.OracleGrid(probes=probes)
        step = jax.jit(
            lambda k, g=grid: oracle.oracle_step(task, config, g, state, plan, *jax.random.split(k))[0],
            compiler_options=mpc.step_compiler_options(),
        )
        timing = median_ms(lambda s=step: jax.block_until_ready(s(keys[2])), max(10, args.repeats // 10))
        row[f"probes_{probes}"] = timing | {
            "probe_levels": grid.probe_levels,
            "ratio_to_lp_T17": timing["median_ms"] / base["median_ms"],
        }
    out["oracle_step"] = row

    grid = lookahead_oracle.LookaheadGrid(tolerance=0.0)  # the settings of results/evals/lookahead
    choice = jax.jit(
        lambda k: lookahead_oracle.lookahead_choice(task, config, grid, k, jnp.int32(0), state, plan)[0],
        compiler_options=mpc.step_compiler_options(),
    )
    timing = median_ms(lambda: jax.block_until_ready(choice(keys[3])), max(3, args.repeats // 25))
    out["lookahead_segment"] = timing | {
        "probe_levels_per_applied_step": grid.probe_levels_per_step,
        "segment_steps": grid.segment,
        "ms_per_applied_step": timing["median_ms"] / grid.segment,
        "ratio_per_applied_step_to_lp_T17": timing["median_ms"] / grid.segment / base["median_ms"],
    }

    if args.tracks:
        result = be.evaluate_episodes(seed_sets.validation_tracks()[: args.tracks], scheduler)
        records = result["episodes"]
        out["fire_rate"] = {
            "tracks": args.tracks,
            "guard_fire_rate": float(np.mean([r["guard_fire_rate"] for r in records])),
            "fallback_rate": float(np.mean([r["fallback_rate"] for r in records])),
            "episodes_with_a_fire": int(sum(r["guard_fire_rate"] > 0 for r in records)),
        }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()

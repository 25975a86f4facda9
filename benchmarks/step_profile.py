"""Profile: where an LP-MBD vehicle control step's time goes, kernel by kernel, by named part.

The compiled control step (``T``, ``N``, ``H = 50``, S track) runs under ``jax.profiler``; the
trace gives the duration of every kernel XLA's CPU runtime launches. Each kernel of the sampler
loop's body is attributed to the ``jax.named_scope`` parts of the operations it was fused from
(the sampler's ``noise``, ``reward`` -- the vehicle's ``rollout``, ``track`` and ``collision`` --
``weights`` and ``update``); a kernel fused from several parts is split between them by operation
count. Prints one JSON object: the loop's time per level by part (us and share), the kernels that
cost most, with their parts, and the unprofiled step latency (median) for scale: the profiler
adds its own cost to every kernel launch, so the profiled time per level is larger than the
unprofiled step's (``profiled_over_unprofiled``, which also counts the step's cost outside the
loop against the loop); compare the parts' shares, not their microseconds, with other timings.

    python benchmarks/step_profile.py [--steps 40] [--T 17] [--N 100] [--top 12]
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

from alpmbd import methods, mpc, profiling, provenance, sampler  # noqa: E402
from alpmbd.tasks import vehicle  # noqa: E402

H = 50


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=40, help="profiled control steps")
    parser.add_argument("--T", type=int, default=17, help="noise levels (T - 1 loop iterations)")
    parser.add_argument("--N", type=int, default=100, help="samples per level")
    parser.add_argument("--top", type=int, default=12, help="kernels listed")
    parser.add_argument("--repeats", type=int, default=200, help="unprofiled steps timed for the median")
    args = parser.parse_args()
    for name, value, least in (
        ("--steps", args.steps, 1),
        ("--T", args.T, 2),
        ("--N", args.N, 1),
        ("--repeats", args.repeats, 1),
    ):
        if value < least:
            parser.error(f"{name} must be at least {least}, got {value}.")

    task = vehicle.make_task("s")
    method = methods.lp_mbd(1.8, num_samples=args.N)
    config = mpc.MPCConfig(horizon=H, sampler=method.config)
    step = jax.jit(
        lambda key, state, plan, T, schedule: mpc.plan_step(task, config, key, state, plan, T, schedule),
        compiler_options=mpc.step_compiler_options(),
    )
    state, plan = task.reset(), jnp.zeros((H, task.control_dim), jnp.float32)
    T, schedule = sampler.as_i32(args.T), sampler.as_f32_tree(method.schedule)
    keys = list(jax.random.split(jax.random.key(0), max(args.steps, args.repeats) + 2))
    kernels = profiling.loop_kernel_parts(step.lower(keys[0], state, plan, T, schedule).compile().as_text())

    def run(i: int) -> None:
        jax.block_until_ready(step(keys[i % len(keys)], state, plan, T, schedule))

    calls = iter(range(10**9))
    latency = median_ms(lambda: run(next(calls)), args.repeats)
    per_level = 1.0 / (args.steps * (args.T - 1))
    durations = {name: us * per_level for name, us in profiling.trace_us(run, args.steps).items()}
    by_part = profiling.time_by_part(kernels, durations)
    profiled = sum(by_part.values())
    listed = sorted(
        (
            {"kernel": k, "us_per_level": durations.get(k, 0.0), "parts": dict(p.most_common())}
            for k, p in kernels.items()
        ),
        key=lambda k: -k["us_per_level"],
    )
    print(
        json.dumps(
            {
                "benchmark": "step_profile",
                "problem": {"method": "lp", "T": args.T, "sigma_max": 1.8, "N": args.N, "H": H, "track": "s"},
                "control_step_ms_unprofiled": latency,
                "loop_kernels": len(kernels),
                "loop_kernels_us_per_level": profiled,
                "profiled_over_unprofiled": profiled / (latency["median_ms"] * 1e3 / (args.T - 1)),
                "by_part": {part: {"us_per_level": us, "share": us / profiled} for part, us in by_part.items()},
                "top_kernels": listed[: args.top],
                "profiled_steps": args.steps,
                "backend": jax.default_backend(),
                "machine": provenance.machine(),
                "code_revision": provenance.code_revision(),
                "library_versions": provenance.library_versions(),
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()

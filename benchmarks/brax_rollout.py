"""Benchmark: Brax rollouts of the Table I tasks on 1 and K host devices, and one sampler iteration.

For each device count (default 1 and 2) a subprocess is started with
``XLA_FLAGS=--xla_force_host_platform_device_count=K`` (the count must be fixed before
JAX initializes), and measures per task, after compile:

* the batched reward of ``N`` action sequences of ``H`` steps, sharded over the K devices
  (:meth:`alpmbd.tasks.brax_tasks.BraxTask.reward_fn`): median ms and environment steps
  per second (``N H / median``);
* one full LP-MBD solve at the budget (the same compiled function ``alpmbd table1`` runs):
  median ms per sampler iteration (solve / ``(T - 1)``), and the compile seconds;
* the solve's memory by XLA's ``memory_analysis`` beside alpmbd's upper estimate
  (:func:`alpmbd.tasks.brax_tasks.estimate_solve_bytes`, used to refuse budgets that do not fit).

Prints one JSON object: both device counts side by side, the speed-up ``K over 1``, and the
wall time the whole ``table1`` sweep would take at this budget on K devices, projected from
the measured iteration and compile times (``methods x seeds`` cells per task, every
registered method costed as LP-MBD). The
load average of the machine is recorded before and after (other processes slow it down).

With ``--backends positional,generalized,mujoco`` it compares backends instead of device
counts, in one run: one subprocess per backend (the Brax backends on the largest of
``--devices`` host devices, ``mujoco`` on one device and ``--threads`` C threads), the same
measurements per task, the ratio of ``mujoco``'s env steps per second to each Brax backend's
per task, and over the whole sweep (every task with the same env steps per cell: the ratio of
the summed seconds per env step).

    python benchmarks/brax_rollout.py [--devices 1,2] [--tasks ant,...] [--samples 128] [--T 12]
        [--horizon 50] [--repeats 3] [--seeds 5] [--backend NAME] [--rollout-only] [--no-fast-compile]
        [--no-optimize] [--backends positional,generalized,mujoco] [--threads K]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def worker(args: argparse.Namespace) -> dict:
    """Runs in the subprocess (device count already fixed by ``XLA_FLAGS``)."""
    import jax
    import jax.numpy as jnp
    from common import median_ms

    from alpmbd.experiments import table1
    from alpmbd.tasks import brax_tasks

    mesh = brax_tasks.sample_mesh(args.worker)
    runner = table1.Runner(
        mesh, fast_compile=not args.no_fast_compile, optimize=not args.no_optimize, threads=args.threads
    )
    config = table1.Table1Config(
        tasks=tuple(args.tasks.split(",")),
        methods=("lp",),
        seeds=1,
        num_samples=args.samples,
        T=args.T,
        horizon=args.horizon,
        render=False,
        backend=args.backend,
    )
    budget = config.budget
    results = {}
    for name in config.tasks:
        task = runner.task(name, args.backend)
        state0 = runner.reset_state(task, 0)
        Y = jax.random.uniform(jax.random.key(1), (budget.num_samples, budget.horizon, task.nu), minval=-1, maxval=1)
        Y = runner._replicated(Y)
        start = time.perf_counter()
        reward = jax.jit(lambda s0, Y, task=task: task.reward_fn(s0, mesh)(Y))
        reward = reward.lower(state0, Y).compile(runner.compiler_options())
        rollout_compile_s = time.perf_counter() - start
        batch = median_ms(
            lambda reward=reward, state0=state0, Y=Y: jax.block_until_ready(reward(state0, Y)), args.repeats, 1
        )
        finite = float(jnp.mean(jnp.isfinite(reward(state0, Y))))

        results[name] = {
            "nu": task.nu,
            "backend": task.backend,
            "threads": task.engine.threads if task.backend == "mujoco" else None,
            "rollout_batch_ms": batch,
            "env_steps_per_s": budget.num_samples * budget.horizon / (batch["median_ms"] / 1e3),
            "finite_fraction": finite,
            "rollout_compile_s": rollout_compile_s,
        }
        if not args.rollout_only:
            results[name].update(solve_stats(runner, config, task, state0, args.repeats))
        print(f"[{args.worker} devices] {name}: {results[name]['env_steps_per_s']:.0f} steps/s", file=sys.stderr)
    return {"devices": runner.num_devices, "platform": runner.platform, "tasks": results}


def solve_stats(runner, config, task, state0, repeats: int) -> dict:
    """Median time of one LP-MBD solve at the budget, per iteration, its compile time and memory."""
    import jax
    from common import median_ms

    from alpmbd.experiments import table1
    from alpmbd.tasks import brax_tasks

    budget = config.budget
    method = table1.make_method("lp", config.method_params("lp"), budget, config.temperature_of(task))
    compiled, compile_s, _ = runner.solver(task, method, budget, state0)
    keys = iter(range(10**6))

    def solve():
        call_args = runner._solve_args(jax.random.key(next(keys)), state0, budget.T, method.schedule)
        return jax.block_until_ready(compiled(*call_args))

    solve_t = median_ms(solve, repeats, 0)  # compiled ahead of time: no warm-up call needed
    ma = compiled.memory_analysis()
    xla_bytes = ma.temp_size_in_bytes + ma.argument_size_in_bytes + ma.output_size_in_bytes
    estimate = brax_tasks.estimate_solve_bytes(task, budget.num_samples, budget.horizon, budget.T - 1)
    return {
        "solve_ms": solve_t,
        "iteration_ms": solve_t["median_ms"] / (budget.T - 1),
        "solve_compile_s": compile_s,
        "memory_mib": {"xla_temp_args_outputs": xla_bytes / 2**20, "alpmbd_estimate": estimate / 2**20},
    }


def compare_backends(args: argparse.Namespace, argv: list[str]) -> dict:
    """One worker per backend of ``--backends``; per task and over the sweep, ``mujoco`` over each Brax backend."""
    backends = [b.strip() for b in args.backends.split(",") if b.strip()]
    brax_devices = max(int(k) for k in args.devices.split(","))
    runs = {}
    for b in backends:
        k = 1 if b == "mujoco" else brax_devices
        runs[b] = run_worker(k, [*argv, "--backend", b])
    tasks = args.tasks.split(",")
    per_task = {name: {b: runs[b]["tasks"][name] for b in backends} for name in tasks}
    ratios, sweep = {}, {}
    if "mujoco" in backends:
        for b in (b for b in backends if b != "mujoco"):
            rate = lambda name, backend: per_task[name][backend]["env_steps_per_s"]  # noqa: E731
            ratios[f"mujoco_over_{b}"] = {name: rate(name, "mujoco") / rate(name, b) for name in tasks}
            seconds = {x: sum(1 / rate(name, x) for name in tasks) for x in (b, "mujoco")}
            sweep[f"mujoco_over_{b}"] = seconds[b] / seconds["mujoco"]
            if not args.rollout_only:
                it = lambda name, backend: per_task[name][backend]["iteration_ms"]  # noqa: E731
                ratios[f"mujoco_over_{b}_iteration"] = {name: it(name, b) / it(name, "mujoco") for name in tasks}
    devices = {b: runs[b]["devices"] for b in backends}
    return {"per_task": per_task, "env_steps_ratio": ratios, "sweep_env_steps_ratio": sweep, "devices": devices}


def run_worker(k: int, argv: list[str]) -> dict:
    from alpmbd.devices import host_device_flags

    env = dict(os.environ, XLA_FLAGS=host_device_flags(k, os.environ.get("XLA_FLAGS")))
    proc = subprocess.run(
        [sys.executable, os.path.abspath(__file__), "--worker", str(k), *argv],
        env=env,
        stdout=subprocess.PIPE,
        text=True,
        check=True,
    )
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    from alpmbd import methods
    from alpmbd.experiments import table1
    from alpmbd.tasks import brax_tasks  # the registry only: Brax itself is imported by the workers

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--devices", default="1,2", help="device counts to compare, the first is the baseline [1,2]")
    parser.add_argument("--tasks", default=",".join(brax_tasks.TABLE_TASKS), help="comma-separated [all, paper order]")
    parser.add_argument("--samples", type=int, default=None, help="N [table1's quick N]")
    parser.add_argument("--T", type=int, default=None, help="noise levels [table1's quick T]")
    parser.add_argument("--horizon", type=int, default=None, help="H [table1's quick H]")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seeds", type=int, default=5, help="seeds per cell row, for the projection [5]")
    parser.add_argument("--no-fast-compile", action="store_true", help="compile with XLA's default CPU options")
    parser.add_argument("--no-optimize", action="store_true", help="XLA optimization level 0 (as the tests' hopper)")
    parser.add_argument("--backend", default=None, help="Brax backend for every task [each task's default]")
    parser.add_argument("--rollout-only", action="store_true", help="skip the solves (steps/s and compile only)")
    parser.add_argument(
        "--backends",
        default=None,
        help="compare these backends (e.g. positional,generalized,mujoco) instead of devices",
    )
    parser.add_argument("--threads", type=int, default=None, help="threads of the mujoco backend [all usable cores]")
    parser.add_argument("--worker", type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()

    quick = table1.QUICK
    args.samples = quick.num_samples if args.samples is None else args.samples
    args.T = quick.T if args.T is None else args.T
    args.horizon = quick.horizon if args.horizon is None else args.horizon
    if args.worker is not None:
        print(json.dumps(worker(args)))
        return

    argv = ["--tasks", args.tasks, "--samples", str(args.samples), "--T", str(args.T), "--horizon", str(args.horizon)]
    argv += ["--repeats", str(args.repeats)] + (["--no-fast-compile"] if args.no_fast_compile else [])
    argv += ["--no-optimize"] if args.no_optimize else []
    argv += ["--rollout-only"] if args.rollout_only else []
    argv += ["--threads", str(args.threads)] if args.threads is not None else []
    if args.backends:
        load_before = os.getloadavg()
        result = compare_backends(args, argv)
        budget = {"N": args.samples, "T": args.T, "H": args.horizon, "method": "lp"}
        machine = {"cpu_count": os.cpu_count(), "loadavg_before": load_before, "loadavg_after": os.getloadavg()}
        print(
            json.dumps({"benchmark": "brax_rollout_backends", "budget": budget, **result, "machine": machine}, indent=2)
        )
        return
    argv += ["--backend", args.backend] if args.backend else []
    load_before = os.getloadavg()
    counts = [int(k) for k in args.devices.split(",")]
    runs = {k: run_worker(k, argv) for k in counts}
    load_after = os.getloadavg()
    base = counts[0]
    per_task = {}
    for name in args.tasks.split(","):
        entry = {f"devices_{k}": runs[k]["tasks"][name] for k in counts}
        for k in counts[1:]:
            new, old = runs[k]["tasks"][name], runs[base]["tasks"][name]
            entry[f"speedup_{k}_over_{base}"] = {"env_steps_per_s": new["env_steps_per_s"] / old["env_steps_per_s"]}
            if not args.rollout_only:
                entry[f"speedup_{k}_over_{base}"]["iteration"] = old["iteration_ms"] / new["iteration_ms"]
        per_task[name] = entry
    num_methods = len(methods.method_names())
    cells_per_task = num_methods * args.seeds
    projection = {}
    for k in [] if args.rollout_only else counts:
        solve_s = sum(cells_per_task * r["solve_ms"]["median_ms"] / 1e3 for r in runs[k]["tasks"].values())
        compile_s = sum(num_methods * r["solve_compile_s"] + r["rollout_compile_s"] for r in runs[k]["tasks"].values())
        projection[f"devices_{k}"] = {"solve_s": solve_s, "compile_s": compile_s, "total_s": solve_s + compile_s}
    print(
        json.dumps(
            {
                "benchmark": "brax_rollout",
                "budget": {"N": args.samples, "T": args.T, "H": args.horizon, "method": "lp"},
                "per_task": per_task,
                "projected_table1_sweep": projection
                | {
                    "cells": cells_per_task * len(per_task),
                    "note": f"{num_methods} solve compiles + 1 rollout compile (zero-action score and render) per task",
                },
                "machine": {
                    "cpu_count": os.cpu_count(),
                    "platform": runs[base]["platform"],
                    "loadavg_before": load_before,
                    "loadavg_after": load_after,
                    "fast_compile": not args.no_fast_compile,
                    "optimize": not args.no_optimize,
                },
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()

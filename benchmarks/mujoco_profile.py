"""Benchmark: where the ``mujoco`` backend's time goes on hopper and walker2d (they dominate Table I).

One batch of ``N`` random action sequences of ``H`` actions (Table I's paper budget by
default) is timed as a whole (:meth:`Engine.rollout`, what the sampler calls) and in parts:

* ``physics``: the bare ``mujoco.rollout`` call on the engine's thread pool, with the same
  states and controls, i.e. MuJoCo's C engine and nothing of ours;
* ``physics_prealloc``: the same into preallocated ``state``/``sensordata`` buffers, with
  ``skip_checks`` (what a tighter wrapper could save);
* ``chunk_size``: the pool's work split (``mujoco.rollout``'s ``chunk_size``) at a few values;
* ``prepare`` (held controls, initial states) and ``rewards`` (from the sensor trajectory);
* ``one_thread``: one thread's share of the batch on a pool of one thread, so that
  ``thread_speedup`` (threads x that time / ``physics``) is the pool's speed-up over one thread.

Prints one JSON object (medians after a warm-up, ms per batch, env steps per second, and
each part as a fraction of the whole). Run it alone: ``python benchmarks/mujoco_profile.py``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def profile_task(name: str, N: int, H: int, threads: int, repeats: int) -> dict:
    import mujoco
    from common import median_ms

    from alpmbd.tasks import brax_tasks, mujoco_rollout

    engine = brax_tasks.make_task(name, "mujoco", threads=threads).engine
    nf = engine.physics.n_frames
    rng = np.random.default_rng(0)
    U = rng.uniform(-1, 1, (N, H, engine.nu))
    q0 = np.asarray(engine.model.qpos0, np.float64)
    qd0 = np.zeros(engine.nv)
    ctrl = np.repeat(engine.controls(U), nf, axis=1)
    state0 = engine.initial_states(q0, qd0, N)
    warm = np.zeros((N, engine.nv))
    pool = mujoco_rollout.thread_pool(threads)
    datas = list(engine.datas)
    nstate = state0.shape[1]
    state_buf = np.empty((N, H * nf, nstate))
    sensor_buf = np.empty((N, H * nf, engine.model.nsensordata))

    def whole():
        engine.rollout(q0, qd0, U)

    def physics(chunk_size=None):
        pool.rollout(engine.model, datas, state0, ctrl, initial_warmstart=warm, chunk_size=chunk_size)

    models = [engine.model] * N  # skip_checks takes one model per rollout and the step count

    def physics_prealloc():
        pool.rollout(
            models, datas, state0, ctrl, initial_warmstart=warm, skip_checks=True, nstep=H * nf,
            state=state_buf, sensordata=sensor_buf,
        )  # fmt: skip

    def prepare():
        np.repeat(engine.controls(U), nf, axis=1)
        engine.initial_states(q0, qd0, N)

    physics_prealloc()
    index = np.concatenate([[0], np.arange(1, H + 1) * nf - 1])
    at = {k: sensor_buf[:, index, v] for k, v in engine._layout["sensors"].items()}

    def rewards():
        engine._rewards(at, U, ctrl[:, ::nf])

    one = mujoco_rollout.thread_pool(1)

    def one_thread():
        share = N // threads
        one.rollout(engine.model, datas[:1], state0[:share], ctrl[:share], initial_warmstart=warm[:share])

    times = {
        "whole": median_ms(whole, repeats, 1),
        "physics": median_ms(physics, repeats, 1),
        "physics_prealloc": median_ms(physics_prealloc, repeats, 1),
        "prepare": median_ms(prepare, repeats, 1),
        "rewards": median_ms(rewards, repeats, 1),
        "one_thread_per_thread_share": median_ms(one_thread, repeats, 1),
    }
    chunk = {}
    for c in (1, 8, 64, max(1, N // threads)):
        chunk[str(c)] = median_ms(lambda c=c: physics(c), repeats, 1)["median_ms"]
    whole_ms = times["whole"]["median_ms"]
    env_steps = N * H
    return {
        "n_frames": nf,
        "nstate": int(nstate),
        "nsensordata": int(engine.model.nsensordata),
        "median_ms": {k: v["median_ms"] for k, v in times.items()},
        "fraction_of_whole": {k: v["median_ms"] / whole_ms for k, v in times.items() if k != "whole"},
        "env_steps_per_s": env_steps / (whole_ms / 1e3),
        "physics_steps_per_s_per_thread": env_steps * nf / (times["physics"]["median_ms"] / 1e3) / threads,
        "thread_speedup": threads * times["one_thread_per_thread_share"]["median_ms"] / times["physics"]["median_ms"],
        "physics_ms_by_chunk_size": chunk,
        "mj_step_us": 1e3 * times["physics"]["median_ms"] * threads / (env_steps * nf),
        "mujoco": mujoco.__version__,
    }


def main() -> None:
    from alpmbd.tasks import mujoco_rollout

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", default="hopper,walker2d")
    parser.add_argument("--samples", type=int, default=2048, help="N [2048, the paper's]")
    parser.add_argument("--horizon", type=int, default=50, help="H [50]")
    parser.add_argument("--threads", type=int, default=None, help="[all usable cores]")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    threads = args.threads or mujoco_rollout.usable_cores()
    out = {
        "samples": args.samples,
        "horizon": args.horizon,
        "threads": threads,
        "tasks": {t: profile_task(t, args.samples, args.horizon, threads, args.repeats) for t in args.tasks.split(",")},
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

"""Benchmark: one LP-MBD vehicle control step (T=17, N=100, H=50) on the per-step path.

Prints one JSON object with
* the median / p95 latency of a control step after compile (the public per-step call,
  keys split ahead of time), for the counter-based noise (default) and the plain
  ``jax.random`` noise (``noise="jax"``; default keys, threefry2x32), and a
  straightforward NumPy implementation of the same control step, run in the same process
  (ratios); also the same step compiled with XLA's default options (YNNPACK fusions on)
  and with a ``jax.random.key`` made inside each call;
* noise by key implementation: the control-step latency and the S-track episode reward
  of both noise sources with keys of every implementation ``jax.random.key(seed,
  impl=...)`` offers (threefry2x32, philox4x32, rbg, unsafe_rbg), with the ratios of
  each ``"jax"`` variant to the counter noise and to the default threefry key;
* the latency for ``T`` in {5, 17, 30} (linear in ``T``), and the cost of one level at ``N`` in {10, 100, 400}
  (the slope between ``T = 2`` and ``T = 30``): a cost that grows with ``N`` is the samples' arithmetic, one
  that does not is the loop's kernel launches;
* where the time goes: the reward (rollout + scoring) and the noise of one level (each
  source and key implementation), each timed alone inside a compiled loop;
* solution quality: the mean episode reward on the S track for both noise sources;
* peak resident memory of the process;
* side by side (first): the public control step of this tree against an older commit's (``--baseline``,
  default the speed work's starting point), interleaved processes (:mod:`side_by_side`), and the ratio.

    python benchmarks/vehicle_mpc.py [--repeats 200] [--episodes 5]
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import resource
import sys

sys.path.insert(0, os.path.dirname(__file__))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import side_by_side  # noqa: E402
from common import linear_fit, median_ms  # noqa: E402

from alpmbd import methods, mpc, noise  # noqa: E402
from alpmbd.tasks import vehicle  # noqa: E402
from alpmbd.tasks.vehicle import collision, tracks  # noqa: E402

N, H = 100, 50


def numpy_step(
    task: vehicle.VehicleTask, rng, pose: np.ndarray, plan: np.ndarray, T: int, sigma_max: float
) -> np.ndarray:
    """The same LP-MBD control step in NumPy (float32): rollout, reward, weights, update."""
    p = task.params
    lo = np.asarray([p.accel_bounds[0], p.yaw_rate_bounds[0]], np.float32)
    hi = np.asarray([p.accel_bounds[1], p.yaw_rate_bounds[1]], np.float32)
    pieces = task.track.pieces()
    frames = tracks.piece_frames(pieces, 0, p.window)
    frames = [tracks.PieceFrame(*(np.float32(v) for v in f)) for f in frames]  # NumPy scalars
    obstacle = task.track.obstacles[0].as_array()
    mean = plan.copy()
    t_max = sigma_max / (1 + sigma_max)
    for level in range(T - 1, 0, -1):
        t = t_max * level / (T - 1)
        sigma = t / (1 - t)
        Y = np.clip(mean + sigma * rng.standard_normal((N, H, 2), dtype=np.float32), -1, 1)
        u = lo + (Y + 1) * 0.5 * (hi - lo)
        th = pose[2] + p.dt * np.cumsum(u[..., 1], axis=1)
        v = pose[3] + p.dt * np.cumsum(u[..., 0], axis=1)
        c, s = np.cos(th), np.sin(th)
        c_prev = np.concatenate([np.full((N, 1), np.cos(pose[2])), c[:, :-1]], 1)
        s_prev = np.concatenate([np.full((N, 1), np.sin(pose[2])), s[:, :-1]], 1)
        v_prev = np.concatenate([np.full((N, 1), pose[3]), v[:, :-1]], 1)
        x = pose[0] + p.dt * np.cumsum(v_prev * c_prev, axis=1)
        y = pose[1] + p.dt * np.cumsum(v_prev * s_prev, axis=1)
        d, d_th = tracks.lateral_and_heading(frames, x, y, c, s, xp=np)
        hit = collision.obb_overlap(x, y, c, s, p.length / 2, p.width / 2, obstacle, xp=np)
        r = (-p.w_lat * d - p.w_yaw * d_th**2 - p.w_v * (v - p.v_ref) ** 2 - p.w_col * hit).mean(axis=1)
        std = r.std()
        std = 1.0 if std < 1e-4 else std
        logits = (r - r.mean()) / std / 0.1
        w = np.exp(logits - logits.max())
        w /= w.sum()
        mean = np.einsum("n,nhu->hu", w, Y)
    return mean


def controller_latency(
    task, method, T, repeats, compiler_options=None, fresh_keys=False, impl: str = "threefry2x32"
) -> dict:
    """Median latency of the public per-step call ``ctrl(key, state, plan, T, schedule)``.

    Keys (of the PRNG implementation ``impl``) are split ahead of time (outside the
    timing), as a real-time loop would; with ``fresh_keys`` each call makes its key with
    ``jax.random.key(i, impl=impl)`` inside the timing.
    """
    ctrl = mpc.Controller(task, mpc.MPCConfig(horizon=H, sampler=method.config), compiler_options)
    state, plan = task.reset(), ctrl.initial_plan()
    if fresh_keys:
        counter = iter(range(10**6))
        return median_ms(
            lambda: jax.block_until_ready(
                ctrl(jax.random.key(next(counter), impl=impl), state, plan, T, method.schedule)[0]
            ),
            repeats,
        )
    keys = iter(list(jax.random.split(jax.random.key(0, impl=impl), repeats + 2)))
    return median_ms(lambda: jax.block_until_ready(ctrl(next(keys), state, plan, T, method.schedule)[0]), repeats)


def per_level_us(fn, repeats: int, levels: int = 16) -> float:
    """Median cost of ``fn(i)`` inside a compiled loop of ``levels`` iterations, per iteration (us)."""

    @functools.partial(jax.jit, compiler_options=mpc.step_compiler_options())
    def loop():
        return jax.lax.fori_loop(0, levels, lambda i, acc: acc + jnp.sum(fn(i)), jnp.float32(0.0))

    return median_ms(lambda: jax.block_until_ready(loop()), repeats)["median_ms"] * 1e3 / levels


def per_level_by_N(task, repeats: int, sizes=(10, 100, 400)) -> dict:
    """The public LP-MBD control step's cost of one level (us; the slope between ``T = 2`` and ``T = 30``) at
    each sample count ``N`` of ``sizes``."""
    out = {}
    for n in sizes:
        method = methods.lp_mbd(1.8, num_samples=n)
        low = controller_latency(task, method, 2, repeats)["median_ms"]
        high = controller_latency(task, method, 30, repeats)["median_ms"]
        out[n] = (high - low) * 1e3 / 28
    return out


def episode_reward(task, method, episodes: int, impl: str = "threefry2x32") -> dict:
    """Summed per-step reward of ``episodes`` S-track episodes (``T = 17``), keys of implementation ``impl``."""
    config = mpc.MPCConfig(horizon=H, sampler=method.config)
    run = jax.jit(
        jax.vmap(lambda k: mpc.run_episode(task, config, k, task.reset(), task.max_steps, 17, method.schedule))
    )
    ep = run(jax.random.split(jax.random.key(0, impl=impl), episodes))
    valid = np.asarray(ep.valid)
    rewards = [float(np.asarray(ep.metrics.reward)[i][valid[i]].sum()) for i in range(episodes)]
    collisions = [int(np.asarray(ep.metrics.collision)[i][valid[i]].sum()) for i in range(episodes)]
    return {
        "mean": float(np.mean(rewards)),
        "std": float(np.std(rewards)),
        "per_seed": rewards,
        "collisions": collisions,
    }


def noise_by_key_impl(task, sources: dict, repeats: int, episodes: int, known: dict) -> dict:
    """Control-step latency and episode reward of each noise source with keys of each implementation.

    ``sources`` maps a noise name to its method; ``known`` holds measurements already taken
    (``(source, impl) -> (latency, episode)``), which are reused instead of re-measured.
    """
    step, reward = {}, {}
    for source, method in sources.items():
        step[source], reward[source] = {}, {}
        for impl in noise.KEY_IMPLS:
            if (source, impl) in known:
                step[source][impl], reward[source][impl] = known[(source, impl)]
                continue
            step[source][impl] = controller_latency(task, method, 17, repeats, impl=impl)
            reward[source][impl] = episode_reward(task, method, episodes, impl=impl)
    counter_ms = step["counter"]["threefry2x32"]["median_ms"]
    jax_default_ms = step["jax"]["threefry2x32"]["median_ms"]
    return {
        "control_step_ms": step,
        "episode_reward_s_track": reward,
        "ratios": {
            "jax_over_counter": {i: step["jax"][i]["median_ms"] / counter_ms for i in noise.KEY_IMPLS},
            "jax_over_jax_threefry": {i: step["jax"][i]["median_ms"] / jax_default_ms for i in noise.KEY_IMPLS},
            "counter_over_counter_threefry": {i: step["counter"][i]["median_ms"] / counter_ms for i in noise.KEY_IMPLS},
        },
        "fastest_jax_impl": min(noise.KEY_IMPLS, key=lambda i: step["jax"][i]["median_ms"]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument(
        "--baseline", default=side_by_side.BASELINE, help="older commit timed side by side ('none': skip)"
    )
    parser.add_argument("--baseline-rounds", type=int, default=5, help="interleaved rounds of the side-by-side")
    args = parser.parse_args()
    side = None
    if args.baseline != "none":  # first, while nothing of this process runs beside the children
        side = side_by_side.compare("control-step", args.baseline, args.baseline_rounds, ["--repeats", "200"])

    task = vehicle.make_task("s")
    lp_counter = methods.lp_mbd(1.8, num_samples=N)
    lp_jax = methods.lp_mbd(1.8, num_samples=N, noise="jax")

    counter = controller_latency(task, lp_counter, 17, args.repeats)
    jax_noise = controller_latency(task, lp_jax, 17, args.repeats)
    xla_defaults = controller_latency(task, lp_counter, 17, args.repeats, compiler_options={})
    fresh_keys = controller_latency(task, lp_counter, 17, args.repeats, fresh_keys=True)
    rng = np.random.default_rng(0)
    pose = np.asarray(task.reset().pose)
    plan = np.zeros((H, 2), np.float32)
    numpy_t = median_ms(lambda: numpy_step(task, rng, pose, plan, 17, 1.8), max(10, args.repeats // 10))
    by_T = {T: controller_latency(task, lp_counter, T, args.repeats // 2)["median_ms"] for T in (5, 17, 30)}
    by_N = per_level_by_N(task, args.repeats // 2)

    state = task.reset()
    reward = task.plan_reward(state)
    words = noise.key_words(jax.random.key(0))
    U0 = jax.random.uniform(jax.random.key(1), (N, H, 2), minval=-1, maxval=1)
    breakdown = {
        "reward_us": per_level_us(lambda i: reward(U0 * (1.0 - 1e-3 * i)), args.repeats // 2),
        "counter_noise_us": per_level_us(lambda i: noise.counter_normal(words, i, (N, H, 2)), args.repeats // 2),
        "jax_noise_us": {
            impl: per_level_us(
                lambda i, impl=impl: noise.jax_normal(jax.random.key(0, impl=impl), i, (N, H, 2)), args.repeats // 2
            )
            for impl in noise.KEY_IMPLS
        },
        "empty_loop_us": per_level_us(lambda i: U0[0, 0, 0] * i, args.repeats // 2),
    }
    quality = {
        "counter": episode_reward(task, lp_counter, args.episodes),
        "jax": episode_reward(task, lp_jax, args.episodes),
    }
    by_impl = noise_by_key_impl(
        task,
        {"counter": lp_counter, "jax": lp_jax},
        args.repeats,
        args.episodes,
        known={
            ("counter", "threefry2x32"): (counter, quality["counter"]),
            ("jax", "threefry2x32"): (jax_noise, quality["jax"]),
        },
    )
    print(
        json.dumps(
            {
                "benchmark": "vehicle_mpc",
                "side_by_side": side,
                "problem": {"method": "lp", "T": 17, "sigma_max": 1.8, "N": N, "H": H, "track": "s"},
                "control_step_ms": {
                    "counter_noise": counter,
                    "jax_noise": jax_noise,
                    "numpy": numpy_t,
                    "counter_noise_xla_default_options": xla_defaults,
                    "counter_noise_key_made_each_call": fresh_keys,
                },
                "compiler_options": mpc.step_compiler_options(),
                "ratios": {
                    "numpy_over_jax_counter": numpy_t["median_ms"] / counter["median_ms"],
                    "jax_noise_over_counter": jax_noise["median_ms"] / counter["median_ms"],
                    "xla_default_options_over_ours": xla_defaults["median_ms"] / counter["median_ms"],
                    "key_made_each_call_over_presplit": fresh_keys["median_ms"] / counter["median_ms"],
                },
                "target_2ms_met": counter["median_ms"] <= 2.0,
                "noise_by_key_impl": by_impl,
                "latency_by_T_ms": by_T,
                "latency_linear_fit": linear_fit(list(by_T), list(by_T.values())),
                "per_level_us_by_N": by_N,
                "per_level_breakdown": breakdown | {"levels_per_step": 16},
                "episode_reward_s_track": quality,
                "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                "machine": {"backend": jax.default_backend(), "cpu_count": os.cpu_count(), "jax": jax.__version__},
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()

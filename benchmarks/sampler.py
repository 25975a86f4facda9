"""Benchmark: LP-MBD solve latency vs T, against a straightforward NumPy loop.

Problem: ``N=100`` samples, ``H=50`` steps, ``nu=2`` controls, a cheap analytic reward
(quadratic tracking of a fixed sequence). Prints one JSON object: median latency after
compile for each ``T`` in {5, 10, 20, 50, 100} for JAX (one compiled function for every
``T``) and NumPy, their ratio, and a linear fit of latency against ``T``.

    python benchmarks/sampler.py [--repeats 30]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys

sys.path.insert(0, os.path.dirname(__file__))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from common import linear_fit, median_ms  # noqa: E402

from alpmbd import LPSchedule, SamplerConfig, Solver  # noqa: E402

N, H, NU = 100, 50, 2
TS = (5, 10, 20, 50, 100)
TARGET = np.sin(np.linspace(0, 3, H * NU)).reshape(H, NU).astype(np.float32) * 0.5


def jax_reward(Y):
    return -jnp.sum((Y - TARGET) ** 2, axis=(1, 2))


def numpy_solve(rng: np.random.Generator, T: int, sigma_max: float, temperature: float) -> np.ndarray:
    """The same loop in plain NumPy: LP schedule, normalized softmax, clipping."""
    mean = np.zeros((H, NU), np.float32)
    t_max = sigma_max / (1 + sigma_max)
    for level in range(T - 1, 0, -1):
        t = t_max * level / (T - 1)
        sigma = t / (1 - t)
        Y = np.clip(mean + sigma * rng.standard_normal((N, H, NU), dtype=np.float32), -1, 1)
        r = -np.sum((Y - TARGET) ** 2, axis=(1, 2))
        std = r.std()
        std = 1.0 if std < 1e-4 else std
        logits = (r - r.mean()) / std / temperature
        w = np.exp(logits - logits.max())
        w /= w.sum()
        mean = np.einsum("n,nhu->hu", w, Y)
    return mean


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    args = parser.parse_args()

    config = SamplerConfig(num_samples=N, temperature=0.1)
    solver = Solver(jax_reward, config)
    schedule = LPSchedule(1.8)
    init = jnp.zeros((H, NU))
    rng = np.random.default_rng(0)
    rows = []
    for T in TS:
        key = jax.random.key(T)
        jax_t = median_ms(lambda k=key, T=T: jax.block_until_ready(solver(k, init, T, schedule)), args.repeats)
        np_t = median_ms(lambda T=T: numpy_solve(rng, T, 1.8, 0.1), max(5, args.repeats // 3))
        quality_jax = float(jax_reward(solver(key, init, T, schedule).mean[None])[0])
        quality_np = float(jax_reward(jnp.asarray(numpy_solve(rng, T, 1.8, 0.1))[None])[0])
        rows.append(
            {
                "T": T,
                "jax_median_ms": jax_t["median_ms"],
                "jax_p95_ms": jax_t["p95_ms"],
                "numpy_median_ms": np_t["median_ms"],
                "speedup_vs_numpy": np_t["median_ms"] / jax_t["median_ms"],
                "final_reward_jax": quality_jax,
                "final_reward_numpy": quality_np,
            }
        )
    fit = linear_fit([r["T"] for r in rows], [r["jax_median_ms"] for r in rows])
    print(
        json.dumps(
            {
                "benchmark": "sampler",
                "problem": {"N": N, "H": H, "nu": NU, "reward": "quadratic tracking", "method": "lp, sigma_max=1.8"},
                "compiles": solver.trace_count,
                "rows": rows,
                "jax_linear_fit": fit,
                "machine": {
                    "backend": jax.default_backend(),
                    "devices": len(jax.devices()),
                    "cpu_count": os.cpu_count(),
                    "python": platform.python_version(),
                    "jax": jax.__version__,
                },
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()

"""Your own reward, optimized with :class:`alpmbd.Solver` (LP-MBD and the other registered methods; the MBD
reference code's baselines, ``mppi-ref`` and ``cem-ref``, are left out, as from Table I's default columns).

A 2-D point moves for ``H`` steps with velocity controls ``u_h`` in ``[-1, 1]^2``
(``x_{h+1} = x_h + dt u_h``) from the origin; the reward asks it to end at a goal,
stay clear of a round obstacle on the straight line there, and move smoothly. The reward
is a batched JAX function ``(N, H, 2) -> (N,)``; the solver compiles once and takes ``T``
and the schedule as traced values.

    python examples/own_reward.py [--samples 256] [--T 60]
"""

from __future__ import annotations

import argparse

import jax
import jax.numpy as jnp

import alpmbd

H, DT = 30, 0.1
GOAL = jnp.asarray([2.0, 0.0])
OBSTACLE, RADIUS = jnp.asarray([1.0, 0.0]), 0.4


def positions(U: jax.Array) -> jax.Array:
    """Positions after each control: ``(N, H, 2) -> (N, H, 2)`` (m)."""
    return DT * jnp.cumsum(jnp.clip(U, -1.0, 1.0), axis=-2)


def reward(U: jax.Array) -> jax.Array:
    """``(N, H, 2) -> (N,)``: -distance to the goal at the end, -obstacle intrusion, -jerkiness."""
    x = positions(U)
    end = jnp.linalg.norm(x[:, -1] - GOAL, axis=-1)
    intrusion = jnp.maximum(RADIUS - jnp.linalg.norm(x - OBSTACLE, axis=-1), 0.0)
    jerk = jnp.sum(jnp.diff(U, axis=-2) ** 2, axis=(-2, -1))
    return -5.0 * end - 50.0 * jnp.sum(intrusion, axis=-1) - 0.1 * jerk


def main(argv: list[str] | None = None) -> dict:
    """Solve with every registered method at the same budget; prints a table, returns the rewards."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=256, help="samples per level N [256]")
    parser.add_argument("--T", type=int, default=60, help="noise levels (T - 1 iterations) [60]")
    args = parser.parse_args(argv)

    start = jnp.zeros((H, 2))
    start_reward = float(reward(start[None])[0])
    print(f"start (stand still): reward {start_reward:.3f}")
    results = {"start": start_reward}
    for name in alpmbd.methods.default_methods():
        spec = alpmbd.methods.get_spec(name)
        method = spec.build(num_samples=args.samples, temperature=0.1)
        solver = alpmbd.Solver(reward, method.config)  # compiles once per method
        result = solver(jax.random.key(0), start, T=args.T, schedule=method.schedule)
        x_end = positions(result.mean[None])[0, -1]
        clearance = float(jnp.min(jnp.linalg.norm(positions(result.mean[None])[0] - OBSTACLE, axis=-1)) - RADIUS)
        results[name] = float(result.info.final_reward)
        print(
            f"{spec.label:>7}: reward {results[name]:8.3f}, end ({float(x_end[0]):+.2f}, {float(x_end[1]):+.2f}) m, "
            f"obstacle clearance {clearance:+.2f} m"
        )
    return results


if __name__ == "__main__":
    main()

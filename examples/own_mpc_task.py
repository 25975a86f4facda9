"""Your own MPC task: a small class satisfying :class:`alpmbd.tasks.base.MPCTask`, driven by LP-MBD.

A 2-D point mass (double integrator, accelerations ``a = a_max u`` with ``u`` in
``[-1, 1]^2``) must reach a goal past a round obstacle and stop there. The task is a
frozen dataclass with ``control_dim``, ``reset``, ``step`` and ``plan_reward``; its state
and metrics are NamedTuples (pytrees), so :func:`alpmbd.mpc.run_episode` runs the whole
episode under one ``jit`` and :class:`alpmbd.mpc.Controller` gives the compiled
per-step controller.

    python examples/own_mpc_task.py [--samples 64] [--T 10] [--steps 60]
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp

import alpmbd
from alpmbd import mpc
from alpmbd.tasks.base import MPCTask


class State(NamedTuple):
    pos: jax.Array  # (2,) m
    vel: jax.Array  # (2,) m/s
    done: jax.Array  # bool: reached the goal (at rest)


class Metrics(NamedTuple):
    reward: jax.Array
    distance: jax.Array  # to the goal, m
    collision: jax.Array  # inside the obstacle


@dataclasses.dataclass(frozen=True)
class ReachTask:
    """Reach ``goal`` from the origin around an obstacle; reward ``-|p - goal| - 10 [collision] - 0.1 |v|^2``."""

    goal: tuple[float, float] = (3.0, 0.5)
    obstacle: tuple[float, float] = (1.5, 0.25)
    radius: float = 0.5
    a_max: float = 2.0
    dt: float = 0.1

    control_dim = 2

    def reset(self) -> State:
        return State(jnp.zeros(2), jnp.zeros(2), jnp.bool_(False))

    def _reward(self, pos, vel):
        distance = jnp.linalg.norm(pos - jnp.asarray(self.goal), axis=-1)
        collision = jnp.linalg.norm(pos - jnp.asarray(self.obstacle), axis=-1) < self.radius
        return -distance - 10.0 * collision - 0.1 * jnp.sum(vel**2, axis=-1), distance, collision

    def _rollout(self, state: State, U):  # (..., H, 2) -> positions and velocities after each control
        vel = state.vel + self.a_max * self.dt * jnp.cumsum(jnp.clip(U, -1.0, 1.0), axis=-2)
        return state.pos + self.dt * jnp.cumsum(vel, axis=-2), vel

    def step(self, state: State, u):
        pos, vel = (x[0] for x in self._rollout(state, u[None]))
        reward, distance, collision = self._reward(pos, vel)
        done = (distance < 0.1) & (jnp.linalg.norm(vel) < 0.2)
        new, metrics = State(pos, vel, done), Metrics(reward, distance, collision)
        # a finished episode stays as it is, with zero metrics
        keep = jax.tree_util.tree_map(lambda old, nw: jnp.where(state.done, old, nw), state, new)
        return keep, jax.tree_util.tree_map(lambda m: jnp.where(state.done, jnp.zeros_like(m), m), metrics)

    def plan_reward(self, state: State):
        def reward(U):  # (N, H, 2) -> (N,): mean per-step reward over the horizon
            return jnp.mean(self._reward(*self._rollout(state, U))[0], axis=-1)

        return reward


def main(argv: list[str] | None = None) -> dict:
    """Drive one episode with LP-MBD and compare it with standing still; returns the numbers."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=64, help="samples per level N [64]")
    parser.add_argument("--T", type=int, default=10, help="noise levels per solve [10]")
    parser.add_argument("--steps", type=int, default=60, help="control steps [60]")
    args = parser.parse_args(argv)

    task = ReachTask()
    print(f"ReachTask satisfies MPCTask: {isinstance(task, MPCTask)} (structural: no base class needed)")
    method = alpmbd.lp_mbd(sigma_max=1.0, num_samples=args.samples, temperature=0.1)
    config = mpc.MPCConfig(horizon=20, sampler=method.config)

    # the whole episode under one jit (vmap it over keys for seeds)
    episode = jax.jit(mpc.run_episode, static_argnums=(0, 1, 4))(
        task, config, jax.random.key(0), task.reset(), args.steps, args.T, method.schedule
    )
    final = jax.tree_util.tree_map(lambda x: x[int(episode.valid.sum()) - 1], episode.states)
    mpc_return = float(jnp.sum(episode.metrics.reward * episode.valid))
    still = float(task._reward(jnp.zeros(2), jnp.zeros(2))[0]) * args.steps
    print(
        f"LP-MBD (T={args.T}, N={args.samples}): return {mpc_return:.2f} over {int(episode.valid.sum())} steps, "
        f"final distance {float(jnp.linalg.norm(final.pos - jnp.asarray(task.goal))):.3f} m, "
        f"collisions {int(jnp.sum(episode.metrics.collision))}, reached goal {bool(final.done)}"
    )
    print(f"standing still: return {still:.2f}")

    # the same task on the per-step (real-time) path: one compiled control step
    controller = mpc.Controller(task, config)
    state, plan = task.reset(), controller.initial_plan()
    for t in range(5):
        u, plan, info = controller(jax.random.key(t), state, plan, args.T, method.schedule)
        state, metrics = task.step(state, u)
    x, y = (float(v) for v in state.pos)
    print(f"per-step controller: after 5 steps at ({x:.2f}, {y:.2f}) m, compiled {controller.trace_count}x")
    return {
        "return": mpc_return,
        "still_return": still,
        "final_distance": float(jnp.linalg.norm(final.pos - jnp.asarray(task.goal))),
        "collisions": int(jnp.sum(episode.metrics.collision)),
        "reached_goal": bool(final.done),
        "compiles": controller.trace_count,
    }


if __name__ == "__main__":
    main()

"""Your own task with a learned scheduler: a :class:`~alpmbd.tasks.base.SchedulableTask`, PPO, ALP-MBD.

A 2-D point mass (double integrator) must reach the origin and stop, from a random start.
Besides the MPC interface (``control_dim``, ``reset``, ``step``, ``plan_reward``) the task
gives the scheduler what it needs: ``observation(state)`` and its ``observation_scale``,
``random_start(key)`` for training episodes, and ``critic_features(state)`` (training-only
critic inputs). Then the library's own code does the rest: :class:`~alpmbd.adaptive.SchedulerEnv`
turns it into the scheduler's MDP (reward ``r - w_T T / T_max``), :mod:`alpmbd.adaptive.ppo`
trains a policy over ``(T, sigma_max)``, and :class:`~alpmbd.adaptive.AdaptiveController`
drives an episode with it (policy forward pass + LP-MBD solve in one compiled step).

    python examples/own_scheduled_task.py [--iterations 10] [--w-T 2.0] [--seed 0]

The one line ``register_task("park", ...)`` below also makes the task trainable from the CLI::

    alpmbd train --import examples/own_scheduled_task.py --task park --task-option max_steps=30
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import mpc, sampler
from alpmbd.adaptive import AdaptiveController, PolicyConfig, SchedulerEnv, SchedulerPolicy, ppo
from alpmbd.adaptive.spaces import ALPSpace
from alpmbd.tasks.base import SchedulableTask
from alpmbd.tasks.registry import register_task


class State(NamedTuple):
    pos: jax.Array  # (2,) m
    vel: jax.Array  # (2,) m/s
    t: jax.Array  # steps taken
    done: jax.Array


class Metrics(NamedTuple):
    reward: jax.Array
    distance: jax.Array  # to the goal (the origin), m


@dataclasses.dataclass(frozen=True)
class ParkTask:
    """Reach the origin and stop; reward ``-|p| - 0.2 |v|^2``; starts anywhere in ``[-2, 2]^2``."""

    a_max: float = 2.0
    dt: float = 0.1
    max_steps: int = 40

    control_dim = 2
    observation_scale = (2.0, 2.0, 2.0, 2.0)  # typical |p| (m) and |v| (m/s)

    def reset(self, pos=(2.0, -1.0)) -> State:
        return State(jnp.asarray(pos, jnp.float32), jnp.zeros(2), jnp.int32(0), jnp.bool_(False))

    def _rollout(self, state: State, U):  # (..., H, 2) -> positions, velocities after each control
        vel = state.vel + self.a_max * self.dt * jnp.cumsum(jnp.clip(U, -1.0, 1.0), axis=-2)
        return state.pos + self.dt * jnp.cumsum(vel, axis=-2), vel

    def _reward(self, pos, vel):
        return -jnp.linalg.norm(pos, axis=-1) - 0.2 * jnp.sum(vel**2, axis=-1)

    def step(self, state: State, u):
        pos, vel = (x[0] for x in self._rollout(state, u[None]))
        t = state.t + 1
        done = ((jnp.linalg.norm(pos) < 0.1) & (jnp.linalg.norm(vel) < 0.2)) | (t >= self.max_steps)
        new, metrics = State(pos, vel, t, done), Metrics(self._reward(pos, vel), jnp.linalg.norm(pos))
        keep = jax.tree_util.tree_map(lambda old, nw: jnp.where(state.done, old, nw), state, new)
        return keep, jax.tree_util.tree_map(lambda m: jnp.where(state.done, jnp.zeros_like(m), m), metrics)

    def plan_reward(self, state: State):
        return lambda U: jnp.mean(self._reward(*self._rollout(state, U)), axis=-1)

    # -- what the scheduler needs ----------------------------------------------------
    def observation(self, state: State):
        return jnp.concatenate([state.pos, state.vel])

    def random_start(self, key):
        return self.reset(jax.random.uniform(key, (2,), minval=-2.0, maxval=2.0))

    def critic_features(self, state: State):
        return (state.t / self.max_steps)[None].astype(jnp.float32)


register_task("park", ParkTask, options=ParkTask, description="a point mass parking at the origin", replace=True)


def main(argv: list[str] | None = None) -> dict:
    """Train a scheduler on :class:`ParkTask` and drive one episode with it; returns the numbers."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=10, help="PPO iterations [10]")
    parser.add_argument("--w-T", dest="w_T", type=float, default=2.0, help="compute-penalty weight [2.0]")
    parser.add_argument("--seed", type=int, default=0, help="training seed [0]")
    args = parser.parse_args(argv)

    task = ParkTask()
    print(f"ParkTask satisfies SchedulableTask: {isinstance(task, SchedulableTask)}")
    space = ALPSpace(T_min=2, T_max=8, sigma_init=1.0)
    mpc_config = mpc.MPCConfig(horizon=15, sampler=sampler.SamplerConfig(num_samples=32, temperature=0.1))
    env = SchedulerEnv(task, mpc_config, space, w_T=args.w_T)
    policy = SchedulerPolicy(space, PolicyConfig.for_task(task, hidden=(32, 32)))
    config = ppo.PPOConfig(
        num_envs=8,
        num_steps=16,
        iterations=args.iterations,
        minibatches=4,
        epochs=8,
        learning_rate=1e-2,
        seed=args.seed,
    )

    state = ppo.init_state(env, policy, config)
    evaluate = jax.jit(lambda p: ppo.evaluate_policy(env, policy, p, jax.random.PRNGKey(7), 8, 40))
    before = [float(x) for x in evaluate(state.params)]
    state = ppo.train(env, policy, config, state=state, progress=True, desc="train ParkTask")
    after = [float(x) for x in evaluate(state.params)]
    for label, (reward, task_reward, T) in (("untrained", before), ("trained", after)):
        print(
            f"{label:>9} scheduler: augmented reward/step {reward:.3f}, task reward/step {task_reward:.3f}, "
            f"mean T {T:.2f}"
        )

    controller = AdaptiveController(task, mpc_config, policy, state.params)  # most likely action per step
    s, plan, chosen = task.reset(), controller.initial_plan(), []
    for t in range(task.max_steps):
        u, plan, info = controller(jax.random.key(t), s, plan)
        s, _ = task.step(s, u)
        chosen.append((int(info.T), float(info.sigma_max)))
        if bool(s.done):
            break
    Ts = np.asarray([c[0] for c in chosen])
    print(
        f"ALP-MBD episode from (2, -1): {len(chosen)} steps, final distance {float(jnp.linalg.norm(s.pos)):.3f} m, "
        f"T from {Ts.min()} to {Ts.max()} (mean {Ts.mean():.2f}), sigma_max {chosen[0][1]:.2f} at the start"
    )
    return {"before": before, "after": after, "final_distance": float(jnp.linalg.norm(s.pos)), "T": Ts.tolist()}


if __name__ == "__main__":
    main()

"""A Table I task on the ``mujoco`` backend: reset in JAX (the Brax environments' own draws), scored by the C engine.

:class:`MujocoTask` is an :class:`~alpmbd.tasks.base.OpenLoopTask` like
:class:`~alpmbd.tasks.brax_tasks.BraxTask`; its states are :class:`MujocoState` (positions
and velocities), its rollouts and rewards are its
:class:`~alpmbd.tasks.mujoco_rollout.Engine`'s (MuJoCo's C engine, called from JAX with
``jax.pure_callback``). Build one with :func:`alpmbd.tasks.mujoco_rollout.make_mujoco_task`
(or ``make_task(name, backend="mujoco")``).
"""

from __future__ import annotations

import dataclasses
import types
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd.tasks.physics import specs

Array = jax.Array

BACKEND = "mujoco"
"""The backend name of the C engine in :data:`~alpmbd.tasks.physics.specs.BACKENDS`."""


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class MujocoState:
    """A state of the ``mujoco`` backend: positions ``q`` ``(nq,)`` and velocities ``qd`` ``(nv,)`` (a JAX pytree)."""

    q: Array
    qd: Array


def reset_state(name: str, init_q: Array, nv: int, key: Array) -> MujocoState:
    """The reset state of task ``name`` drawn with ``key``: the same draws as its Brax environment's ``reset``.

    ``init_q`` is the model's ``qpos0`` ``(nq,)``; ``nv`` the velocity size. The draw is the
    :attr:`~alpmbd.tasks.physics.specs.MujocoSpec.reset` of the task's spec.
    """
    q, qd = specs.get_mujoco_spec(name).reset(init_q, nv, key)
    return MujocoState(q, qd)


@dataclasses.dataclass(frozen=True, eq=False)
class MujocoTask:
    """A Table I task on the ``mujoco`` backend, with the interface of :class:`~alpmbd.tasks.brax_tasks.BraxTask`.

    Attributes:
      name: task name.
      engine: its :class:`~alpmbd.tasks.mujoco_rollout.Engine`.
      temperature: normalized-softmax temperature of the MBD methods and MPPI on this task.
      label: display name.
      backend: ``"mujoco"``.
    """

    name: str
    engine: Any
    temperature: float
    label: str
    backend: str = BACKEND

    @property
    def nu(self) -> int:
        """Action dimension."""
        return self.engine.nu

    @property
    def dt(self) -> float:
        """Seconds of simulated time per action."""
        return self.engine.physics.dt

    def reset(self, key: Array) -> MujocoState:
        """The reset state drawn with ``key`` (pure JAX; the Brax environment's distribution).

        Quaternions of free and ball joints are normalized, as Brax's ``pipeline_init`` does.
        """
        import mujoco

        init_q = jnp.asarray(self.engine.physics.init_q, jnp.float32)
        state = reset_state(self.name, init_q, self.engine.nv, key)
        model, q = self.engine.model, state.q
        for j in range(model.njnt):
            offset = {int(mujoco.mjtJoint.mjJNT_FREE): 3, int(mujoco.mjtJoint.mjJNT_BALL): 0}.get(
                int(model.jnt_type[j])
            )
            if offset is not None:
                a = int(model.jnt_qposadr[j]) + offset
                q = q.at[a : a + 4].set(q[a : a + 4] / jnp.linalg.norm(q[a : a + 4]))
        return MujocoState(q, state.qd)

    def state_floats(self) -> int:
        """Floats in one state (``nq + nv``)."""
        return self.engine.nq + self.engine.nv

    def rollout(self, state0: MujocoState, U: Array, keep_states: bool = False) -> tuple:
        """Roll ``U`` ``(H, nu)`` out from ``state0``: ``(rewards (H,), finite)``, with ``keep_states`` also the states.

        The states after each action are a :class:`MujocoState` of ``(H, nq)`` / ``(H, nv)``.
        """
        if not keep_states:
            rewards = self.engine.rewards(state0.q, state0.qd, U[None])[0]
            return rewards, jnp.all(jnp.isfinite(rewards))
        H = U.shape[0]
        out = (
            jax.ShapeDtypeStruct((H,), jnp.float32),
            jax.ShapeDtypeStruct((), jnp.bool_),
            jax.ShapeDtypeStruct((H, self.engine.nq), jnp.float32),
            jax.ShapeDtypeStruct((H, self.engine.nv), jnp.float32),
        )

        def host(q0, qd0, U):
            tr = self.engine.rollout(np.asarray(q0), np.asarray(qd0), np.asarray(U)[None], keep_states=True)
            f32 = lambda a: np.asarray(a[0], np.float32)  # noqa: E731
            return f32(tr.rewards), np.bool_(tr.finite[0]), f32(tr.qpos), f32(tr.qvel)

        rewards, ok, q, qd = jax.pure_callback(host, out, state0.q, state0.qd, U, vmap_method="sequential")
        return rewards, ok, MujocoState(q, qd)

    def score(self, state0: MujocoState, U: Array) -> Array:
        """Mean per-step reward of ``U`` ``(H, nu)`` from ``state0``; NaN for a non-finite rollout."""
        rewards, _ = self.rollout(state0, U)
        return rewards.mean()

    def reward_fn(self, state0: MujocoState, mesh: Any = None) -> Callable[[Array], Array]:
        """Batched reward ``Y (N, H, nu) -> (N,)`` from ``state0``; NaN for non-finite rollouts.

        ``mesh`` is accepted for the interface and not used: the C engine's threads, not
        JAX devices, parallelize the batch.
        """
        del mesh

        def batched(Y: Array) -> Array:
            return self.engine.rewards(state0.q, state0.qd, Y).mean(axis=1)

        return batched

    def render_html(self, state0: MujocoState, states: MujocoState) -> str:
        """Brax's HTML viewer of ``state0`` followed by ``states`` (``(H, ...)``), posed by MuJoCo's kinematics.

        The body poses are ``mj_kinematics`` of each frame's positions (the links of Brax's
        model are the same bodies); like every Brax render, the page loads its viewer script
        from a CDN.
        """
        import mujoco
        from brax import base
        from brax.io import html

        model = self.engine.model
        data = mujoco.MjData(model)
        frames = []
        for q in np.concatenate([np.asarray(state0.q)[None], np.asarray(states.q)]):
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            x = base.Transform(pos=np.array(data.xpos[1:], np.float32), rot=np.array(data.xquat[1:], np.float32))
            frames.append(types.SimpleNamespace(x=x))
        env = specs.get_task_spec(self.name).make_env("mjx")
        return html.render(env.sys.tree_replace({"opt.timestep": self.dt}), frames)

"""The ``mujoco`` backend's reset distributions: the same draws as each task's Brax environment's ``reset`` (JAX).

A reset is a :data:`ResetFn` ``reset(init_q, nv, key) -> (q, qd)``: positions ``(nq,)`` and
velocities ``(nv,)`` drawn with ``key`` around ``init_q`` (Brax's ``init_q``, float32); pure
JAX, so it runs under ``jit``. Quaternions are normalized afterwards by the task
(:meth:`alpmbd.tasks.physics.mujoco_task.MujocoTask.reset`), as Brax's ``pipeline_init`` does.
A task names its reset in its :class:`~alpmbd.tasks.physics.specs.MujocoSpec`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import jax
import jax.numpy as jnp

from alpmbd import validation

Array = jax.Array
ResetFn = Callable[[Array, int, Array], tuple[Array, Array]]
"""``reset(init_q (nq,), nv, key) -> (q (nq,), qd (nv,))``."""


def _uniform(key: Array, n: int, half_width: float) -> Array:
    return jax.random.uniform(key, (n,), minval=-half_width, maxval=half_width)


@dataclasses.dataclass(frozen=True)
class NoisyReset:
    """``init_q`` plus uniform noise on ``q``, and uniform or normal noise as ``qd``.

    ``NoisyReset(5e-3, 5e-3)`` is our ``TorsoEnv``'s (hopper, walker2d);
    ``NoisyReset(0.1, 0.1, qd_normal=True)`` Brax's ant's and halfcheetah's.

    Attributes:
      q_noise: half-width of the uniform noise added to ``init_q`` (> 0).
      qd_noise: half-width of the uniform ``qd``, or its standard deviation with ``qd_normal`` (> 0).
      qd_normal: draw ``qd`` from a normal distribution instead of a uniform one.
    """

    q_noise: float
    qd_noise: float
    qd_normal: bool = False

    def __post_init__(self) -> None:
        validation.check_positive("q_noise", self.q_noise)
        validation.check_positive("qd_noise", self.qd_noise)

    def __call__(self, init_q: Array, nv: int, key: Array) -> tuple[Array, Array]:
        """``(q, qd)`` drawn with ``key``, as the Brax environment's ``reset`` draws them."""
        _, k1, k2 = jax.random.split(key, 3)
        q = init_q + _uniform(k1, init_q.shape[0], self.q_noise)
        qd = self.qd_noise * jax.random.normal(k2, (nv,)) if self.qd_normal else _uniform(k2, nv, self.qd_noise)
        return q, qd


def reacher_reset(init_q: Array, nv: int, key: Array) -> tuple[Array, Array]:
    """Brax's reacher: arm noise, and a target uniform in angle and in radius up to 0.2 m (``q[2:]``, at rest)."""
    rng, k1, k2 = jax.random.split(key, 3)
    q = init_q + _uniform(k1, init_q.shape[0], 0.1)
    qd = _uniform(k2, nv, 0.005)
    _, r1, r2 = jax.random.split(rng, 3)  # Brax's Reacher._random_target
    dist = 0.2 * jax.random.uniform(r1)
    ang = jnp.pi * 2.0 * jax.random.uniform(r2)
    target = jnp.array([dist * jnp.cos(ang), dist * jnp.sin(ang)])
    return q.at[2:].set(target), qd.at[2:].set(0)


def pusher_reset(init_q: Array, nv: int, key: Array) -> tuple[Array, Array]:
    """Brax's pusher: the object's ``q[-4:-2]`` drawn at least 0.17 m from 0, the goal's ``q[-2:]`` 0, both at rest."""
    rng, k1, k2 = jax.random.split(key, 3)
    cylinder = jnp.concatenate(
        [
            jax.random.uniform(rng, (1,), minval=-0.3, maxval=-1e-6),
            jax.random.uniform(k1, (1,), minval=-0.2, maxval=0.2),
        ]
    )
    norm = jnp.sqrt(jnp.sum(cylinder**2))  # Brax's safe_norm, away from 0 here
    cylinder = cylinder * jnp.where(norm < 0.17, 0.17 / norm, 1.0)
    q = init_q.at[-4:].set(jnp.concatenate([cylinder, jnp.zeros(2)]))
    qd = _uniform(k2, nv, 0.005).at[-4:].set(0.0)
    return q, qd

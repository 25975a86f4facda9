"""Brax open-loop trajectory optimization tasks (paper Table I): :class:`BraxTask`, :func:`make_task`, memory.

An *open-loop problem* is one reset state (fixed by the seed) and a sequence of ``H``
actions in ``[-1, 1]``; its score is the mean per-step reward of the ``H`` steps that
follow the reset. Episode termination (``done``) is ignored, as in the MBD reference.
Both task classes, :class:`BraxTask` (Brax's pipelines) and
:class:`~alpmbd.tasks.mujoco_rollout.MujocoTask` (MuJoCo's C engine), are
:class:`~alpmbd.tasks.base.OpenLoopTask`; :func:`make_task` builds either from the task's spec.

The tasks are the specs of :data:`TASK_SPECS` (:mod:`alpmbd.tasks.physics.specs`, re-exported
here with :class:`BraxTaskSpec`, :func:`register_task_spec`, :func:`get_task_spec`, ``TABLE_TASKS``
and ``TASKS``); a new task is one spec and one :func:`register_task_spec` call. The Brax
environments are :mod:`alpmbd.tasks.physics.brax_envs` (:class:`TorsoEnv`, :class:`Hopper`,
:class:`Walker2d` and :func:`torso_reward` are re-exported here).

Rollouts are ``vmap``-ped over samples, and :func:`sample_mesh` + :meth:`BraxTask.reward_fn`
shard the sample axis over devices with :func:`jax.shard_map` (each device rolls out
its slice of the samples; the reset state is replicated). On a CPU, several host devices
need ``XLA_FLAGS=--xla_force_host_platform_device_count=K`` set *before* JAX initializes;
this module never sets it (``alpmbd table1 --devices K`` and
:func:`alpmbd.devices.host_device_flags` do).

Brax is imported on first use (building an environment, or the names :class:`TorsoEnv`,
:class:`Hopper`, :class:`Walker2d`), not with this module: reading the registry is cheap.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import jax
import jax.numpy as jnp
from jax.sharding import Mesh
from jax.sharding import PartitionSpec as P

from alpmbd import validation
from alpmbd.devices import SAMPLE_AXIS, available_bytes, sample_mesh
from alpmbd.tasks import mujoco_rollout
from alpmbd.tasks.base import OpenLoopTask
from alpmbd.tasks.physics import brax_envs, specs
from alpmbd.tasks.physics.brax_envs import torso_reward
from alpmbd.tasks.physics.specs import (
    BACKENDS,
    TASK_SPECS,
    BraxTaskSpec,
    MujocoSpec,
    get_task_spec,
    register_task_spec,
    table_tasks,
    task_names,
    unregister_task_spec,
)

if TYPE_CHECKING:  # annotations only: Brax itself is imported on first use
    from brax import base as brax_base
    from brax.envs.base import PipelineEnv, State

__all__ = [
    "BACKENDS", "FLOAT_BYTES", "ROLLOUT_STATE_COPIES", "SAMPLE_AXIS", "TABLE_TASKS", "TASKS", "TASK_SPECS",
    "BraxTask", "BraxTaskSpec", "MujocoSpec", "OpenLoopTask", "available_bytes", "check_memory", "estimate_solve_bytes",
    "get_task_spec", "make_task", "problem_keys", "register_task_spec", "sample_mesh", "table_tasks",
    "task_names", "torso_reward", "unregister_task_spec",
]  # fmt: skip

Array = jax.Array
RewardFn = Callable[[Array], Array]

FLOAT_BYTES = 4
ROLLOUT_STATE_COPIES = 24
"""Upper bound on live copies of one sample's Brax state during a rollout (memory estimate).

Calibrated with XLA's ``memory_analysis`` of the compiled solve (``docs/brax.md``)."""

TABLE_TASKS: tuple[str, ...]
"""Task names in Table I's row order: the paper's six, then registered tasks (read from the registry)."""
TASKS: tuple[str, ...]
"""Task names in alphabetical order (the CLI's choices and error messages; read from the registry)."""


def __getattr__(name: str) -> Any:  # the registry's names, and the Brax subclasses without importing Brax
    if name in ("TABLE_TASKS", "TASKS"):
        return getattr(specs, name)
    if name in ("TorsoEnv", "Hopper", "Walker2d"):
        return brax_envs.env_classes()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _state_floats(tree: Any) -> int:
    return int(sum(math.prod(x.shape) for x in jax.tree_util.tree_leaves(tree)))


@dataclasses.dataclass(frozen=True, eq=False)
class BraxTask:
    """A built Table I task (:func:`make_task`): a Brax env on its backend, and its temperature.

    Attributes:
      name: task name (a key of :data:`TASK_SPECS`).
      backend: Brax physics pipeline.
      env: the Brax ``PipelineEnv``.
      temperature: normalized-softmax temperature of the MBD methods and MPPI on this task.
    """

    name: str
    backend: str
    env: PipelineEnv
    temperature: float

    @property
    def label(self) -> str:
        """Display name in tables and plots (:attr:`BraxTaskSpec.label`)."""
        return TASK_SPECS[self.name].label

    @property
    def nu(self) -> int:
        """Action dimension."""
        return int(self.env.action_size)

    @property
    def dt(self) -> float:
        """Seconds of simulated time per action."""
        return float(self.env.dt)

    def reset(self, key: Array) -> State:
        """The reset state drawn with ``key`` (pure; jit it to reuse)."""
        return self.env.reset(key)

    def state_floats(self) -> int:
        """Floats in one env state (pipeline state, observation, reward, ...); no compile."""
        return _state_floats(jax.eval_shape(self.env.reset, jax.random.key(0)))

    def rollout(self, state0: State, U: Array, keep_states: bool = False) -> tuple:
        """Roll ``U`` ``(H, nu)`` out from ``state0``.

        Returns:
          ``(rewards (H,), finite)``: the reward after each action, and whether every
          state (``q``, ``qd``) and reward along the way was finite; with ``keep_states``
          also the pipeline states after each action, stacked ``(H, ...)`` (for renders).
        """

        def step(carry, u):
            state, ok = carry
            state = self.env.step(state, u)
            ps = state.pipeline_state
            ok = ok & jnp.all(jnp.isfinite(ps.q)) & jnp.all(jnp.isfinite(ps.qd)) & jnp.isfinite(state.reward)
            return (state, ok), ((state.reward, ps) if keep_states else state.reward)

        (_, ok), out = jax.lax.scan(step, (state0, jnp.bool_(True)), U)
        if keep_states:
            return out[0], ok, out[1]
        return out, ok

    def score(self, state0: State, U: Array) -> Array:
        """Mean per-step reward of ``U`` ``(H, nu)`` from ``state0``; NaN for a non-finite rollout."""
        rewards, ok = self.rollout(state0, U)
        return jnp.where(ok, rewards.mean(), jnp.nan)

    def reward_fn(self, state0: State, mesh: Mesh | None = None) -> RewardFn:
        """Batched reward ``Y (N, H, nu) -> (N,)`` of the open-loop problem from ``state0``.

        The sample axis is sharded over ``mesh`` (axis :data:`SAMPLE_AXIS`) with
        :func:`jax.shard_map`; ``N`` need not divide evenly: the batch is padded with
        copies of its last row up to a multiple of the device count and cut back.
        Non-finite rollouts score NaN (the sampler gives them zero weight). The batched
        rollout is one ``jax.jit`` per task and mesh, so tracing it is cached across solves.
        """
        scores = self._batched_scores(mesh)
        k = 1 if mesh is None else mesh.shape[SAMPLE_AXIS]

        def batched(Y: Array) -> Array:
            n = Y.shape[0]
            pad = (-n) % k
            if pad:
                Y = jnp.concatenate([Y, jnp.repeat(Y[-1:], pad, axis=0)], axis=0)
            return scores(state0, Y)[:n]

        return batched

    def _batched_scores(self, mesh: Mesh | None) -> Callable[[State, Array], Array]:
        cache = self.__dict__.setdefault("_scores_cache", {})
        if mesh not in cache:

            def local(s0: State, Y: Array) -> Array:
                return jax.vmap(lambda U: self.score(s0, U))(Y)

            if mesh is None:
                cache[mesh] = jax.jit(local)
            else:
                specs = {"in_specs": (P(), P(SAMPLE_AXIS)), "out_specs": P(SAMPLE_AXIS)}
                cache[mesh] = jax.jit(jax.shard_map(local, mesh=mesh, check_vma=False, **specs))
        return cache[mesh]

    def render_html(self, state0: State, states: brax_base.State) -> str:
        """Brax's HTML viewer (``brax.io.html``) of ``state0`` followed by ``states`` (stacked, ``(H, ...)``).

        ``states`` are the pipeline states of :meth:`rollout` with ``keep_states=True``.
        The page loads Brax's viewer script from a CDN, so viewing it needs a network.
        """
        from brax.io import html

        states = jax.device_get(states)
        frames = [jax.device_get(state0.pipeline_state)]
        frames += [jax.tree_util.tree_map(lambda x, i=i: x[i], states) for i in range(len(states.q))]
        return html.render(self.env.sys.tree_replace({"opt.timestep": self.env.dt}), frames)


def make_task(name: str, backend: str | None = None, threads: int | None = None) -> OpenLoopTask:
    """Build a Table I task by name (a key of :data:`TASK_SPECS`); ``backend`` overrides the spec's.

    Returns a :class:`BraxTask`, or for ``backend="mujoco"`` a
    :class:`~alpmbd.tasks.mujoco_rollout.MujocoTask` on ``threads`` threads (default: every
    usable core; ignored by the Brax backends); both are :class:`~alpmbd.tasks.base.OpenLoopTask`.

    Raises:
      InputError: for an unknown task or backend, or (``mujoco``) a task without a
        :class:`MujocoSpec` or a bad thread count.
    """
    spec = get_task_spec(name)
    backend = spec.backend if backend is None else backend
    validation.check_choice("backend", backend, BACKENDS)
    if backend == "mujoco":
        return mujoco_rollout.make_mujoco_task(name, spec.temperature, spec.label, threads)
    return BraxTask(name=name, backend=backend, env=spec.make_env(backend), temperature=spec.temperature)


def problem_keys(seed: int) -> tuple[Array, Array]:
    """``(reset_key, solve_key)`` of seed ``seed``: the reset state and the sampler's noise."""
    reset_key, solve_key = jax.random.split(jax.random.key(int(seed)))
    return reset_key, solve_key


def estimate_solve_bytes(task: OpenLoopTask, num_samples: int, horizon: int, history: int) -> int:
    """Upper estimate of the memory of one solve, in bytes (all devices together).

    ``4 * [N * (ROLLOUT_STATE_COPIES * S + 2 H) + N H nu (6 + C) + C N * 3]`` with ``S``
    the floats of one env state, ``C`` the recorded history levels: per sample, the
    rollout's live states and its rewards; the sampler's noise, samples and their
    temporaries, and the history of samples, rewards and weights. On ``mujoco`` the
    rollout's states are the C engine's float64 host buffers, at most
    :data:`~alpmbd.tasks.mujoco_rollout.BUFFER_BYTES` per call (one rollout if larger).
    """
    S = task.state_floats()
    N, H, C, nu = int(num_samples), int(horizon), int(history), task.nu
    if task.backend == "mujoco":  # states live in the C engine's host buffers, bounded per call
        sampler = N * (2 * S + 2 * H) + N * H * nu * (6 + C) + 3 * C * N
        per_rollout = task.engine.bytes_per_rollout(H)
        return FLOAT_BYTES * sampler + min(N * per_rollout, max(per_rollout, mujoco_rollout.BUFFER_BYTES))
    floats = N * (ROLLOUT_STATE_COPIES * S + 2 * H) + N * H * nu * (6 + C) + 3 * C * N
    return FLOAT_BYTES * floats


def check_memory(task: OpenLoopTask, num_samples: int, horizon: int, history: int, mesh: Mesh) -> int:
    """Raise :class:`~alpmbd.validation.InputError` when :func:`estimate_solve_bytes` exceeds the memory.

    Returns the estimate in bytes.
    """
    need = estimate_solve_bytes(task, num_samples, horizon, history)
    have = available_bytes(mesh)
    if have is not None and need > have:
        raise validation.InputError(
            f"the budget N={num_samples}, H={horizon} on {task.name} needs about {need / 2**30:.1f} GiB "
            f"but only {have / 2**30:.1f} GiB is available; lower the number of samples or the horizon."
        )
    return need

"""MuJoCo's C engine as the ``mujoco`` backend of the Table I tasks, called from JAX with ``pure_callback``.

The physics of task ``name`` on ``mujoco`` is the MuJoCo model Brax builds for its ``mjx``
backend, run by MuJoCo's C engine instead of MJX (:mod:`alpmbd.tasks.physics.mujoco_model`:
:class:`Physics`, :func:`physics_of`, :func:`load_model`). So ``mujoco`` (C, float64, CPU
threads) and ``mjx`` (JAX, float32, any device) are one physics, and the control period
``timestep x n_frames`` is the one each task has on its default backend.
A rollout is non-finite, and scores NaN, when a state or reward is NaN or infinite, or when
MuJoCo stopped it as diverged (a bad value, NaN or above ``1e10``: ``mujoco.rollout`` then
repeats the last state, and the rollout's clock does not reach its end).

Rollouts run on a persistent :class:`mujoco.rollout.Rollout` thread pool (one per thread
count, shared by the tasks) with one ``MjData`` per thread. Each rollout is independent and
starts from its own initial state with a zero warm start, so the results are the same bit for
bit for every thread count and batch order.

Per-step rewards are computed from the returned trajectories with the Brax tasks' formulas
(:mod:`alpmbd.tasks.physics.rewards`); the reset and the task's interface are
:mod:`alpmbd.tasks.physics.mujoco_task` (:class:`MujocoTask`, :class:`MujocoState`). What a
task needs on this backend is its spec's :class:`~alpmbd.tasks.physics.specs.MujocoSpec`.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import threading
from collections.abc import Mapping
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import validation
from alpmbd.tasks.physics import specs
from alpmbd.tasks.physics.mujoco_model import Physics, load_model, physics_of
from alpmbd.tasks.physics.mujoco_task import BACKEND, MujocoState, MujocoTask, reset_state
from alpmbd.tasks.physics.rewards import REWARD_KINDS, SENSORS, RewardSpec

__all__ = [
    "BACKEND", "BUFFER_BYTES", "REWARD_KINDS", "SENSORS", "Engine", "MujocoState", "MujocoTask", "Physics",
    "RewardSpec", "Trajectories", "check_threads", "load_model", "make_engine", "make_mujoco_task", "physics_of",
    "reset_state", "thread_pool", "usable_cores",
]  # fmt: skip

Array = jax.Array

BUFFER_BYTES = 64 * 2**20
"""Most bytes of host trajectory buffers one rollout call holds; larger batches run in chunks."""

_POOL_LOCK = threading.Lock()


def __getattr__(name: str) -> Any:  # ASSETS, read from the registry at each access
    if name == "ASSETS":
        return {n: s.mujoco.asset for n, s in specs.TASK_SPECS.items() if s.mujoco is not None}
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


ASSETS: Mapping[str, str]
"""Brax's MJCF asset of each task with a ``mujoco`` backend (under ``brax/envs/assets``), from the registry."""


def usable_cores() -> int:
    """CPU cores this process may run on (the largest thread count accepted)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def check_threads(threads: int) -> None:
    """Refuse (one sentence) a thread count below 1 or above :func:`usable_cores`."""
    cores = usable_cores()
    validation.check_int_at_least("threads", threads, 1)
    if int(threads) > cores:
        raise validation.InputError(f"threads must be an integer in [1, {cores}] (the usable cores), got {threads}.")


@functools.cache
def thread_pool(threads: int) -> Any:
    """The persistent :class:`mujoco.rollout.Rollout` pool of ``threads`` threads (one per count, per process)."""
    from mujoco import rollout

    return rollout.Rollout(nthread=int(threads))


@dataclasses.dataclass(frozen=True)
class Trajectories:
    """What :meth:`Engine.rollout` returns for ``N`` rollouts of ``H`` actions.

    Attributes:
      rewards: ``(N, H)`` float64 per-step rewards (NaN rows where not finite).
      finite: ``(N,)`` whether every state and reward along the rollout was finite.
      qpos: ``(N, H, nq)`` positions after each action (None unless asked for).
      qvel: ``(N, H, nv)`` velocities after each action (None unless asked for).
    """

    rewards: np.ndarray
    finite: np.ndarray
    qpos: np.ndarray | None = None
    qvel: np.ndarray | None = None


@dataclasses.dataclass(frozen=True, eq=False)
class Engine:
    """One task's MuJoCo model on a persistent thread pool, with one ``MjData`` per thread.

    Build with :func:`make_engine`. :meth:`rollout` is the host-side call (NumPy in and
    out); :meth:`rewards` is the same from JAX (``pure_callback``), usable under ``jit``,
    inside the sampler's loop.

    Attributes:
      physics: the task's settings.
      model: the compiled ``MjModel`` (with the reward's sensors).
      threads: threads of the pool.
      datas: one ``MjData`` per thread.
    """

    physics: Physics
    model: Any
    threads: int
    datas: tuple[Any, ...]

    @property
    def nq(self) -> int:
        """Position coordinates."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Velocity coordinates."""
        return int(self.model.nv)

    @property
    def nu(self) -> int:
        """Action dimension."""
        return int(self.model.nu)

    @functools.cached_property
    def _layout(self) -> dict:
        import mujoco

        spec = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
        nstate = int(mujoco.mj_stateSize(self.model, spec))
        data = mujoco.MjData(self.model)
        template = np.empty(nstate)
        mujoco.mj_getState(self.model, data, template, spec)
        sensors, start = {}, 0
        for label, _, _ in REWARD_KINDS[self.physics.reward.kind].sensors:
            sensors[label] = slice(start, start + 3)
            start += 3
        adr = int(self.model.sensor_adr[self.model.nsensor - len(sensors)])  # ours are the last sensors
        sensors = {k: slice(v.start + adr, v.stop + adr) for k, v in sensors.items()}
        ctrl = np.asarray(self.model.actuator_ctrlrange, np.float64)
        return {"nstate": nstate, "template": template, "sensors": sensors, "ctrlrange": ctrl}

    def bytes_per_rollout(self, horizon: int) -> int:
        """Bytes of host buffers (controls, states, sensors; float64) of one rollout of ``horizon`` actions."""
        steps = int(horizon) * self.physics.n_frames
        return 8 * steps * (self.nu + self._layout["nstate"] + int(self.model.nsensordata))

    def initial_states(self, q0: np.ndarray, qd0: np.ndarray, n: int) -> np.ndarray:
        """``(n, nstate)`` full physics states at time 0 with positions ``q0`` and velocities ``qd0``."""
        state = np.array(self._layout["template"], np.float64)
        state[0] = 0.0
        state[1 : 1 + self.nq] = q0
        state[1 + self.nq : 1 + self.nq + self.nv] = qd0
        return np.tile(state, (n, 1))

    def controls(self, U: np.ndarray) -> np.ndarray:
        """MuJoCo controls of actions ``U`` ``(N, H, nu)`` in ``[-1, 1]`` (scaled to the control range where the
        task's :attr:`Physics.scale_controls` says so, as pusher)."""
        U = np.asarray(U, np.float64)
        if self.physics.scale_controls:
            lo, hi = self._layout["ctrlrange"][:, 0], self._layout["ctrlrange"][:, 1]
            U = (U + 1.0) * (hi - lo) * 0.5 + lo
        return U

    def rollout(self, q0: np.ndarray, qd0: np.ndarray, U: np.ndarray, keep_states: bool = False) -> Trajectories:
        """Roll the actions ``U`` ``(N, H, nu)`` out from ``q0`` ``(nq,)``, ``qd0`` ``(nv,)``; per-step rewards.

        Each action is held for ``n_frames`` physics steps; the batch runs in chunks of at
        most :data:`BUFFER_BYTES` of host buffers on the thread pool.
        """
        U = np.asarray(U, np.float64)
        if U.ndim != 3 or U.shape[2] != self.nu:
            raise validation.InputError(f"actions must have shape (N, H, {self.nu}), got {U.shape}.")
        N, H = U.shape[:2]
        chunk = max(1, BUFFER_BYTES // self.bytes_per_rollout(H))
        parts = [self._rollout_chunk(q0, qd0, U[i : i + chunk], keep_states) for i in range(0, N, chunk)]
        if len(parts) == 1:
            return parts[0]
        fields = ("rewards", "finite", "qpos", "qvel")
        joined = [
            None if getattr(parts[0], f) is None else np.concatenate([getattr(p, f) for p in parts]) for f in fields
        ]
        return Trajectories(*joined)

    def _rollout_chunk(self, q0: np.ndarray, qd0: np.ndarray, U: np.ndarray, keep_states: bool) -> Trajectories:
        n, H, nu = U.shape
        nf = self.physics.n_frames
        ctrl = np.repeat(self.controls(U), nf, axis=1)  # (n, H nf, nu): each action held for n_frames steps
        state0 = self.initial_states(np.asarray(q0, np.float64), np.asarray(qd0, np.float64), n)
        with _POOL_LOCK:  # the pools are shared by the tasks: one rollout call at a time per process
            states, sensordata = thread_pool(self.threads).rollout(
                self.model, list(self.datas), state0, ctrl, initial_warmstart=np.zeros((n, self.nv))
            )
        # sensordata[:, j] is computed from the state after j physics steps (mj_step computes the sensors
        # before it integrates): index 0 is the reset state, (k + 1) nf - 1 the start of action k's last
        # physics step, which is where Brax's mjx pipeline reads its body positions (data.xpos of mjx.step)
        index = np.concatenate([[0], np.arange(1, H + 1) * nf - 1])
        at = {k: sensordata[:, index, v] for k, v in self._layout["sensors"].items()}  # (n, H + 1, 3)
        rewards = self._rewards(at, U, ctrl[:, ::nf])
        # after a bad-value warning (NaN, inf or |x| > 1e10), mujoco.rollout stops simulating and repeats the
        # last state: a rollout whose clock did not reach the end diverged, even if its numbers are finite
        ran = states[:, -1, 0] >= (H * nf - 0.5) * self.model.opt.timestep
        finite = ran & np.all(np.isfinite(states), axis=(1, 2)) & np.all(np.isfinite(rewards), axis=1)
        rewards = np.where(finite[:, None], rewards, np.nan)
        if not keep_states:
            return Trajectories(rewards, finite)
        after = states[:, nf - 1 :: nf]  # the state after each action
        qpos = after[:, :, 1 : 1 + self.nq]
        qvel = after[:, :, 1 + self.nq : 1 + self.nq + self.nv]
        return Trajectories(rewards, finite, qpos, qvel)

    def _rewards(self, at: dict, U: np.ndarray, ctrl: np.ndarray) -> np.ndarray:
        spec = self.physics.reward
        return REWARD_KINDS[spec.kind].rewards(spec, at, U, ctrl, self.physics.dt)

    def rewards(self, q0: Array, qd0: Array, Y: Array) -> Array:
        """Per-step rewards ``(N, H)`` float32 of actions ``Y`` ``(N, H, nu)`` from ``(q0, qd0)``, from JAX.

        A ``jax.pure_callback`` into :meth:`rollout` (so it runs under ``jit`` and inside
        the sampler's loop, on the host); rows of non-finite rollouts are NaN.
        """
        out = jax.ShapeDtypeStruct(Y.shape[:2], jnp.float32)

        def host(q0, qd0, Y):
            return self.rollout(np.asarray(q0), np.asarray(qd0), np.asarray(Y)).rewards.astype(np.float32)

        return jax.pure_callback(host, out, q0, qd0, Y, vmap_method="sequential")


def make_engine(physics: Physics, threads: int | None = None) -> Engine:
    """The :class:`Engine` of ``physics`` on ``threads`` threads (default: :func:`usable_cores`).

    Raises:
      InputError: for a thread count out of ``[1, usable_cores()]``, or a model MuJoCo cannot load.
    """
    import mujoco

    threads = usable_cores() if threads is None else threads
    check_threads(threads)
    model = load_model(physics)
    return Engine(physics, model, int(threads), tuple(mujoco.MjData(model) for _ in range(int(threads))))


def make_mujoco_task(name: str, temperature: float, label: str, threads: int | None = None) -> MujocoTask:
    """Task ``name`` on the ``mujoco`` backend (its physics read from Brax's environment on ``mjx``).

    Raises:
      InputError: for an unknown task or one without a :class:`~alpmbd.tasks.physics.specs.MujocoSpec`,
        a bad thread count or a model MuJoCo cannot load.
    """
    spec = specs.get_task_spec(name)
    mujoco = specs.get_mujoco_spec(name)
    physics = physics_of(name, spec.make_env("mjx"), mujoco)
    return MujocoTask(name, make_engine(physics, threads), float(temperature), label)

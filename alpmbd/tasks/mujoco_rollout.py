"""MuJoCo's C engine as the ``mujoco`` backend of the Table I tasks, called from JAX with ``pure_callback``.

The physics of task ``name`` on ``mujoco`` is the MuJoCo model Brax builds for its ``mjx``
backend, run by MuJoCo's C engine instead of MJX: Brax's MJCF asset with Brax's body fusion
(:func:`brax.io.mjcf.load_mjmodel`), the solver options, timestep, gears and frame skip of
Brax's environment on ``mjx`` (:func:`physics_of` reads them from it). So ``mujoco`` (C,
float64, CPU threads) and ``mjx`` (JAX, float32, any device) are one physics, and the
control period ``timestep x n_frames`` is the one each task has on its default backend.
Two things are added, neither changes the dynamics: ``framepos`` sensors (and, on reacher, a
site at the fingertip) that report the body positions the rewards need, and
``mjDSBL_AUTORESET``, so that MuJoCo never resets a diverging rollout to ``qpos0`` silently.
A rollout is non-finite, and scores NaN, when a state or reward is NaN or infinite, or when
MuJoCo stopped it as diverged (a bad value, NaN or above ``1e10``: ``mujoco.rollout`` then
repeats the last state, and the rollout's clock does not reach its end).

Rollouts run on a persistent :class:`mujoco.rollout.Rollout` thread pool (one per thread
count, shared by the tasks) with one ``MjData`` per thread. Each rollout is independent and
starts from its own initial state with a zero warm start, so the results are the same bit for
bit for every thread count and batch order.

Per-step rewards are computed from the returned trajectories with the Brax tasks' formulas
(:class:`RewardSpec`), step ``k`` (0-based) being the reward Brax's ``env.step`` returns for
the ``k``-th action ``a_k`` in ``[-1, 1]^nu``; positions are in metres, ``dt`` in seconds:

* ``torso`` (hopper, walker2d): ``x - 0.5 clip(|z - z0|, 0, 1)`` of the torso after the step;
* ``forward`` (ant, halfcheetah): ``w_f (x' - x) / dt + healthy - w_c sum(a_k^2)``, torso
  ``x`` before and after the step (ant: ``healthy = 1``, as Brax's ant that terminates when
  unhealthy; ``done`` is ignored here as everywhere in Table I);
* ``reacher``: ``-|tip - target| - sum(a_k^2)`` after the step;
* ``pusher``: with ``c_k`` the action scaled to the actuators' control range,
  ``-|object - goal| - 0.1 sum(c_k^2) - 0.5 |object - tip|``, the centres of mass *before*
  the step (as Brax's pusher).
"""

from __future__ import annotations

import dataclasses
import functools
import os
import threading
import types
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any
from xml.etree import ElementTree

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import validation

if TYPE_CHECKING:
    import mujoco

Array = jax.Array

BACKEND = "mujoco"
"""The backend name of this engine in :data:`alpmbd.tasks.brax_tasks.BACKENDS`."""
BUFFER_BYTES = 64 * 2**20
"""Most bytes of host trajectory buffers one rollout call holds; larger batches run in chunks."""

ASSETS: Mapping[str, str] = {
    "ant": "ant.xml",
    "halfcheetah": "half_cheetah.xml",
    "hopper": "hopper.xml",
    "walker2d": "walker2d.xml",
    "reacher": "reacher.xml",
    "pusher": "pusher.xml",
}
"""Brax's MJCF asset of each task (under ``brax/envs/assets``)."""

_TIP_SITE = "alpmbd_fingertip"
_POOL_LOCK = threading.Lock()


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


@dataclasses.dataclass(frozen=True)
class RewardSpec:
    """How a task's per-step reward is computed from its trajectories (see the module docstring).

    Attributes:
      kind: ``torso``, ``forward``, ``reacher`` or ``pusher``.
      z0: target torso height of ``torso``, m.
      forward_weight: ``w_f`` of ``forward``.
      ctrl_weight: ``w_c`` of ``forward``.
      healthy: the constant healthy reward of ``forward``.
    """

    kind: str
    z0: float = 0.0
    forward_weight: float = 1.0
    ctrl_weight: float = 0.0
    healthy: float = 0.0

    def __post_init__(self) -> None:
        validation.check_choice("reward kind", self.kind, ("torso", "forward", "reacher", "pusher"))


SENSORS: Mapping[str, tuple[tuple[str, str, str], ...]] = {
    "torso": (("torso", "xbody", "torso"),),
    "forward": (("torso", "xbody", "torso"),),
    "reacher": (("tip", "site", _TIP_SITE), ("target", "xbody", "target")),
    "pusher": (("tip", "body", "r_wrist_flex_link"), ("object", "body", "object"), ("goal", "body", "goal")),
}
"""``(sensor, MuJoCo objtype, object)`` of each reward kind: ``xbody`` = body frame, ``body`` = centre of mass."""


@dataclasses.dataclass(frozen=True)
class Physics:
    """The settings of one task's MuJoCo physics, as Brax's environment on ``mjx`` uses them.

    Attributes:
      task: task name.
      asset: MJCF file under Brax's assets.
      n_frames: physics steps per action.
      timestep: seconds per physics step.
      solver, iterations, ls_iterations, integrator, disableflags: ``mjOption`` fields.
      gear: the actuators' first gear entry, ``(nu,)``.
      init_q: the positions the reset adds its noise to, ``(nq,)`` (Brax's ``init_q``: the
        MJCF's ``init_qpos`` where it has one, as ant, else ``qpos0``).
      reward: the reward's :class:`RewardSpec`.
    """

    task: str
    asset: str
    n_frames: int
    timestep: float
    solver: int
    iterations: int
    ls_iterations: int
    integrator: int
    disableflags: int
    gear: tuple[float, ...]
    init_q: tuple[float, ...]
    reward: RewardSpec

    @property
    def dt(self) -> float:
        """Seconds of simulated time per action."""
        return self.timestep * self.n_frames


def physics_of(name: str, env: Any) -> Physics:
    """The :class:`Physics` of task ``name`` read from its Brax environment ``env`` on the ``mjx`` backend."""
    opt = env.sys.opt
    if name in ("hopper", "walker2d"):
        reward = RewardSpec("torso", z0=float(env.z0))
    elif name in ("ant", "halfcheetah"):
        healthy = float(getattr(env, "_healthy_reward", 0.0))
        if name == "ant" and not env._terminate_when_unhealthy:
            raise validation.InputError("the mujoco backend's ant needs Brax's terminate_when_unhealthy=True.")
        reward = RewardSpec(
            "forward",
            forward_weight=float(getattr(env, "_forward_reward_weight", 1.0)),
            ctrl_weight=float(env._ctrl_cost_weight),
            healthy=healthy,
        )
    else:
        reward = RewardSpec(name)
    return Physics(
        task=name,
        asset=ASSETS[name],
        n_frames=int(env._n_frames),
        timestep=float(f"{float(opt.timestep):.7g}"),  # the MJCF value, read back from float32
        solver=int(opt.solver),
        iterations=int(opt.iterations),
        ls_iterations=int(opt.ls_iterations),
        integrator=int(opt.integrator),
        disableflags=int(opt.disableflags),
        gear=tuple(float(g) for g in np.asarray(env.sys.actuator_gear)[:, 0]),
        init_q=tuple(float(v) for v in np.asarray(env.sys.init_q)),
        reward=reward,
    )


def load_model(physics: Physics) -> mujoco.MjModel:
    """The MuJoCo model of ``physics``: Brax's fused MJCF, the reward's sensors, ``physics``'s options.

    Raises:
      InputError: when MuJoCo cannot load the asset (one sentence naming the task and the file).
    """
    import mujoco
    from brax.io import mjcf
    from etils import epath

    path = epath.resource_path("brax") / "envs/assets" / physics.asset
    try:
        elem = ElementTree.fromstring(epath.Path(path).read_text())
        mjcf._fuse_bodies(elem)  # Brax's own preprocessing: the bodies Brax's links are
        if physics.reward.kind == "reacher":
            body1 = next(b for b in elem.iter("body") if b.get("name") == "body1")
            ElementTree.SubElement(body1, "site", name=_TIP_SITE, pos="0.11 0 0", size="0.001")
        sensor = elem.find("sensor")
        if sensor is None:
            sensor = ElementTree.SubElement(elem, "sensor")
        for label, objtype, objname in SENSORS[physics.reward.kind]:
            ElementTree.SubElement(sensor, "framepos", name=f"alpmbd_{label}", objtype=objtype, objname=objname)
        model = mujoco.MjModel.from_xml_string(ElementTree.tostring(elem, encoding="unicode"))
    except (OSError, ValueError, StopIteration, ElementTree.ParseError) as err:
        reason = str(err).splitlines()[0].rstrip(".") if str(err) else type(err).__name__
        raise validation.InputError(
            f"MuJoCo cannot load the model of task {physics.task} from {path} ({reason})."
        ) from None
    model.opt.timestep = physics.timestep
    model.opt.solver = physics.solver
    model.opt.iterations = physics.iterations
    model.opt.ls_iterations = physics.ls_iterations
    model.opt.integrator = physics.integrator
    model.opt.disableflags = physics.disableflags | int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    model.actuator_gear[:, 0] = physics.gear
    return model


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
        for label, _, _ in SENSORS[self.physics.reward.kind]:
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
        """MuJoCo controls of actions ``U`` ``(N, H, nu)`` in ``[-1, 1]`` (pusher: scaled to the control range)."""
        U = np.asarray(U, np.float64)
        if self.physics.reward.kind == "pusher":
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
        with np.errstate(invalid="ignore", over="ignore"):
            if spec.kind == "torso":
                x, z = at["torso"][:, 1:, 0], at["torso"][:, 1:, 2]
                return x - 0.5 * np.clip(np.abs(z - spec.z0), 0.0, 1.0)
            if spec.kind == "forward":
                x = at["torso"][:, :, 0]
                velocity = (x[:, 1:] - x[:, :-1]) / self.physics.dt
                return spec.forward_weight * velocity + spec.healthy - spec.ctrl_weight * np.sum(U**2, axis=2)
            if spec.kind == "reacher":
                dist = np.linalg.norm(at["tip"][:, 1:] - at["target"][:, 1:], axis=2)
                return -dist - np.sum(U**2, axis=2)
            obj, goal, tip = at["object"][:, :-1], at["goal"][:, :-1], at["tip"][:, :-1]  # pusher: before the step
            near = np.linalg.norm(obj - tip, axis=2)
            dist = np.linalg.norm(obj - goal, axis=2)
            return -dist - 0.1 * np.sum(ctrl**2, axis=2) - 0.5 * near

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


# --- the task: reset (JAX, the Brax environments' own distributions) and scoring ------------------------


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class MujocoState:
    """A state of the ``mujoco`` backend: positions ``q`` ``(nq,)`` and velocities ``qd`` ``(nv,)`` (a JAX pytree)."""

    q: Array
    qd: Array


def _uniform(key: Array, n: int, half_width: float) -> Array:
    return jax.random.uniform(key, (n,), minval=-half_width, maxval=half_width)


def reset_state(name: str, init_q: Array, nv: int, key: Array) -> MujocoState:
    """The reset state of task ``name`` drawn with ``key``: the same draws as its Brax environment's ``reset``.

    ``init_q`` is the model's ``qpos0`` ``(nq,)``; ``nv`` the velocity size.
    """
    nq = init_q.shape[0]
    if name in ("hopper", "walker2d"):  # alpmbd's TorsoEnv
        _, k1, k2 = jax.random.split(key, 3)
        return MujocoState(init_q + _uniform(k1, nq, 5e-3), _uniform(k2, nv, 5e-3))
    if name in ("ant", "halfcheetah"):  # Brax: uniform q noise, normal qd noise, scale 0.1
        _, k1, k2 = jax.random.split(key, 3)
        return MujocoState(init_q + _uniform(k1, nq, 0.1), 0.1 * jax.random.normal(k2, (nv,)))
    if name == "reacher":
        rng, k1, k2 = jax.random.split(key, 3)
        q = init_q + _uniform(k1, nq, 0.1)
        qd = _uniform(k2, nv, 0.005)
        _, r1, r2 = jax.random.split(rng, 3)  # Brax's Reacher._random_target
        dist = 0.2 * jax.random.uniform(r1)
        ang = jnp.pi * 2.0 * jax.random.uniform(r2)
        target = jnp.array([dist * jnp.cos(ang), dist * jnp.sin(ang)])
        return MujocoState(q.at[2:].set(target), qd.at[2:].set(0))
    if name == "pusher":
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
        return MujocoState(q, qd)
    raise validation.InputError(f"task must be one of {', '.join(ASSETS)}; got {name!r}.")


@dataclasses.dataclass(frozen=True, eq=False)
class MujocoTask:
    """A Table I task on the ``mujoco`` backend, with the interface of :class:`~alpmbd.tasks.brax_tasks.BraxTask`.

    Attributes:
      name: task name.
      engine: its :class:`Engine`.
      temperature: normalized-softmax temperature of the MBD methods and MPPI on this task.
      label: display name.
      backend: ``"mujoco"``.
    """

    name: str
    engine: Engine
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

        from alpmbd.tasks import brax_tasks

        model = self.engine.model
        data = mujoco.MjData(model)
        frames = []
        for q in np.concatenate([np.asarray(state0.q)[None], np.asarray(states.q)]):
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            x = base.Transform(pos=np.array(data.xpos[1:], np.float32), rot=np.array(data.xquat[1:], np.float32))
            frames.append(types.SimpleNamespace(x=x))
        env = brax_tasks.get_task_spec(self.name).make_env("mjx")
        return html.render(env.sys.tree_replace({"opt.timestep": self.dt}), frames)


def make_mujoco_task(name: str, temperature: float, label: str, threads: int | None = None) -> MujocoTask:
    """Task ``name`` on the ``mujoco`` backend (its physics read from Brax's environment on ``mjx``).

    Raises:
      InputError: for an unknown task, a bad thread count or a model MuJoCo cannot load.
    """
    from alpmbd.tasks import brax_tasks

    spec = brax_tasks.get_task_spec(name)
    physics = physics_of(name, spec.make_env("mjx"))
    return MujocoTask(name, make_engine(physics, threads), float(temperature), label)

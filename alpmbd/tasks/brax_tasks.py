"""Brax open-loop trajectory optimization tasks (paper Table I).

An *open-loop problem* is one reset state (fixed by the seed) and a sequence of ``H``
actions in ``[-1, 1]``; its score is the mean per-step reward of the ``H`` steps that
follow the reset. Episode termination (``done``) is ignored, as in the MBD reference.

:data:`TASK_SPECS` is the one registry of the tasks, in the paper's row order (ant, hopper,
halfcheetah, walker2d, reacher, pusher): each :class:`BraxTaskSpec` holds the task's name,
its label in tables and plots, its default backend (``positional``; ``generalized`` for
pusher), its temperature (0.1; 0.4 for halfcheetah; 1.0 for reacher and pusher) and its
environment factory (Brax's own environments; :class:`Hopper` and :class:`Walker2d` are
ours on Brax's ``hopper.xml``/``walker2d.xml``). Table I's rows and labels, the CLI's task
choices and the temperatures all come from it.

``hopper`` and ``walker2d`` follow the MBD reference: ``n_frames = 20`` physics steps per
action, uniform reset noise of half-width ``5e-3`` on ``q`` and ``qd``, and reward
``x_torso - 0.5 * clip(|z_torso - z0|, 0, 1)`` with ``z0 = 1.0`` (hopper) / ``1.1`` (walker2d),
where ``x``/``z`` are the torso's world position after the step (metres).

Backends of ``reacher`` and ``pusher`` (chosen here; the locomotion tasks use ``positional``): both
run and stay finite on ``positional`` and ``generalized``; each uses the faster one on a CPU
(``docs/brax.md`` has the measurement): ``reacher`` ``positional`` (the MBD tasks' backend;
Brax retunes its timestep and gears for it), ``pusher`` ``generalized`` (Brax's default for
it; on ``positional`` Brax needs 50 physics steps of 1 ms per action instead of 5 of 10 ms of
simulated time).
MBD gives no temperature for ``reacher``/``pusher``; both rewards carry a quadratic control
cost, and they use 1.0 instead of MBD's default 0.1, measured better at the quick budget
for every softmax method (``docs/brax.md``).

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

import contextlib
import dataclasses
import functools
import io
import math
import types
import warnings
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import jax
import jax.numpy as jnp
from jax.sharding import Mesh
from jax.sharding import PartitionSpec as P

from alpmbd import validation
from alpmbd.devices import SAMPLE_AXIS, available_bytes, sample_mesh  # noqa: F401  (part of this module's API)

if TYPE_CHECKING:  # annotations only: Brax itself is imported on first use
    from brax import base as brax_base
    from brax.envs.base import PipelineEnv, State

Array = jax.Array
RewardFn = Callable[[Array], Array]

BACKENDS = ("positional", "generalized", "mjx", "mujoco")
"""Backends accepted as an override: Brax's ``positional``, ``generalized`` and ``mjx`` pipelines, and
``mujoco`` (MuJoCo's C engine on the ``mjx`` backend's model, :mod:`alpmbd.tasks.mujoco_rollout`)."""
FLOAT_BYTES = 4
ROLLOUT_STATE_COPIES = 24
"""Upper bound on live copies of one sample's Brax state during a rollout (memory estimate).

Calibrated with XLA's ``memory_analysis`` of the compiled solve (``docs/brax.md``)."""
_BRAX_WARNING = "Brax System, piplines and environments are not actively"


@functools.cache
def _brax() -> types.SimpleNamespace:
    """Brax's modules, imported once on first use (the import takes seconds)."""
    with contextlib.redirect_stdout(io.StringIO()):  # mujoco.mjx prints that the optional `warp` is missing
        from brax import base as brax_base
        from brax import envs as brax_envs
        from brax.envs.base import PipelineEnv, State
        from brax.io import mjcf
    from etils import epath

    names = {"base": brax_base, "envs": brax_envs, "PipelineEnv": PipelineEnv, "State": State, "mjcf": mjcf}
    return types.SimpleNamespace(epath=epath, **names)


def _load_system(xml: str) -> brax_base.System:
    b = _brax()
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=_BRAX_WARNING)
        return b.mjcf.load(b.epath.resource_path("brax") / "envs/assets" / xml)


def torso_reward(x: Array, z: Array, z0: float) -> Array:
    """Per-step reward of hopper/walker2d: ``x - 0.5 * clip(|z - z0|, 0, 1)`` (torso position, m)."""
    return x - 0.5 * jnp.clip(jnp.abs(z - z0), 0.0, 1.0)


@functools.cache
def _env_classes() -> dict[str, type]:
    """:class:`TorsoEnv`, :class:`Hopper` and :class:`Walker2d`, defined on first use (they subclass Brax's env)."""
    b = _brax()
    State = b.State

    class TorsoEnv(b.PipelineEnv):
        """A planar walker scored by its torso: MBD's hopper/walker2d (reward :func:`torso_reward`).

        Args:
          xml: Brax asset file (``hopper.xml``, ``walker2d.xml``).
          z0: target torso height, m.
          backend: Brax pipeline (``positional`` for hopper and walker2d).
          n_frames: physics steps per action.
          reset_noise_scale: half-width of the uniform noise added to ``q`` and ``qd`` at reset.
        """

        def __init__(
            self,
            xml: str,
            z0: float,
            backend: str = "positional",
            n_frames: int = 20,
            reset_noise_scale: float = 5e-3,
        ) -> None:
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message=_BRAX_WARNING)
                super().__init__(sys=_load_system(xml), backend=backend, n_frames=n_frames)
            self.z0 = float(z0)
            self._reset_noise_scale = float(reset_noise_scale)

        def reset(self, rng: Array) -> State:
            """Initial state: ``init_q`` plus uniform noise, uniform noise on ``qd``."""
            _, rng1, rng2 = jax.random.split(rng, 3)
            lo, hi = -self._reset_noise_scale, self._reset_noise_scale
            q = self.sys.init_q + jax.random.uniform(rng1, (self.sys.q_size(),), minval=lo, maxval=hi)
            qd = jax.random.uniform(rng2, (self.sys.qd_size(),), minval=lo, maxval=hi)
            pipeline_state = self.pipeline_init(q, qd)
            zero = jnp.zeros(())
            return State(pipeline_state, self._get_obs(pipeline_state), zero, zero, {})

        def step(self, state: State, action: Array) -> State:
            """One action (``(nu,)`` in ``[-1, 1]``) = ``n_frames`` physics steps; reward of the new state."""
            pipeline_state = self.pipeline_step(state.pipeline_state, action)
            reward = self.reward(pipeline_state)
            return state.replace(pipeline_state=pipeline_state, obs=self._get_obs(pipeline_state), reward=reward)

        def reward(self, pipeline_state) -> Array:
            """:func:`torso_reward` of the torso (link 0) in ``pipeline_state`` (a Brax pipeline state)."""
            pos = pipeline_state.x.pos[0]
            return torso_reward(pos[0], pos[2], self.z0)

        def _get_obs(self, pipeline_state) -> Array:
            q = pipeline_state.q.at[1].set(pipeline_state.x.pos[0, 2])
            return jnp.concatenate([q, jnp.clip(pipeline_state.qd, -10, 10)])

    class Hopper(TorsoEnv):
        """MBD's hopper: Brax's ``hopper.xml``, ``z0 = 1.0`` m."""

        def __init__(self, backend: str = "positional", **kwargs: Any) -> None:
            super().__init__("hopper.xml", 1.0, backend=backend, **kwargs)

    class Walker2d(TorsoEnv):
        """MBD's walker2d: Brax's ``walker2d.xml``, ``z0 = 1.1`` m."""

        def __init__(self, backend: str = "positional", **kwargs: Any) -> None:
            super().__init__("walker2d.xml", 1.1, backend=backend, **kwargs)

    classes = {"TorsoEnv": TorsoEnv, "Hopper": Hopper, "Walker2d": Walker2d}
    for name, cls in classes.items():
        cls.__module__, cls.__qualname__ = __name__, name
    return classes


def __getattr__(name: str) -> Any:  # the Brax subclasses, without importing Brax with this module
    if name in ("TorsoEnv", "Hopper", "Walker2d"):
        return _env_classes()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _hopper(backend: str):
    return _env_classes()["Hopper"](backend=backend)


def _walker2d(backend: str):
    return _env_classes()["Walker2d"](backend=backend)


def _brax_environment(name: str, backend: str):
    """Brax's registered environment ``name`` with its own settings for ``backend``."""
    envs = _brax().envs
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
        warnings.filterwarnings("ignore", message=_BRAX_WARNING)
        return envs.get_environment(name, backend=backend)


def _brax_env(name: str) -> Callable[[str], Any]:
    """The factory ``backend -> env`` of Brax's registered environment ``name``."""
    return functools.partial(_brax_environment, name)


@dataclasses.dataclass(frozen=True)
class BraxTaskSpec:
    """One Table I task: what the table, the CLI and the sweep need to know about it.

    Attributes:
      name: identifier (CLI choice, file names, result keys), e.g. ``"hopper"``.
      label: display name in tables and plots, e.g. ``"Hopper"``.
      backend: the Brax physics pipeline it runs on unless overridden (one of :data:`BACKENDS`).
      temperature: normalized-softmax temperature ``lambda`` of the MBD methods and MPPI on it (> 0).
      make_env: ``make_env(backend) -> PipelineEnv``, the Brax environment on that backend.
      temperature_source: ``"MBD"`` (the MBD reference's value) or ``"ours"`` (measured, ``docs/brax.md``).
    """

    name: str
    label: str
    backend: str
    temperature: float
    make_env: Callable[[str], Any]
    temperature_source: str = "MBD"

    def __post_init__(self) -> None:
        if not self.name or not self.name.replace("_", "").isalnum():
            raise validation.InputError(f"task name must be letters, digits or '_', got {self.name!r}.")
        validation.check_choice("backend", self.backend, BACKENDS)
        validation.check_positive("temperature", self.temperature)


TASK_SPECS: Mapping[str, BraxTaskSpec] = types.MappingProxyType(
    {
        spec.name: spec
        for spec in (
            BraxTaskSpec("ant", "Ant", "positional", 0.1, _brax_env("ant")),
            BraxTaskSpec("hopper", "Hopper", "positional", 0.1, _hopper),
            BraxTaskSpec("halfcheetah", "HalfCheetah", "positional", 0.4, _brax_env("halfcheetah")),
            BraxTaskSpec("walker2d", "Walker2D", "positional", 0.1, _walker2d),
            BraxTaskSpec("reacher", "Reacher", "positional", 1.0, _brax_env("reacher"), "ours"),
            BraxTaskSpec("pusher", "Pusher", "generalized", 1.0, _brax_env("pusher"), "ours"),
        )
    }
)
"""The Table I tasks, ``name -> BraxTaskSpec``, in the paper's row order (read-only)."""
TABLE_TASKS: tuple[str, ...] = tuple(TASK_SPECS)
"""Task names in the paper's row order (Table I's rows)."""
TASKS: tuple[str, ...] = tuple(sorted(TASK_SPECS))
"""Task names in alphabetical order (the CLI's choices and error messages)."""


def get_task_spec(name: str) -> BraxTaskSpec:
    """The spec of task ``name``; one sentence listing the tasks if unknown."""
    validation.check_choice("task", name, TASKS)
    return TASK_SPECS[name]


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


def make_task(name: str, backend: str | None = None, threads: int | None = None) -> BraxTask:
    """Build a Table I task by name (a key of :data:`TASK_SPECS`); ``backend`` overrides the spec's.

    ``backend="mujoco"`` gives a :class:`~alpmbd.tasks.mujoco_rollout.MujocoTask` (same
    interface) on ``threads`` threads (default: every usable core); ``threads`` is ignored
    by the Brax backends.

    Raises:
      InputError: for an unknown task or backend, or (``mujoco``) a bad thread count.
    """
    spec = get_task_spec(name)
    backend = spec.backend if backend is None else backend
    validation.check_choice("backend", backend, BACKENDS)
    if backend == "mujoco":
        from alpmbd.tasks import mujoco_rollout

        return mujoco_rollout.make_mujoco_task(name, spec.temperature, spec.label, threads)
    return BraxTask(name=name, backend=backend, env=spec.make_env(backend), temperature=spec.temperature)


def problem_keys(seed: int) -> tuple[Array, Array]:
    """``(reset_key, solve_key)`` of seed ``seed``: the reset state and the sampler's noise."""
    reset_key, solve_key = jax.random.split(jax.random.key(int(seed)))
    return reset_key, solve_key


def estimate_solve_bytes(task: BraxTask, num_samples: int, horizon: int, history: int) -> int:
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
        from alpmbd.tasks.mujoco_rollout import BUFFER_BYTES

        per_rollout = task.engine.bytes_per_rollout(H)
        return FLOAT_BYTES * sampler + min(N * per_rollout, max(per_rollout, BUFFER_BYTES))
    floats = N * (ROLLOUT_STATE_COPIES * S + 2 * H) + N * H * nu * (6 + C) + 3 * C * N
    return FLOAT_BYTES * floats


def check_memory(task: BraxTask, num_samples: int, horizon: int, history: int, mesh: Mesh) -> int:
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

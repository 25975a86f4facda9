"""Brax open-loop trajectory optimization tasks (paper Table I; DESIGN section 3).

An *open-loop problem* is one reset state (fixed by the seed) and a sequence of ``H``
actions in ``[-1, 1]``; its score is the mean per-step reward of the ``H`` steps that
follow the reset. Episode termination (``done``) is ignored, as in the MBD reference.

================  =====================================  ===========  ===========
task              environment                            backend      temperature
================  =====================================  ===========  ===========
``ant``           Brax's ``Ant``                         positional   0.1
``halfcheetah``   Brax's ``Halfcheetah``                 positional   0.4
``hopper``        :class:`Hopper` (``hopper.xml``)       positional   0.1
``walker2d``      :class:`Walker2d` (``walker2d.xml``)   positional   0.1
``reacher``       Brax's ``Reacher``                     positional   1.0
``pusher``        Brax's ``Pusher``                      generalized  1.0
================  =====================================  ===========  ===========

``hopper`` and ``walker2d`` follow the MBD reference: ``n_frames = 20`` physics steps per
action, uniform reset noise of half-width ``5e-3`` on ``q`` and ``qd``, and reward
``x_torso - 0.5 * clip(|z_torso - z0|, 0, 1)`` with ``z0 = 1.0`` (hopper) / ``1.1`` (walker2d),
where ``x``/``z`` are the torso's world position after the step (metres).

Backends of ``reacher`` and ``pusher`` (not fixed by the design): both run and stay finite
on ``positional`` and ``generalized``; each uses the faster one on a CPU (``docs/brax.md``
has the measurement): ``reacher`` ``positional`` (the MBD tasks' backend; Brax retunes its
timestep and gears for it), ``pusher`` ``generalized`` (Brax's default for it; on
``positional`` Brax needs 50 physics steps of 1 ms per action instead of 5 of 10 ms).
MBD gives no temperature for ``reacher``/``pusher``; both rewards carry a quadratic control
cost, and they use 1.0 instead of MBD's default 0.1, measured better at the quick budget
for every softmax method (``docs/brax.md``).

Rollouts are ``vmap``-ped over samples, and :func:`sample_mesh` + :meth:`BraxTask.reward_fn`
shard the sample axis over devices with :func:`jax.shard_map` (each device rolls out
its slice of the samples; the reset state is replicated). On a CPU, several host devices
need ``XLA_FLAGS=--xla_force_host_platform_device_count=K`` set *before* JAX initializes;
this module never sets it (``alpmbd table1 --devices K`` and
:func:`alpmbd.experiments.table1.host_device_flags` do).
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import math
import os
import warnings
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh
from jax.sharding import PartitionSpec as P

from alpmbd import validation

with contextlib.redirect_stdout(io.StringIO()):  # mujoco.mjx prints that the optional `warp` is missing
    from brax import base as brax_base
    from brax import envs as brax_envs
    from brax.envs.base import PipelineEnv, State
    from brax.io import mjcf
from etils import epath

Array = jax.Array
RewardFn = Callable[[Array], Array]

TASKS = ("ant", "halfcheetah", "hopper", "walker2d", "reacher", "pusher")
BACKENDS = ("positional", "generalized", "spring", "mjx")
"""Brax physics pipelines accepted as a backend override."""
DEFAULT_BACKEND = {
    "ant": "positional",
    "halfcheetah": "positional",
    "hopper": "positional",
    "walker2d": "positional",
    "reacher": "positional",
    "pusher": "generalized",
}
TEMPERATURE = {"ant": 0.1, "halfcheetah": 0.4, "hopper": 0.1, "walker2d": 0.1, "reacher": 1.0, "pusher": 1.0}
"""Normalized-softmax temperature ``lambda`` per task: MBD's for the four locomotion tasks;
ours (measured, ``docs/brax.md``) for reacher/pusher."""
SAMPLE_AXIS = "samples"
"""Name of the mesh axis the sample dimension is sharded over."""
FLOAT_BYTES = 4
ROLLOUT_STATE_COPIES = 24
"""Upper bound on live copies of one sample's Brax state during a rollout (memory estimate).

Calibrated with XLA's ``memory_analysis`` of the compiled solve (``docs/brax.md``)."""


def _load_system(xml: str) -> brax_base.System:
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Brax System, piplines and environments are not actively")
        return mjcf.load(epath.resource_path("brax") / "envs/assets" / xml)


def torso_reward(x: Array, z: Array, z0: float) -> Array:
    """Per-step reward of hopper/walker2d: ``x - 0.5 * clip(|z - z0|, 0, 1)`` (torso position, m)."""
    return x - 0.5 * jnp.clip(jnp.abs(z - z0), 0.0, 1.0)


class TorsoEnv(PipelineEnv):
    """A planar walker scored by its torso: MBD's hopper/walker2d (reward :func:`torso_reward`).

    Args:
      xml: Brax asset file (``hopper.xml``, ``walker2d.xml``).
      z0: target torso height, m.
      backend: Brax pipeline (``positional`` in the design).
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
            warnings.filterwarnings("ignore", message="Brax System, piplines and environments are not actively")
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

    def reward(self, pipeline_state: brax_base.State) -> Array:
        """:func:`torso_reward` of the torso (link 0) in ``pipeline_state``."""
        pos = pipeline_state.x.pos[0]
        return torso_reward(pos[0], pos[2], self.z0)

    def _get_obs(self, pipeline_state: brax_base.State) -> Array:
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


def _make_env(name: str, backend: str) -> PipelineEnv:
    if name == "hopper":
        return Hopper(backend=backend)
    if name == "walker2d":
        return Walker2d(backend=backend)
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
        warnings.filterwarnings("ignore", message="Brax System, piplines and environments are not actively")
        return brax_envs.get_environment(name, backend=backend)


def _state_floats(tree: Any) -> int:
    return int(sum(math.prod(x.shape) for x in jax.tree_util.tree_leaves(tree)))


@dataclasses.dataclass(frozen=True, eq=False)
class BraxTask:
    """One of the six Table I tasks: a Brax env, its backend and MBD's temperature.

    Attributes:
      name: task name (one of :data:`TASKS`).
      backend: Brax physics pipeline.
      env: the Brax ``PipelineEnv``.
      temperature: normalized-softmax temperature of the MBD methods and MPPI on this task.
    """

    name: str
    backend: str
    env: PipelineEnv
    temperature: float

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


def make_task(name: str, backend: str | None = None) -> BraxTask:
    """Build a Table I task by name; ``backend`` overrides :data:`DEFAULT_BACKEND`.

    Raises:
      InputError: for an unknown task or backend.
    """
    validation.check_choice("task", name, TASKS)
    backend = DEFAULT_BACKEND[name] if backend is None else backend
    validation.check_choice("backend", backend, BACKENDS)
    return BraxTask(name=name, backend=backend, env=_make_env(name, backend), temperature=TEMPERATURE[name])


def problem_keys(seed: int) -> tuple[Array, Array]:
    """``(reset_key, solve_key)`` of seed ``seed``: the reset state and the sampler's noise."""
    reset_key, solve_key = jax.random.split(jax.random.key(int(seed)))
    return reset_key, solve_key


def sample_mesh(num_devices: int | None = None) -> Mesh:
    """A 1-D mesh (axis :data:`SAMPLE_AXIS`) over the first ``num_devices`` of ``jax.devices()`` (all by default).

    Raises:
      InputError: when fewer devices are available than asked for.
    """
    devices = jax.devices()
    if num_devices is None:
        num_devices = len(devices)
    validation.check_int_at_least("devices", num_devices, 1)
    if num_devices > len(devices):
        hint = (
            " (on a CPU, set XLA_FLAGS=--xla_force_host_platform_device_count=K before JAX starts)"
            if devices[0].platform == "cpu"
            else ""
        )
        raise validation.InputError(
            f"devices must be at most {len(devices)}, the {devices[0].platform} devices JAX sees, "
            f"got {num_devices}{hint}."
        )
    return Mesh(np.asarray(devices[: int(num_devices)]), (SAMPLE_AXIS,))


def estimate_solve_bytes(task: BraxTask, num_samples: int, horizon: int, history: int) -> int:
    """Upper estimate of the memory of one solve, in bytes (all devices together).

    ``4 * [N * (ROLLOUT_STATE_COPIES * S + 2 H) + N H nu (6 + C) + C N * 3]`` with ``S``
    the floats of one env state, ``C`` the recorded history levels: per sample, the
    rollout's live states and its rewards; the sampler's noise, samples and their
    temporaries, and the history of samples, rewards and weights.
    """
    S = task.state_floats()
    N, H, C, nu = int(num_samples), int(horizon), int(history), task.nu
    floats = N * (ROLLOUT_STATE_COPIES * S + 2 * H) + N * H * nu * (6 + C) + 3 * C * N
    return FLOAT_BYTES * floats


def available_bytes(mesh: Mesh) -> int | None:
    """Memory the solve may use: host ``MemAvailable`` on CPU, summed device limits otherwise (None if unknown)."""
    devices = list(mesh.devices.flat)
    if devices[0].platform == "cpu":
        try:
            with open("/proc/meminfo") as f:
                for line in f:
                    if line.startswith("MemAvailable:"):
                        return int(line.split()[1]) * 1024
        except OSError:
            pass
        try:
            return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError):
            return None
    limits = [(d.memory_stats() or {}).get("bytes_limit") for d in devices]
    return None if any(v is None for v in limits) else int(sum(limits))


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

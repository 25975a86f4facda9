"""The Brax environments of the Table I tasks: Brax's own, and our :class:`TorsoEnv` (hopper, walker2d).

``hopper`` and ``walker2d`` follow the MBD reference: ``n_frames = 20`` physics steps per
action, uniform reset noise of half-width ``5e-3`` on ``q`` and ``qd``, and reward
``x_torso - 0.5 * clip(|z_torso - z0|, 0, 1)`` with ``z0 = 1.0`` (hopper) / ``1.1`` (walker2d),
where ``x``/``z`` are the torso's world position after the step (metres).

A spec's environment factory is ``make_env(backend) -> PipelineEnv``: :func:`brax_env` gives
the factory of a Brax-registered environment, :func:`hopper` and :func:`walker2d` are ours.

Brax is imported on first use (building an environment, or the names :class:`TorsoEnv`,
:class:`Hopper`, :class:`Walker2d`), not with this module: reading the registry is cheap.
"""

from __future__ import annotations

import contextlib
import functools
import io
import types
import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import jax
import jax.numpy as jnp

if TYPE_CHECKING:  # annotations only: Brax itself is imported on first use
    from brax import base as brax_base
    from brax.envs.base import PipelineEnv

Array = jax.Array

BRAX_WARNING = "Brax System, piplines and environments are not actively"
"""The start of Brax's deprecation warning, silenced where an environment is built."""


@functools.cache
def brax_modules() -> types.SimpleNamespace:
    """Brax's modules, imported once on first use (the import takes seconds)."""
    with contextlib.redirect_stdout(io.StringIO()):  # mujoco.mjx prints that the optional `warp` is missing
        from brax import base as brax_base
        from brax import envs as brax_envs
        from brax.envs.base import PipelineEnv, State
        from brax.io import mjcf
    from etils import epath

    names = {"base": brax_base, "envs": brax_envs, "PipelineEnv": PipelineEnv, "State": State, "mjcf": mjcf}
    return types.SimpleNamespace(epath=epath, **names)


def load_system(xml: str) -> brax_base.System:
    """Brax's system of the MJCF file ``xml`` under Brax's ``envs/assets``."""
    b = brax_modules()
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=BRAX_WARNING)
        return b.mjcf.load(b.epath.resource_path("brax") / "envs/assets" / xml)


def torso_reward(x: Array, z: Array, z0: float) -> Array:
    """Per-step reward of hopper/walker2d: ``x - 0.5 * clip(|z - z0|, 0, 1)`` (torso position, m)."""
    return x - 0.5 * jnp.clip(jnp.abs(z - z0), 0.0, 1.0)


@functools.cache
def env_classes() -> dict[str, type]:
    """:class:`TorsoEnv`, :class:`Hopper` and :class:`Walker2d`, defined on first use (they subclass Brax's env)."""
    b = brax_modules()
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
                warnings.filterwarnings("ignore", message=BRAX_WARNING)
                super().__init__(sys=load_system(xml), backend=backend, n_frames=n_frames)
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
        return env_classes()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def hopper(backend: str) -> PipelineEnv:
    """Our :class:`Hopper` on ``backend`` (the factory of the ``hopper`` spec)."""
    return env_classes()["Hopper"](backend=backend)


def walker2d(backend: str) -> PipelineEnv:
    """Our :class:`Walker2d` on ``backend`` (the factory of the ``walker2d`` spec)."""
    return env_classes()["Walker2d"](backend=backend)


def brax_environment(name: str, backend: str) -> PipelineEnv:
    """Brax's registered environment ``name`` with its own settings for ``backend``."""
    envs = brax_modules().envs
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
        warnings.filterwarnings("ignore", message=BRAX_WARNING)
        return envs.get_environment(name, backend=backend)


def brax_env(name: str) -> Callable[[str], PipelineEnv]:
    """The factory ``backend -> env`` of Brax's registered environment ``name`` (e.g. ``"ant"``)."""
    return functools.partial(brax_environment, name)

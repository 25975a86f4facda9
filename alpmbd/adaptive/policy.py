"""Scheduler and value networks: MLPs on normalized observations (flax.linen).

The scheduler maps a task's observation ``(obs_dim,)`` (vehicle task: ``(d_lat, d_th,
d_vel, dx_obs, dy_obs)``) to a :class:`~alpmbd.adaptive.distributions.ScheduleDist`:
logits over the ``K`` values of ``T``, and the Gaussian mean of the continuous parameters
``z``. The log-std of ``z`` is a state-independent learned vector (the usual PPO choice).

Observations are normalized by fixed scales (the task's ``observation_scale``) and
clipped to ``[-clip, clip]`` (no running statistics, so a saved policy is fully described
by its parameters and config). The last layers start small, so the initial policy is
close to: uniform over ``T``, ``z`` at the space's ``init_mean`` with ``init_log_std``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import flax.linen as nn
import jax
import jax.numpy as jnp

from alpmbd import validation
from alpmbd.adaptive.distributions import ScheduleDist
from alpmbd.adaptive.spaces import Space
from alpmbd.tasks.base import SchedulableTask

Array = jax.Array


@dataclasses.dataclass(frozen=True)
class PolicyConfig:
    """Network shape and observation normalization.

    Attributes:
      hidden: widths of the hidden layers (tanh), each >= 1.
      obs_scale: per-component divisor of the observation (length ``obs_dim``, each > 0;
        a keyword, no default: the task's ``observation_scale``, see :meth:`for_task`).
      obs_clip: normalized observations are clipped to ``[-obs_clip, obs_clip]``.
      critic_extra_dim: extra inputs only the critic sees during training (the task's
        ``critic_features``; the vehicle's progress along the track and elapsed time);
        the deployed scheduler never needs them.
    """

    hidden: tuple[int, ...] = (64, 64)
    obs_scale: tuple[float, ...] = dataclasses.field(kw_only=True)
    obs_clip: float = 5.0
    critic_extra_dim: int = 0

    def __post_init__(self) -> None:
        for width in self.hidden:
            validation.check_int_at_least("hidden layer width", width, 1)
        if len(self.obs_scale) < 1:
            raise validation.InputError("obs_scale must hold at least one scale (one per observation component).")
        validation.check_positive("obs_scale", self.obs_scale)
        validation.check_positive("obs_clip", self.obs_clip)
        validation.check_int_at_least("critic_extra_dim", self.critic_extra_dim, 0)

    @classmethod
    def for_task(cls, task: SchedulableTask, **kwargs: Any) -> PolicyConfig:
        """The config for ``task``: its ``observation_scale`` and critic-feature length (``kwargs``: the rest).

        Raises:
          InputError: the task's observation length differs from its scale's.
        """
        key = jax.ShapeDtypeStruct((2,), jnp.uint32)
        state = jax.eval_shape(task.random_start, key)
        obs = jax.eval_shape(task.observation, state)
        extra = jax.eval_shape(task.critic_features, state)
        scale = tuple(float(s) for s in task.observation_scale)
        if obs.shape != (len(scale),):
            raise validation.InputError(
                f"the task's observation has shape {obs.shape}, but its observation_scale has {len(scale)} entries."
            )
        return cls(obs_scale=scale, critic_extra_dim=int(extra.shape[0]), **kwargs)

    @property
    def obs_dim(self) -> int:
        """Length of the observation vector."""
        return len(self.obs_scale)

    def normalize(self, obs: Array) -> Array:
        """``(..., obs_dim) -> (..., obs_dim)``, scaled and clipped; non-finite entries become 0."""
        x = jnp.nan_to_num(obs / jnp.asarray(self.obs_scale, jnp.float32), nan=0.0, posinf=0.0, neginf=0.0)
        return jnp.clip(x, -self.obs_clip, self.obs_clip)


class _MLP(nn.Module):
    hidden: Sequence[int]

    @nn.compact
    def __call__(self, x: Array) -> Array:
        for width in self.hidden:
            x = nn.tanh(nn.Dense(width, kernel_init=nn.initializers.orthogonal(jnp.sqrt(2.0)))(x))
        return x


class SchedulerNet(nn.Module):
    """``obs (..., obs_dim) -> ScheduleDist`` with ``K`` logits and ``D`` Gaussian means."""

    num_T: int
    continuous_dim: int
    hidden: Sequence[int]
    init_mean: Sequence[float]
    init_log_std: Sequence[float]

    @nn.compact
    def __call__(self, obs: Array) -> ScheduleDist:
        h = _MLP(self.hidden)(obs)
        small = nn.initializers.orthogonal(0.01)
        logits = nn.Dense(self.num_T, kernel_init=small, name="logits")(h)
        mean_bias = jnp.asarray(self.init_mean, jnp.float32)
        mean = nn.Dense(self.continuous_dim, kernel_init=small, name="mean")(h) + mean_bias
        log_std = self.param("log_std", lambda _: jnp.asarray(self.init_log_std, jnp.float32))
        return ScheduleDist(logits, mean, jnp.broadcast_to(log_std, mean.shape))


class ValueNet(nn.Module):
    """``obs (..., obs_dim) -> (...)`` state value."""

    hidden: Sequence[int]

    @nn.compact
    def __call__(self, obs: Array) -> Array:
        h = _MLP(self.hidden)(obs)
        return nn.Dense(1, kernel_init=nn.initializers.orthogonal(1.0))(h)[..., 0]


@dataclasses.dataclass(frozen=True)
class SchedulerPolicy:
    """A scheduler policy and its critic, bound to an action space and a config.

    ``params = {"actor": ..., "critic": ...}`` is a plain pytree of arrays (what is saved).

    Attributes:
      space: the action space (what the actor's outputs mean).
      config: the networks' shape and input normalization (:meth:`PolicyConfig.for_task`).
    """

    space: Space
    config: PolicyConfig

    @property
    def actor(self) -> SchedulerNet:
        """The flax module of the scheduler."""
        return SchedulerNet(
            num_T=self.space.num_T,
            continuous_dim=self.space.continuous_dim,
            hidden=self.config.hidden,
            init_mean=self.space.init_mean(),
            init_log_std=self.space.init_log_std(),
        )

    @property
    def critic(self) -> ValueNet:
        """The flax module of the value function."""
        return ValueNet(hidden=self.config.hidden)

    def init(self, key: Array) -> dict:
        """Fresh parameters ``{"actor", "critic"}``."""
        k_a, k_c = jax.random.split(key)
        obs = jnp.zeros((self.config.obs_dim,), jnp.float32)
        critic_in = jnp.zeros((self.config.obs_dim + self.config.critic_extra_dim,), jnp.float32)
        return {
            "actor": self.actor.init(k_a, obs)["params"],
            "critic": self.critic.init(k_c, critic_in)["params"],
        }

    def dist(self, params: dict, obs: Array) -> ScheduleDist:
        """The action distribution at raw observations ``(..., obs_dim)``."""
        return self.actor.apply({"params": params["actor"]}, self.config.normalize(obs))

    def value(self, params: dict, obs: Array, extra: Array) -> Array:
        """The critic's value: raw observations ``(..., obs_dim)`` and ``extra`` ``(..., critic_extra_dim)``."""
        x = jnp.concatenate([self.config.normalize(obs), extra.astype(jnp.float32)], axis=-1)
        return self.critic.apply({"params": params["critic"]}, x)

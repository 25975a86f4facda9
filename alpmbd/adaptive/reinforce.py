"""REINFORCE over a state-free scheduler (the paper's 2-D numerical study).

A single-problem study has one state, so the policy is the factorized distribution
itself: its parameters are the fields of :class:`~alpmbd.adaptive.distributions.ScheduleDist`
(``logits (K,)`` over ``T``, ``mean (D,)`` and ``log_std (D,)`` of the continuous schedule
parameters). One update::

    a_b ~ pi_phi                                   # b = 1..B, a = (t_index, z)
    (T_b, schedule_b) = space.to_schedule(a_b)     # clipped into the space's ranges
    q_b = quality(solve(key_b, T_b, schedule_b))   # one sampler run per action (vmap)
    r_b = q_b - w_T * T_b / T_max                  # paper Eq. 12
    A_b = r_b - mean_b r_b                         # batch-mean baseline
    loss = -mean_b A_b log pi_phi(a_b) - c_ent H(pi_phi)
    phi <- Adam(phi, grad loss);  log_std clipped to [log_std_min, log_std_max]

The whole update (sampling, the ``B`` solves, the gradient and the Adam step) is one
``jit``-compiled pure function of ``(state, key)``. ALP-MBD and AVP-MBD differ only in
the ``space`` (:class:`~alpmbd.adaptive.spaces.ALPSpace`/:class:`~alpmbd.adaptive.spaces.AVPSpace`);
the :class:`ReinforceConfig` is shared. The learned policy is evaluated with its
:func:`~alpmbd.adaptive.distributions.mode` (argmax ``T``, Gaussian mean).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Iterable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from alpmbd import sampler as sampler_lib
from alpmbd import validation
from alpmbd.adaptive import distributions as dist_lib
from alpmbd.adaptive.spaces import Space
from alpmbd.schedules import Schedule

Array = jax.Array

QualityFn = Callable[[Array, Array, Schedule], tuple[Array, Array]]
"""``(key, T, schedule) -> (quality, feasible)``: one solve with the given schedule and the
quality of its final solution (scalar, higher is better) and whether it is feasible (bool).
Must be pure and traceable (it runs under ``vmap`` and ``jit``)."""


@dataclasses.dataclass(frozen=True)
class ReinforceConfig:
    """REINFORCE hyperparameters (the same for ALP-MBD and AVP-MBD).

    Attributes:
      updates: policy-gradient updates, >= 1 (the paper: 30).
      batch: actions sampled (and solves run) per update, >= 2.
      learning_rate: Adam step size, > 0.
      w_T: weight of the compute penalty ``w_T * T / T_max`` (the paper: 1.0), >= 0.
      entropy_coef: entropy bonus weight, >= 0.
      log_std_min, log_std_max: the Gaussian's log-std is clipped to this range after
        every update (keeps exploration alive and bounded).
    """

    updates: int = 30
    batch: int = 64
    learning_rate: float = 0.1
    w_T: float = 1.0
    entropy_coef: float = 0.0
    log_std_min: float = math.log(0.02)
    log_std_max: float = math.log(2.0)

    def __post_init__(self) -> None:
        validation.check_int_at_least("updates", self.updates, 1)
        validation.check_int_at_least("batch", self.batch, 2)
        validation.check_positive("learning_rate", self.learning_rate)
        for name in ("w_T", "entropy_coef"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise validation.InputError(f"{name} must be finite and >= 0, got {value!r}.")
        if not self.log_std_min < self.log_std_max:
            raise validation.InputError(
                f"log_std_min must be below log_std_max, got {self.log_std_min} and {self.log_std_max}."
            )


class ReinforceState(NamedTuple):
    """Everything an update reads and changes.

    Attributes:
      params: the policy, a :class:`~alpmbd.adaptive.distributions.ScheduleDist` with
        ``logits (K,)``, ``mean (D,)``, ``log_std (D,)``.
      opt_state: Adam's state.
      step: updates done so far (int32 scalar).
    """

    params: dist_lib.ScheduleDist
    opt_state: Any
    step: Array


class ReinforceResult(NamedTuple):
    """Output of :func:`train`.

    Attributes:
      params: the final policy (``ScheduleDist``).
      curve: one dict of floats per update (the metrics of :func:`make_update`), plus the
        row ``update = 0`` describing the initial policy.
      state: the final :class:`ReinforceState` (to continue training).
    """

    params: dist_lib.ScheduleDist
    curve: list[dict[str, float]]
    state: ReinforceState


def init_params(space: Space) -> dist_lib.ScheduleDist:
    """The initial policy: uniform over ``T``, the space's initial Gaussian. Shapes ``(K,), (D,), (D,)``."""
    return dist_lib.ScheduleDist(
        logits=jnp.zeros((space.num_T,), jnp.float32),
        mean=jnp.asarray(space.init_mean(), jnp.float32),
        log_std=jnp.asarray(space.init_log_std(), jnp.float32),
    )


def _optimizer(config: ReinforceConfig) -> optax.GradientTransformation:
    return optax.adam(config.learning_rate)


def init_state(space: Space, config: ReinforceConfig, params: dist_lib.ScheduleDist | None = None) -> ReinforceState:
    """A fresh training state from ``params`` (default :func:`init_params`)."""
    params = init_params(space) if params is None else params
    _check_params(space, params)
    params = jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float32), params)
    return ReinforceState(params, _optimizer(config).init(params), jnp.int32(0))


def _check_params(space: Space, params: dist_lib.ScheduleDist) -> None:
    validation.check_shape("logits", tuple(np.shape(params.logits)), (space.num_T,))
    validation.check_shape("mean", tuple(np.shape(params.mean)), (space.continuous_dim,))
    validation.check_shape("log_std", tuple(np.shape(params.log_std)), (space.continuous_dim,))


def sampler_quality(
    reward_fn: sampler_lib.RewardFn,
    init_mean: Array,
    config: sampler_lib.SamplerConfig,
    quality: Callable[[Array], Array],
    constraint_fn: sampler_lib.ConstraintFn | None = None,
    feasible: Callable[[Array], Array] | None = None,
) -> QualityFn:
    """A :data:`QualityFn` that runs :func:`alpmbd.sampler.sample` from ``init_mean`` ``(H, nu)``.

    ``quality`` maps the final mean ``(H, nu)`` to a scalar (higher is better); ``feasible``
    maps it to a bool (default: always feasible).
    """
    init_mean = jnp.asarray(init_mean, jnp.float32)

    def fn(key: Array, T: Array, schedule: Schedule) -> tuple[Array, Array]:
        result = sampler_lib.sample(reward_fn, key, init_mean, T, schedule, config, constraint_fn)
        ok = jnp.bool_(True) if feasible is None else feasible(result.mean)
        return quality(result.mean), ok

    return fn


@functools.partial(jax.jit, static_argnums=0)
def _param_summary(space: Space, params: dist_lib.ScheduleDist) -> dict[str, Array]:
    probs = jax.nn.softmax(params.logits)
    T_values = space.T_min + jnp.arange(space.num_T, dtype=jnp.float32)
    out = {f"mode_{k}": v.astype(jnp.float32) for k, v in space.describe(dist_lib.mode(params)).items()}
    out["T_expected"] = jnp.sum(probs * T_values)
    out["T_mode_prob"] = jnp.max(probs)
    for i in range(space.continuous_dim):
        out[f"z_mean_{i}"] = params.mean[i]
        out[f"z_std_{i}"] = jnp.exp(params.log_std[i])
    out["entropy"] = dist_lib.entropy(params)
    return out


def make_update(
    space: Space, config: ReinforceConfig, quality_fn: QualityFn
) -> Callable[[ReinforceState, Array], tuple[ReinforceState, dict[str, Array]]]:
    """The jitted update ``(state, key) -> (state, metrics)`` (module docstring).

    ``metrics`` holds scalars of the batch (``reward_mean``, ``quality_mean``,
    ``feasible_rate``, ``T_sampled_mean``, ``num_clipped``) and a summary of the
    updated policy (``mode_T``, ``mode_sigma_max`` or ``mode_beta0``/``mode_beta1``,
    ``T_expected``, ``T_mode_prob``, ``z_mean_i``, ``z_std_i``, ``entropy``).

    Cached on ``(space, config without updates, quality_fn)`` (all hashable), so training
    again with the same three (another seed, more updates) does not recompile.
    """
    return _make_update(space, dataclasses.replace(config, updates=1), quality_fn)


@functools.lru_cache(maxsize=16)
def _make_update(
    space: Space, config: ReinforceConfig, quality_fn: QualityFn
) -> Callable[[ReinforceState, Array], tuple[ReinforceState, dict[str, Array]]]:
    optimizer = _optimizer(config)
    B = config.batch

    def evaluate(action: dist_lib.ScheduleAction, key: Array) -> tuple[Array, Array, Array, Array]:
        T, schedule, clipped = space.to_schedule(action)
        q, ok = quality_fn(key, T, schedule)
        r = q - config.w_T * T.astype(jnp.float32) / space.T_max
        return r, q, ok, clipped

    def update(state: ReinforceState, key: Array) -> tuple[ReinforceState, dict[str, Array]]:
        k_act, k_solve = jax.random.split(key)
        actions = jax.vmap(lambda k: dist_lib.sample(k, state.params))(jax.random.split(k_act, B))
        rewards, qualities, ok, clipped = jax.vmap(evaluate)(actions, jax.random.split(k_solve, B))
        advantages = jax.lax.stop_gradient(rewards - rewards.mean())

        def loss_fn(params: dist_lib.ScheduleDist) -> Array:
            logp = jax.vmap(lambda a: dist_lib.log_prob(params, a))(actions)
            return -jnp.mean(advantages * logp) - config.entropy_coef * dist_lib.entropy(params)

        loss, grads = jax.value_and_grad(loss_fn)(state.params)
        updates, opt_state = optimizer.update(grads, state.opt_state, state.params)
        params = optax.apply_updates(state.params, updates)
        params = params._replace(log_std=jnp.clip(params.log_std, config.log_std_min, config.log_std_max))
        metrics = {
            "loss": loss,
            "reward_mean": rewards.mean(),
            "reward_std": rewards.std(),
            "quality_mean": qualities.mean(),
            "feasible_rate": ok.astype(jnp.float32).mean(),
            "T_sampled_mean": space.T_of(actions.t_index).astype(jnp.float32).mean(),
            "num_clipped": clipped.sum().astype(jnp.float32),
            **_param_summary(space, params),
        }
        return ReinforceState(params, opt_state, state.step + 1), metrics

    return jax.jit(update)


def _floats(tree: dict[str, Array]) -> dict[str, float]:
    return {k: float(v) for k, v in tree.items()}


def train(
    space: Space,
    config: ReinforceConfig,
    quality_fn: QualityFn,
    key: Array,
    params: dist_lib.ScheduleDist | None = None,
    progress: Callable[[Iterable[int]], Iterable[int]] | None = None,
) -> ReinforceResult:
    """Run ``config.updates`` REINFORCE updates from ``params`` (default :func:`init_params`).

    Args:
      space: the action space (ALP or AVP) mapping actions to schedules.
      config: hyperparameters.
      quality_fn: one solve's quality, see :data:`QualityFn` and :func:`sampler_quality`.
      key: a JAX PRNG key; update ``u`` uses ``fold_in(key, u)``.
      params: initial policy (``logits (K,)``, ``mean (D,)``, ``log_std (D,)``).
      progress: optional wrapper of the update range (e.g. ``tqdm``).

    Returns:
      A :class:`ReinforceResult`: final policy and the learning curve (row 0 = initial policy).
    """
    state = init_state(space, config, params)
    update = make_update(space, config, quality_fn)
    curve = [{"update": 0, **_floats(_param_summary(space, state.params))}]
    steps: Iterable[int] = range(1, config.updates + 1)
    if progress is not None:
        steps = progress(steps)
    for u in steps:
        state, metrics = update(state, jax.random.fold_in(key, u))
        curve.append({"update": u, **_floats(metrics)})
    return ReinforceResult(state.params, curve, state)


def mode_schedule(space: Space, params: dist_lib.ScheduleDist) -> tuple[int, Schedule, dict[str, float]]:
    """The deterministic policy's ``(T, schedule, named parameters)`` as concrete values."""
    action = dist_lib.mode(params)
    T, schedule, _ = space.to_schedule(action)
    named = {k: float(v) for k, v in space.describe(action).items()}
    named["T"] = int(T)
    return int(T), schedule, named

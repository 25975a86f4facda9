"""PPO for the scheduler (paper Algorithm 1), the whole iteration under one ``jit``.

One iteration = ``num_steps`` steps of ``num_envs`` environments under ``vmap`` (each
step samples ``(T, sigma_max)`` per environment, solves the MPC problem with it and
applies the control), then GAE, then ``epochs`` x ``minibatches`` clipped-surrogate
updates of the actor and critic (value loss, entropy bonus, global-norm clipping, Adam).
The reward is the environment's compute-penalized one, ``r - w_T T / T_max``. Nothing here
knows the task: any :class:`~alpmbd.tasks.base.SchedulableTask` in a
:class:`~alpmbd.adaptive.env.SchedulerEnv` trains the same way, and the task's own
per-step metrics come back summed over the iteration (:attr:`IterationMetrics.task_metrics_sum`).

Everything an iteration needs and changes lives in :class:`TrainState` (parameters,
optimizer state, the environments' states, the PRNG key as raw ``uint32`` data and the
iteration counter), so a checkpoint of it resumes training exactly.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import optax

from alpmbd import validation
from alpmbd.adaptive import distributions as dist_lib
from alpmbd.adaptive.env import EnvState, SchedulerEnv
from alpmbd.adaptive.policy import SchedulerPolicy

Array = jax.Array


ENV_SOLVES = ("sequential", "vmap")
"""Values of :attr:`PPOConfig.env_solves`."""


@dataclasses.dataclass(frozen=True)
class PPOConfig:
    """PPO hyperparameters.

    Attributes:
      num_envs: environments stepped together (their solves: ``env_solves``), >= 1.
      num_steps: steps per environment per iteration, >= 1.
      iterations: training iterations, >= 1.
      epochs: passes over each iteration's data, >= 1.
      minibatches: minibatches per epoch; must divide ``num_envs * num_steps``.
      learning_rate: Adam step size, > 0.
      gamma: discount in (0, 1].
      gae_lambda: GAE lambda in [0, 1].
      clip_eps: PPO ratio clip, > 0.
      ent_coef: entropy bonus weight, >= 0.
      vf_coef: value loss weight, >= 0.
      max_grad_norm: global gradient-norm clip, > 0 (over the actor's and the critic's gradients together).
      reward_scale: rewards are multiplied by this before GAE, > 0. The advantages are normalized, so
        the actor's objective does not change; the critic's targets and gradients shrink with it, so
        that rare large penalties (a collision's ``w_col``) do not fill the shared gradient clip.
      seed: seed of parameters, environments and actions.
      env_solves: how one step's MPC solves of the ``num_envs`` environments run: ``"sequential"``
        (``lax.map``: one after another, each for its own ``T``) or ``"vmap"`` (side by side under
        ``vmap``, every one for the batch's largest ``T``, the rest masked). The scheduler picks ``T``
        per environment, so ``sequential`` is the faster on a CPU (``benchmarks/train.py``); the
        environments' numbers agree to float32 rounding. Configs written before the field ran ``vmap``.
    """

    num_envs: int = 8
    num_steps: int = 64
    iterations: int = 120
    epochs: int = 8
    minibatches: int = 4
    learning_rate: float = 3e-3
    gamma: float = 0.9
    gae_lambda: float = 0.9
    clip_eps: float = 0.2
    ent_coef: float = 0.003
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    reward_scale: float = 1.0
    seed: int = 0
    env_solves: str = "sequential"

    def __post_init__(self) -> None:
        for name in ("num_envs", "num_steps", "iterations", "epochs", "minibatches"):
            validation.check_int_at_least(name, getattr(self, name), 1)
        if (self.num_envs * self.num_steps) % self.minibatches:
            raise validation.InputError(
                f"minibatches={self.minibatches} must divide num_envs * num_steps = {self.num_envs * self.num_steps}."
            )
        validation.check_positive("learning_rate", self.learning_rate)
        validation.check_half_open_interval("gamma", self.gamma, 0.0, 1.0)
        if not 0.0 <= self.gae_lambda <= 1.0:
            raise validation.InputError(f"gae_lambda must lie in [0, 1], got {self.gae_lambda}.")
        validation.check_positive("clip_eps", self.clip_eps)
        validation.check_positive("max_grad_norm", self.max_grad_norm)
        validation.check_positive("reward_scale", self.reward_scale)
        validation.check_choice("env_solves", self.env_solves, ENV_SOLVES)
        if not (self.ent_coef >= 0 and self.vf_coef >= 0):
            raise validation.InputError(f"ent_coef and vf_coef must be >= 0, got {self.ent_coef}, {self.vf_coef}.")

    @property
    def steps_per_iteration(self) -> int:
        """Environment steps per iteration (all environments)."""
        return self.num_envs * self.num_steps


class TrainState(NamedTuple):
    """Everything training carries from one iteration to the next."""

    params: Any
    opt_state: Any
    env_state: EnvState
    key: Array
    iteration: Array


class IterationMetrics(NamedTuple):
    """Scalars of one iteration (means over its ``num_envs * num_steps`` steps unless noted).

    Attributes:
      reward, task_reward: mean augmented and task reward per step.
      T, sigma_max: mean chosen ``T`` and top std.
      num_clipped: action components clipped into range (a count).
      task_metrics_sum: the task's metrics pytree, each leaf summed over the iteration's
        steps (booleans count: the vehicle's ``collision`` leaf is the number of
        colliding steps).
      episodes: episodes finished during the iteration.
      episode_task_return, episode_return: mean task/augmented return of those episodes
        (NaN when none finished).
      policy_loss, value_loss, entropy, approx_kl: means over the updates.
    """

    reward: Array
    task_reward: Array
    T: Array
    sigma_max: Array
    num_clipped: Array
    task_metrics_sum: Any
    episodes: Array
    episode_task_return: Array
    episode_return: Array
    policy_loss: Array
    value_loss: Array
    entropy: Array
    approx_kl: Array


class _Batch(NamedTuple):
    obs: Array
    critic_in: Array
    action: dist_lib.ScheduleAction
    log_prob: Array
    value: Array
    advantage: Array
    target: Array


def make_optimizer(config: PPOConfig) -> optax.GradientTransformation:
    """Global-norm clipping then Adam."""
    return optax.chain(optax.clip_by_global_norm(config.max_grad_norm), optax.adam(config.learning_rate, eps=1e-5))


def init_state(env: SchedulerEnv, policy: SchedulerPolicy, config: PPOConfig) -> TrainState:
    """Fresh parameters, optimizer state and environments for ``config.seed``."""
    key = jax.random.PRNGKey(config.seed)
    key, k_params, k_env = jax.random.split(key, 3)
    params = policy.init(k_params)
    env_state = jax.vmap(env.reset)(jax.random.split(k_env, config.num_envs))
    return TrainState(params, make_optimizer(config).init(params), env_state, key, jnp.int32(0))


def gae(rewards: Array, values: Array, dones: Array, last_value: Array, gamma: float, lam: float):
    """Generalized advantage estimates, time-major.

    Args:
      rewards, values, dones: ``(S, E)``; ``dones[t]`` means the episode ended after step ``t``.
      last_value: ``(E,)`` value of the state after the last step.

    Returns:
      ``(advantages, returns)``, each ``(S, E)``; ``returns = advantages + values``.
    """
    next_values = jnp.concatenate([values[1:], last_value[None]], axis=0)
    not_done = 1.0 - dones.astype(jnp.float32)
    deltas = rewards + gamma * next_values * not_done - values

    def back(carry, x):
        delta, nd = x
        carry = delta + gamma * lam * nd * carry
        return carry, carry

    _, adv = jax.lax.scan(back, jnp.zeros_like(last_value), (deltas, not_done), reverse=True)
    return adv, adv + values


def ppo_loss(policy: SchedulerPolicy, config: PPOConfig, params: Any, batch: _Batch):
    """Clipped surrogate + value loss - entropy bonus; returns ``(loss, (pl, vl, ent, kl))``.

    The ratio uses the density of the sampled ``z``; the bonus the space's entropy
    (:meth:`~alpmbd.adaptive.spaces.ALPSpace.entropy`: of the applied ``sigma_max`` under
    the squash), so ``ent`` is in the applied parameters' units.
    """
    d = policy.dist(params, batch.obs)
    logp = dist_lib.log_prob(d, batch.action)
    ratio = jnp.exp(logp - batch.log_prob)
    adv = (batch.advantage - batch.advantage.mean()) / (batch.advantage.std() + 1e-8)
    pl = -jnp.mean(jnp.minimum(ratio * adv, jnp.clip(ratio, 1 - config.clip_eps, 1 + config.clip_eps) * adv))
    value = policy.value(params, batch.obs, batch.critic_in)
    v_clipped = batch.value + jnp.clip(value - batch.value, -config.clip_eps, config.clip_eps)
    vl = 0.5 * jnp.mean(jnp.maximum((value - batch.target) ** 2, (v_clipped - batch.target) ** 2))
    ent = jnp.mean(policy.space.entropy(d))
    kl = jnp.mean((ratio - 1.0) - (logp - batch.log_prob))
    return pl + config.vf_coef * vl - config.ent_coef * ent, (pl, vl, ent, kl)


def make_iteration(env: SchedulerEnv, policy: SchedulerPolicy, config: PPOConfig):
    """``iteration(state) -> (state, IterationMetrics)``: one rollout + update (pure; jit it)."""
    optimizer = make_optimizer(config)

    def env_step(carry, _):
        params, env_state, key = carry
        key, k_act = jax.random.split(key)
        obs = jax.vmap(env.observe)(env_state)
        critic_in = jax.vmap(env.critic_features)(env_state)
        d = policy.dist(params, obs)
        action = dist_lib.sample(k_act, d)
        logp = dist_lib.log_prob(d, action)
        value = policy.value(params, obs, critic_in)
        if config.env_solves == "vmap":
            env_state, tr = jax.vmap(env.step)(env_state, action)
        else:
            env_state, tr = jax.lax.map(lambda pair: env.step(*pair), (env_state, action))
        return (params, env_state, key), (obs, critic_in, action, logp, value, tr)

    def update_minibatch(carry, batch):
        params, opt_state = carry
        grad_fn = jax.value_and_grad(lambda p: ppo_loss(policy, config, p, batch), has_aux=True)
        (_, aux), grads = grad_fn(params)
        updates, opt_state = optimizer.update(grads, opt_state, params)
        return (optax.apply_updates(params, updates), opt_state), aux

    def update_epoch(carry, key):
        params, opt_state, batch = carry
        n = config.steps_per_iteration
        perm = jax.random.permutation(key, n)
        shuffled = jax.tree_util.tree_map(lambda x: x[perm].reshape((config.minibatches, -1) + x.shape[1:]), batch)
        (params, opt_state), aux = jax.lax.scan(update_minibatch, (params, opt_state), shuffled)
        return (params, opt_state, batch), aux

    def iteration(state: TrainState) -> tuple[TrainState, IterationMetrics]:
        key, k_roll, k_upd = jax.random.split(state.key, 3)
        (_, env_state, _), (obs, critic_in, action, logp, value, tr) = jax.lax.scan(
            env_step, (state.params, state.env_state, k_roll), None, length=config.num_steps
        )
        last_value = policy.value(
            state.params, jax.vmap(env.observe)(env_state), jax.vmap(env.critic_features)(env_state)
        )
        adv, target = gae(tr.reward * config.reward_scale, value, tr.done, last_value, config.gamma, config.gae_lambda)
        flat = jax.tree_util.tree_map(
            lambda x: x.reshape((config.steps_per_iteration,) + x.shape[2:]),
            _Batch(obs, critic_in, action, logp, value, adv, target),
        )
        (params, opt_state, _), (pl, vl, ent, kl) = jax.lax.scan(
            update_epoch, (state.params, state.opt_state, flat), jax.random.split(k_upd, config.epochs)
        )
        episodes = jnp.sum(tr.done)
        safe = jnp.maximum(episodes, 1)
        metrics = IterationMetrics(
            reward=jnp.mean(tr.reward),
            task_reward=jnp.mean(tr.task_reward),
            T=jnp.mean(tr.T.astype(jnp.float32)),
            sigma_max=jnp.mean(tr.sigma_max),
            num_clipped=jnp.sum(tr.num_clipped),
            task_metrics_sum=jax.tree_util.tree_map(jnp.sum, tr.metrics),
            episodes=episodes,
            episode_task_return=jnp.where(episodes > 0, jnp.sum(tr.finished_task_return) / safe, jnp.nan),
            episode_return=jnp.where(episodes > 0, jnp.sum(tr.finished_return) / safe, jnp.nan),
            policy_loss=jnp.mean(pl),
            value_loss=jnp.mean(vl),
            entropy=jnp.mean(ent),
            approx_kl=jnp.mean(kl),
        )
        return TrainState(params, opt_state, env_state, key, state.iteration + 1), metrics

    return iteration


def evaluate_policy(env: SchedulerEnv, policy: SchedulerPolicy, params: Any, key: Array, num_envs: int, num_steps: int):
    """Mean augmented and task reward per step of ``params`` (sampled actions), for tests and curves.

    Runs ``num_envs`` fresh environments for ``num_steps`` steps with the given raw key.
    """
    k_env, k_act = jax.random.split(key)
    env_state = jax.vmap(env.reset)(jax.random.split(k_env, num_envs))

    def one(carry, k):
        obs = jax.vmap(env.observe)(carry)
        action = dist_lib.sample(k, policy.dist(params, obs))
        carry, tr = jax.vmap(env.step)(carry, action)
        return carry, (tr.reward, tr.task_reward, tr.T)

    _, (r, task_r, T) = jax.lax.scan(one, env_state, jax.random.split(k_act, num_steps))
    return jnp.mean(r), jnp.mean(task_r), jnp.mean(T.astype(jnp.float32))


def train(
    env: SchedulerEnv,
    policy: SchedulerPolicy,
    config: PPOConfig,
    *,
    state: TrainState | None = None,
    until: int | None = None,
    save: Callable[[TrainState], None] | None = None,
    save_every: int = 5,
    on_iteration: Callable[[TrainState, IterationMetrics], None] | None = None,
    progress: bool = False,
    desc: str = "ppo",
) -> TrainState:
    """The PPO training loop: iterations of :func:`make_iteration` (one ``jit``) until ``config.iterations``.

    Args:
      env: the environment of any :class:`~alpmbd.tasks.base.SchedulableTask`.
      policy: the scheduler policy (its action space is ``env``'s).
      config: the PPO settings (``iterations`` is the run's total).
      state: resume from this state (a loaded checkpoint; None: :func:`init_state`). Every
        iteration depends only on the state before it, so a resumed run equals an uninterrupted one.
      until: stop after this many iterations in all (None: ``config.iterations``), as if interrupted.
      save: called with the state every ``save_every`` iterations, after the last one and when
        interrupted (Ctrl-C, then re-raised) if iterations ran since the last call: write the
        checkpoint here.
      save_every: iterations between ``save`` calls, >= 1.
      on_iteration: called with ``(state, metrics)`` after every iteration (host-side: curves, logs).
      progress: a tqdm bar over the iterations (mean ``T``, ``sigma_max`` and episode return).

    Returns:
      The final :class:`TrainState`.
    """
    from tqdm import tqdm

    validation.check_int_at_least("save_every", save_every, 1)
    if state is None:
        state = init_state(env, policy, config)
    total = config.iterations if until is None else min(int(until), config.iterations)
    iteration = jax.jit(make_iteration(env, policy, config))
    unsaved = 0
    bar = tqdm(total=config.iterations, initial=int(state.iteration), desc=desc, unit="it", disable=not progress)
    try:
        while int(state.iteration) < total:
            state, metrics = iteration(state)
            unsaved += 1
            if on_iteration is not None:
                on_iteration(state, metrics)
            ret = float(metrics.episode_task_return)
            bar.set_postfix(
                T=f"{float(metrics.T):.1f}",
                sigma=f"{float(metrics.sigma_max):.2f}",
                ret="-" if ret != ret else f"{ret:.1f}",
            )
            bar.update(1)
            if save is not None and unsaved >= save_every:
                save(state)
                unsaved = 0
    except KeyboardInterrupt:
        if save is not None and unsaved:
            save(state)
        raise
    finally:
        bar.close()
    if save is not None and unsaved:
        save(state)
    return state

"""alpmbd.profiling: a compiled loop's kernels attributed to the named scopes they were fused from."""

import collections

import jax
import jax.numpy as jnp
import pytest

from alpmbd import methods, mpc, profiling, sampler
from alpmbd.tasks import vehicle


def _loop(x):
    def body(i, acc):
        with jax.named_scope("heavy"):
            a = jnp.sin(acc) * 2.0
        with jax.named_scope("light"):
            b = jnp.sum(a) + i
        return a + b

    return jax.lax.fori_loop(0, jnp.int32(x[0] > -10) * 7, body, x)  # a traced trip count: a while loop


def test_loop_kernels_name_the_scopes_their_operations_came_from():
    x = jnp.ones(257)
    kernels = profiling.loop_kernel_parts(jax.jit(_loop).lower(x).compile().as_text())
    parts = set().union(*kernels.values())
    assert {"heavy", "light"} <= parts
    assert all(sum(c.values()) > 0 for c in kernels.values())
    assert not any("jit(" in p or "/" in p for p in parts)  # top-level scopes only, transformation names dropped


def test_every_loop_kernel_is_in_the_profile_and_its_time_is_split_by_operation_count():
    x = jnp.ones(4096)
    f = jax.jit(_loop)
    jax.block_until_ready(f(x))
    kernels = profiling.loop_kernel_parts(f.lower(x).compile().as_text())
    durations = profiling.trace_us(lambda i: jax.block_until_ready(f(x)), 3)
    assert set(kernels) <= set(durations)  # the trace names its events as the compiled text names its kernels
    by_part = profiling.time_by_part(kernels, durations)
    assert sum(by_part.values()) == pytest.approx(sum(durations[k] for k in kernels))
    made_up = {"k1": collections.Counter({"a": 3, "b": 1}), "k2": collections.Counter({"b": 2})}
    assert profiling.time_by_part(made_up, {"k1": 8.0, "k2": 1.0}) == {"a": 6.0, "b": 3.0}


def test_the_sampler_and_the_vehicle_reward_name_their_parts():
    task = vehicle.make_task("s")
    method = methods.lp_mbd(1.8, num_samples=8)
    config = mpc.MPCConfig(horizon=6, sampler=method.config)
    step = jax.jit(lambda key, state, plan, T, s: mpc.plan_step(task, config, key, state, plan, T, s))
    hlo = (
        step.lower(
            jax.random.key(0), task.reset(), jnp.zeros((6, 2)), sampler.as_i32(3), sampler.as_f32_tree(method.schedule)
        )
        .compile()
        .as_text()
    )
    parts = set().union(*profiling.loop_kernel_parts(hlo).values())
    assert {"noise", "reward/rollout", "reward/track", "reward/collision", "weights"} <= parts


def test_a_module_without_a_loop_is_refused_in_one_sentence():
    hlo = jax.jit(lambda x: x * 2).lower(jnp.ones(3)).compile().as_text()
    with pytest.raises(ValueError, match="no while loop"):
        profiling.loop_kernel_parts(hlo)

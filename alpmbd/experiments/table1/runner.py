"""The compiled Runner: solvers, reset states and rollouts built once per process and shared by the cells.

A cell's solve is one compiled function of ``(solve_key, reset state, T, schedule)``, so it
compiles once per (task, method, ``N``, ``H``) and process; the reset and the rollout of one
action sequence (zero-action score, rescoring, renders) compile once per task and horizon.
On a CPU every compile uses :meth:`Runner.compiler_options`.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from alpmbd import methods as methods_lib
from alpmbd import provenance
from alpmbd.experiments.common import json_float
from alpmbd.experiments.table1.cells import RESULT_FORMAT, cell_key
from alpmbd.experiments.table1.config import Budget, Table1Config, make_method


class Runner:
    """Compiled solvers, reset states and rollouts, built once per process and reused across cells.

    Args:
      mesh: the device mesh the sample axis is sharded over
        (:func:`alpmbd.tasks.brax_tasks.sample_mesh`).
      fast_compile: see :class:`Table1Config`.
      optimize: False compiles with XLA's backend optimization level 0 on a CPU: less
        compile time, the same numbers, much slower rollouts (``docs/brax.md``); only for
        tiny budgets where compiling dominates (the tests).
      threads: threads of the ``mujoco`` backend's rollout pool (None: every usable core).
    """

    def __init__(self, mesh, fast_compile: bool = True, optimize: bool = True, threads: int | None = None) -> None:
        self.mesh = mesh
        self.threads = threads
        self.fast_compile = fast_compile
        self.optimize = optimize
        self._tasks: dict = {}
        self._solvers: dict = {}
        self._resets: dict = {}
        self._rollouts: dict = {}
        # what every cell of this runner records of its origin: the code this process loaded (not in the
        # cell key, so a resume reuses cells of older code) and whose cores its timings are
        self._origin = {"code_revision": provenance.code_revision(), "machine": provenance.machine()}

    @property
    def num_devices(self) -> int:
        """Devices in the mesh."""
        return int(self.mesh.devices.size)

    @property
    def platform(self) -> str:
        """``cpu``, ``gpu`` or ``tpu``."""
        return self.mesh.devices.flat[0].platform

    def compiler_options(self) -> dict:
        """XLA options of every compile (CPU only: see ``fast_compile`` and ``optimize``)."""
        options: dict = {}
        if self.platform == "cpu":
            if self.fast_compile:
                options["xla_cpu_use_fusion_emitters"] = False
            if not self.optimize:
                options["xla_backend_optimization_level"] = 0
        return options

    def task(self, name: str, backend: str | None = None):
        """The :class:`~alpmbd.tasks.brax_tasks.BraxTask` (cached)."""
        from alpmbd.tasks import brax_tasks

        if (name, backend) not in self._tasks:
            self._tasks[(name, backend)] = brax_tasks.make_task(name, backend, threads=self.threads)
        return self._tasks[(name, backend)]

    def _replicated(self, tree):
        import jax
        from jax.sharding import NamedSharding
        from jax.sharding import PartitionSpec as P

        return jax.device_put(tree, NamedSharding(self.mesh, P()))

    def reset_state(self, task, seed: int):
        """The reset state of ``seed`` (replicated over the mesh)."""
        import jax

        from alpmbd.tasks import brax_tasks

        key = brax_tasks.problem_keys(seed)[0]
        if task not in self._resets:
            self._resets[task] = jax.jit(task.reset).lower(key).compile(self.compiler_options())
        return self._replicated(self._resets[task](key))

    def rollout(self, task, state0, U) -> tuple[np.ndarray, bool, Any]:
        """``(rewards (H,), finite, pipeline states (H, ...))`` of one action sequence ``U`` ``(H, nu)``.

        Compiled once per task and horizon; it serves both the scores and the renders.
        """
        import jax
        import jax.numpy as jnp

        U = self._replicated(jnp.asarray(U, jnp.float32))
        key = (task, U.shape)
        if key not in self._rollouts:
            fn = jax.jit(lambda s0, U: task.rollout(s0, U, keep_states=True))
            self._rollouts[key] = fn.lower(state0, U).compile(self.compiler_options())
        rewards, ok, states = self._rollouts[key](state0, U)
        return np.asarray(rewards), bool(ok), states

    def score(self, task, state0, U) -> float:
        """Per-step reward of one action sequence ``U`` ``(H, nu)``: the mean reward, NaN if not finite."""
        rewards, ok, _ = self.rollout(task, state0, U)
        return float(np.mean(rewards, dtype=np.float32)) if ok else math.nan

    def solver(self, task, method: methods_lib.Method, budget: Budget, state0) -> tuple[Any, float, bool]:
        """``(compiled solve, compile seconds, compiled by this call)`` for one task and method.

        The compiled function maps ``(solve_key, state0, T, schedule)`` to a
        :class:`~alpmbd.sampler.SampleResult`; seeds and ``T`` are arguments, so it compiles
        once per (task, method, N, H).
        """
        import jax
        import jax.numpy as jnp

        from alpmbd import sampler

        key = (task, method.name, method.config, budget.horizon)
        if key in self._solvers:
            compiled, seconds = self._solvers[key]
            return compiled, seconds, False
        H, nu, config, mesh = budget.horizon, task.nu, method.config, self.mesh

        def solve(solve_key, s0, T, schedule):
            reward_fn = task.reward_fn(s0, mesh)
            return sampler.sample(reward_fn, solve_key, jnp.zeros((H, nu), jnp.float32), T, schedule, config)

        args = self._solve_args(jax.random.key(0), state0, budget.T, method.schedule)
        start = time.perf_counter()
        compiled = jax.jit(solve).lower(*args).compile(self.compiler_options())
        seconds = time.perf_counter() - start
        self._solvers[key] = (compiled, seconds)
        return compiled, seconds, True

    def _solve_args(self, solve_key, state0, T: int, schedule):
        import jax
        import jax.numpy as jnp

        schedule = jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float32), schedule)
        return self._replicated((solve_key, state0, jnp.asarray(T, jnp.int32), schedule))

    def run_cell(self, config: Table1Config, task_name: str, method_name: str, seed: int) -> dict:
        """Solve one cell; returns its JSON record (see :func:`~alpmbd.experiments.table1.cells.read_cell`)."""
        import jax
        import jax.numpy as jnp

        from alpmbd import sampler
        from alpmbd.tasks import brax_tasks

        task = self.task(task_name, config.backend)
        budget = config.budget
        method = make_method(method_name, config.method_params(method_name), budget, config.temperature_of(task))
        init = jnp.zeros((budget.horizon, task.nu), jnp.float32)
        sampler.check_inputs(init, budget.T, method.schedule)
        state0 = self.reset_state(task, seed)
        compiled, compile_s, compiled_here = self.solver(task, method, budget, state0)
        args = self._solve_args(brax_tasks.problem_keys(seed)[1], state0, budget.T, method.schedule)
        start = time.perf_counter()
        result = jax.block_until_ready(compiled(*args))
        solve_s = time.perf_counter() - start
        info = result.info
        actions = np.asarray(result.mean, np.float32)
        return {
            "key": cell_key(config, task, method_name, seed),
            "result_format": RESULT_FORMAT,
            "score": json_float(info.final_reward),
            "best_sample_reward": json_float(info.best_reward),
            "zero_action_score": json_float(self.score(task, state0, init)),
            "num_nonfinite_samples": int(info.num_nonfinite),
            "actions": actions.tolist(),
            "history": history_record(info.history),
            "solve_s": solve_s,
            "compile_s": compile_s,
            "compiled_in_this_cell": compiled_here,
            "devices": self.num_devices,
            "platform": self.platform,
            "threads": task.engine.threads if task.backend == "mujoco" else None,
            "finished_at": time.strftime("%Y-%m-%dT%H:%M:%S"),
            **self._origin,
        }


_UNIT_RUNNERS: dict = {}
"""This process's :class:`Runner` per ``(devices, fast_compile, threads)``, built by the first unit that needs it."""


def run_cell_unit(config: Table1Config, task_name: str, method_name: str, seed: int) -> dict:
    """One cell as a unit of an executor (:mod:`alpmbd.experiments.executor`): :meth:`Runner.run_cell` on this
    process's own runner, so a worker compiles each solver once for all the cells it is given.

    The mujoco backend's threads are ``config.threads``, else the cores the unit declared.
    """
    from alpmbd.experiments import executor
    from alpmbd.tasks import brax_tasks

    threads = config.threads if config.threads is not None else executor.unit_cores()
    key = (config.devices, config.fast_compile, threads)
    if key not in _UNIT_RUNNERS:
        _UNIT_RUNNERS[key] = Runner(brax_tasks.sample_mesh(config.devices), config.fast_compile, threads=threads)
    return _UNIT_RUNNERS[key].run_cell(config, task_name, method_name, seed)


def history_record(hist) -> dict:
    """A solve's per-level history as JSON: level, proposal std, best and mean finite sample reward.

    ``hist`` is the sampler's :class:`~alpmbd.sampler.History` (``rewards`` ``(C, N)``, ``C = T - 1`` levels);
    non-finite rewards are left out of the best and mean, a level without any is None.
    """
    rewards = np.asarray(hist.rewards, np.float64)
    finite = np.isfinite(rewards)
    best = np.where(finite.any(1), np.max(np.where(finite, rewards, -np.inf), axis=1), np.nan)
    mean = np.where(finite.any(1), np.sum(np.where(finite, rewards, 0.0), 1) / np.maximum(finite.sum(1), 1), np.nan)
    return {
        "level": np.asarray(hist.level).tolist(),
        "proposal_std": [json_float(v) for v in np.asarray(hist.std)],
        "best_sample_reward": [json_float(v) for v in best],
        "mean_sample_reward": [json_float(v) for v in mean],
    }

"""Paper Table I: open-loop Brax trajectory optimization with CEM, MPPI, VP-MBD and LP-MBD.

Every ``(task, method, seed)`` *cell* optimizes ``H`` actions from the seed's reset state
with the same budget ``(N, T, H)`` for every method, and is written to its own JSON file
(atomically: temporary file, then rename). A sweep skips the cells already on disk, so an
interrupted sweep resumes where it stopped and cells can run in separate processes
(``--tasks``/``--methods``/``--seeds`` into one ``--out``); a corrupt or stale cell file is
run again. The table is then assembled from the cell files:

* ``table1.md`` / ``table1.json``: mean +- std (over seeds) of the per-step reward of the
  final action sequence, best method per row in bold, solve and compile seconds per cell,
  and the paper's own Table I in a separate block;
* ``render/<task>-<method>.html``: Brax's HTML viewer of the final trajectory (first seed);
* ``convergence.png``: best and mean sample reward per level, every method, first seed;
* ``config.json``: the budget, methods' parameters, tasks' backends and temperatures.

Layout of the output folder: ``cells/<task>/<method>-seed<k>.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from alpmbd import methods as methods_lib
from alpmbd import schedules, validation

SCALES = ("quick", "paper")
METHOD_ORDER = ("cem", "mppi", "vp", "lp")
METHOD_LABEL = {"cem": "CEM", "mppi": "MPPI", "vp": "VP-MBD", "lp": "LP-MBD"}
TASK_LABEL = {
    "ant": "Ant",
    "hopper": "Hopper",
    "halfcheetah": "HalfCheetah",
    "walker2d": "Walker2D",
    "reacher": "Reacher",
    "pusher": "Pusher",
}
TABLE_TASK_ORDER = ("ant", "hopper", "halfcheetah", "walker2d", "reacher", "pusher")
"""Row order of the paper's Table I."""

PAPER_TABLE = {
    "ant": {
        "cem": (3.80, 0.43, True),
        "mppi": (2.06, 0.44, False),
        "vp": (3.67, 0.29, False),
        "lp": (3.76, 0.15, False),
    },
    "hopper": {
        "cem": (2.24, 0.05, False),
        "mppi": (2.31, 0.05, False),
        "vp": (2.74, 0.03, False),
        "lp": (2.74, 0.01, True),
    },
    "halfcheetah": {
        "cem": (1.65, 2.33, False),
        "mppi": (2.10, 0.11, False),
        "vp": (2.53, 0.31, False),
        "lp": (2.73, 0.12, True),
    },
    "walker2d": {
        "cem": (2.07, 0.02, False),
        "mppi": (2.08, 0.04, False),
        "vp": (2.31, 0.02, False),
        "lp": (2.36, 0.02, True),
    },
    "reacher": {
        "cem": (-0.28, 0.04, False),
        "mppi": (-0.81, 0.06, False),
        "vp": (-0.17, 0.04, True),
        "lp": (-0.17, 0.04, True),
    },
    "pusher": {
        "cem": (-0.95, 0.11, False),
        "mppi": (-3.47, 0.26, False),
        "vp": (-0.53, 0.11, True),
        "lp": (-0.74, 0.10, False),
    },
}
"""The paper's Table I (``shared/paper/alp-mbd.tex``): ``(mean, std, bold in the paper)``
of the per-step reward over 5 seeds, ``N = 2048, T = 100, H = 50``."""


@dataclasses.dataclass(frozen=True)
class Budget:
    """Samples per level ``N``, noise levels ``T`` (``T - 1`` iterations) and horizon ``H``."""

    num_samples: int
    T: int
    horizon: int

    def __post_init__(self) -> None:
        validation.check_int_at_least("samples (N)", self.num_samples, 1)
        validation.check_int_at_least("T", self.T, 2)
        validation.check_int_at_least("horizon (H)", self.horizon, 1)

    @property
    def env_steps(self) -> int:
        """Environment steps of one solve: ``N H (T - 1)`` samples plus the final sequence's ``H``."""
        return self.num_samples * self.horizon * (self.T - 1) + self.horizon


PAPER = Budget(num_samples=2048, T=100, horizon=50)
QUICK = Budget(num_samples=192, T=12, horizon=50)
"""Quick scale: the whole 6 x 4 x 5 table within 2 hours on a 2-core CPU (``docs/brax.md``)."""
BUDGETS = {"quick": QUICK, "paper": PAPER}


@dataclasses.dataclass(frozen=True)
class Table1Config:
    """One Table I sweep.

    Attributes:
      scale: ``quick`` or ``paper`` (the budget, unless overridden below).
      tasks: tasks to run (rows), from :data:`alpmbd.tasks.brax_tasks.TASKS`.
      methods: methods to run (columns), from ``cem, mppi, vp, lp``.
      seeds: seeds ``0 .. seeds-1`` per (task, method), >= 1.
      devices: devices the sample axis is sharded over (None: all that JAX sees).
      backend: Brax backend for every task (None: each task's default).
      temperature: weighting temperature for every task (None: each task's own,
        :data:`alpmbd.tasks.brax_tasks.TEMPERATURE`).
      num_samples, T, horizon: overrides of the scale's budget (None: keep).
      sigma_max: LP-MBD's top std.
      beta0, beta1: VP-MBD's schedule.
      sigma: MPPI's constant std and CEM's initial std.
      elite_fraction: CEM's elite fraction.
      fast_compile: on a CPU, compile with XLA's ``xla_cpu_use_fusion_emitters=False``
        (about a third less compile time at the same speed; ``docs/brax.md``).
      render: write the HTML renders and the convergence plot.
    """

    scale: str = "quick"
    tasks: tuple[str, ...] = ("ant", "halfcheetah", "hopper", "walker2d", "reacher", "pusher")
    methods: tuple[str, ...] = METHOD_ORDER
    seeds: int = 5
    devices: int | None = None
    backend: str | None = None
    temperature: float | None = None
    num_samples: int | None = None
    T: int | None = None
    horizon: int | None = None
    sigma_max: float = schedules.DEFAULT_SIGMA_MAX
    beta0: float = schedules.DEFAULT_BETA0
    beta1: float = schedules.DEFAULT_BETA1
    sigma: float = methods_lib.DEFAULT_BASELINE_SIGMA
    elite_fraction: float = 0.1
    fast_compile: bool = True
    render: bool = True

    def __post_init__(self) -> None:
        from alpmbd.tasks import brax_tasks

        validation.check_choice("scale", self.scale, SCALES)
        if not self.tasks:
            raise validation.InputError("tasks must name at least one task.")
        for task in self.tasks:
            validation.check_choice("task", task, brax_tasks.TASKS)
        if not self.methods:
            raise validation.InputError("methods must name at least one method.")
        for method in self.methods:
            validation.check_choice("method", method, METHOD_ORDER)
        if len(set(self.tasks)) != len(self.tasks) or len(set(self.methods)) != len(self.methods):
            raise validation.InputError("tasks and methods must not repeat a name.")
        validation.check_int_at_least("seeds", self.seeds, 1)
        if self.devices is not None:
            validation.check_int_at_least("devices", self.devices, 1)
        if self.backend is not None:
            validation.check_choice("backend", self.backend, brax_tasks.BACKENDS)
        if self.temperature is not None:
            validation.check_positive("temperature", self.temperature)
        self.budget  # noqa: B018  (checks N, T, H)
        validation.check_positive("sigma_max", self.sigma_max)
        validation.check_open_interval("beta0", self.beta0, 0.0, 1.0)
        validation.check_open_interval("beta1", self.beta1, 0.0, 1.0)
        validation.check_positive("sigma", self.sigma)
        validation.check_half_open_interval("elite_fraction", self.elite_fraction, 0.0, 1.0)

    @property
    def budget(self) -> Budget:
        """The scale's budget with the overrides applied."""
        base = BUDGETS[self.scale]
        return Budget(
            num_samples=base.num_samples if self.num_samples is None else self.num_samples,
            T=base.T if self.T is None else self.T,
            horizon=base.horizon if self.horizon is None else self.horizon,
        )

    def temperature_of(self, task) -> float:
        """The temperature used on ``task`` (a :class:`~alpmbd.tasks.brax_tasks.BraxTask`)."""
        return task.temperature if self.temperature is None else float(self.temperature)

    def method_params(self, method: str) -> dict:
        """Schedule/weighting parameters of ``method`` (the same for every task)."""
        if method == "vp":
            return {"beta0": self.beta0, "beta1": self.beta1}
        if method == "lp":
            return {"sigma_max": self.sigma_max}
        if method == "mppi":
            return {"sigma": self.sigma}
        return {"sigma": self.sigma, "elite_fraction": self.elite_fraction}


def make_method(method: str, params: dict, budget: Budget, temperature: float) -> methods_lib.Method:
    """The sampler method of one column: ``N`` samples, ``T - 1`` levels of history, the task's temperature."""
    common = {"num_samples": budget.num_samples, "temperature": temperature, "history": budget.T - 1}
    return methods_lib.make_method(method, **params, **common)


def cell_path(out: Path, task: str, method: str, seed: int) -> Path:
    """Where the cell ``(task, method, seed)`` lives under ``out``."""
    return out / "cells" / task / f"{method}-seed{seed}.json"


def _cell_key(config: Table1Config, task, method: str, seed: int) -> dict:
    b = config.budget
    return {
        "task": task.name,
        "backend": task.backend,
        "method": method,
        "seed": int(seed),
        "N": b.num_samples,
        "T": b.T,
        "H": b.horizon,
        "temperature": config.temperature_of(task),
        "params": config.method_params(method),
    }


def _atomic_write_text(path: Path, text: str) -> None:
    from alpmbd.io import atomic_write

    atomic_write(path, lambda f: f.write(text.encode()))


def _json_float(x: Any) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def read_cell(path: Path, key: dict) -> dict | None:
    """The cell at ``path`` if it is complete and belongs to ``key``; None if missing, corrupt or stale."""
    try:
        cell = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(cell, dict) or cell.get("key") != key:
        return None
    required = ("score", "actions", "history", "solve_s", "compile_s", "zero_action_score")
    return cell if all(k in cell for k in required) else None


class Runner:
    """Compiled solvers, reset states and rollouts, built once per process and reused across cells.

    Args:
      mesh: the device mesh the sample axis is sharded over
        (:func:`alpmbd.tasks.brax_tasks.sample_mesh`).
      fast_compile: see :class:`Table1Config`.
      optimize: False compiles with XLA's backend optimization level 0 on a CPU: less
        compile time, the same numbers, much slower rollouts (``docs/brax.md``); only for
        tiny budgets where compiling dominates (the tests).
    """

    def __init__(self, mesh, fast_compile: bool = True, optimize: bool = True) -> None:
        self.mesh = mesh
        self.fast_compile = fast_compile
        self.optimize = optimize
        self._tasks: dict = {}
        self._solvers: dict = {}
        self._resets: dict = {}
        self._rollouts: dict = {}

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
            self._tasks[(name, backend)] = brax_tasks.make_task(name, backend)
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
        """Solve one cell; returns its JSON record (see :func:`read_cell`)."""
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
        hist = info.history
        rewards = np.asarray(hist.rewards, np.float64)
        finite = np.isfinite(rewards)
        best = np.where(finite.any(1), np.max(np.where(finite, rewards, -np.inf), axis=1), np.nan)
        mean = np.where(finite.any(1), np.sum(np.where(finite, rewards, 0.0), 1) / np.maximum(finite.sum(1), 1), np.nan)
        actions = np.asarray(result.mean, np.float32)
        return {
            "key": _cell_key(config, task, method_name, seed),
            "score": _json_float(info.final_reward),
            "best_sample_reward": _json_float(info.best_reward),
            "zero_action_score": _json_float(self.score(task, state0, init)),
            "num_nonfinite_samples": int(info.num_nonfinite),
            "actions": actions.tolist(),
            "history": {
                "level": np.asarray(hist.level).tolist(),
                "proposal_std": [_json_float(v) for v in np.asarray(hist.std)],
                "best_sample_reward": [_json_float(v) for v in best],
                "mean_sample_reward": [_json_float(v) for v in mean],
            },
            "solve_s": solve_s,
            "compile_s": compile_s,
            "compiled_in_this_cell": compiled_here,
            "devices": self.num_devices,
            "platform": self.platform,
            "finished_at": time.strftime("%Y-%m-%dT%H:%M:%S"),
        }


def _config_record(config: Table1Config, runner: Runner) -> dict:
    import jax

    from alpmbd.tasks import brax_tasks

    tasks = {}
    for name in config.tasks:
        task = runner.task(name, config.backend)
        tasks[name] = {
            "backend": task.backend,
            "temperature": config.temperature_of(task),
            "nu": task.nu,
            "dt": task.dt,
        }
    return {
        "experiment": "table1",
        "config": dataclasses.asdict(config),
        "budget": dataclasses.asdict(config.budget) | {"env_steps_per_cell": config.budget.env_steps},
        "methods": {m: config.method_params(m) for m in config.methods},
        "tasks": tasks,
        "reward": "mean per-step reward of the final action sequence over the horizon",
        "seeds": "seed k: reset state from split(key(k))[0], sampler noise from split(key(k))[1]",
        "devices": runner.num_devices,
        "platform": runner.platform,
        "compiler_options": runner.compiler_options(),
        "versions": {
            "jax": jax.__version__,
            "python": platform.python_version(),
            "brax": _version("brax"),
            "alpmbd": _version("alpmbd"),
        },
        "mesh_axis": brax_tasks.SAMPLE_AXIS,
    }


def _version(package: str) -> str | None:
    from importlib import metadata

    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def _stats(values: list) -> dict:
    vals = [v for v in values if v is not None]
    if not vals:
        return {"mean": None, "std": None, "n": 0}
    return {"mean": float(np.mean(vals)), "std": float(np.std(vals)), "n": len(vals)}


def assemble(config: Table1Config, cells: dict) -> dict:
    """The table from cell records ``{(task, method, seed): record}``: per-row stats and the best method."""
    rows = {}
    for task in config.tasks:
        row = {}
        for method in config.methods:
            recs = [cells.get((task, method, s)) for s in range(config.seeds)]
            recs = [r for r in recs if r is not None]
            row[method] = {
                "score": _stats([r["score"] for r in recs]),
                "per_seed": [r["score"] for r in recs],
                "seeds_done": len(recs),
                "nonfinite_finals": sum(r["score"] is None for r in recs),
                "best_sample_reward": _stats([r["best_sample_reward"] for r in recs]),
                "solve_s": _stats([r["solve_s"] for r in recs]),
                "compile_s": max((r["compile_s"] for r in recs), default=None),
                "devices": sorted({r["devices"] for r in recs}),
            }
        zero_by_seed = {}  # the zero-action score depends on the seed only
        for m in config.methods:
            for s in range(config.seeds):
                if (r := cells.get((task, m, s))) is not None:
                    zero_by_seed[s] = r["zero_action_score"]
        means = {m: row[m]["score"]["mean"] for m in config.methods if row[m]["score"]["mean"] is not None}
        best_value = max((round(v, 2) for v in means.values()), default=None)
        best = [m for m, v in means.items() if round(v, 2) == best_value]
        rows[task] = {
            "methods": row,
            "best": best,
            "zero_action": _stats([zero_by_seed[s] for s in sorted(zero_by_seed)]),
        }
    return rows


def _fmt(stats: dict) -> str:
    if stats["mean"] is None:
        return "n/a"
    return f"{stats['mean']:.2f} ± {stats['std']:.2f}"


def format_markdown(config: Table1Config, rows: dict, meta: dict) -> str:
    """``table1.md``: our table (bold = best mean per row at 2 decimals), timings, the paper's table."""
    b = config.budget
    tasks = [t for t in TABLE_TASK_ORDER if t in config.tasks]
    config = dataclasses.replace(config, methods=tuple(m for m in METHOD_ORDER if m in config.methods))
    head = "| Task | " + " | ".join(METHOD_LABEL[m] for m in config.methods) + " | zero actions |"
    sep = "|---" * (len(config.methods) + 2) + "|"
    lines = [
        "# Table I: per-step reward of open-loop trajectory optimization on Brax",
        "",
        f"Measured by `alpmbd table1` ({config.scale} scale): N = {b.num_samples} samples, T = {b.T} levels "
        f"({b.T - 1} iterations), H = {b.horizon}, the same for every method; mean ± std over "
        f"{config.seeds} seeds (population std); bold = best mean in the row (to 2 decimals). "
        f"Devices: {meta['devices']} x {meta['platform']}.",
        "",
        head,
        sep,
    ]
    for task in tasks:
        row = rows[task]
        cells = []
        for m in config.methods:
            text = _fmt(row["methods"][m]["score"])
            n = row["methods"][m]["seeds_done"]
            if n < config.seeds:
                text += f" ({n}/{config.seeds} seeds)"
            cells.append(f"**{text}**" if m in row["best"] else text)
        lines.append(f"| {TASK_LABEL[task]} | " + " | ".join(cells) + f" | {_fmt(row['zero_action'])} |")
    lines += [
        "",
        "Wall time per cell: solve seconds (mean over seeds, after compile) / compile seconds (once per task and "
        "method in a process).",
        "",
        "| Task | " + " | ".join(METHOD_LABEL[m] for m in config.methods) + " |",
        "|---" * (len(config.methods) + 1) + "|",
    ]
    for task in tasks:
        cells = []
        for m in config.methods:
            r = rows[task]["methods"][m]
            if r["solve_s"]["mean"] is None:
                cells.append("n/a")
            else:
                cells.append(f"{r['solve_s']['mean']:.1f} s / {r['compile_s']:.1f} s")
        lines.append(f"| {TASK_LABEL[task]} | " + " | ".join(cells) + " |")
    if meta.get("sweep_wall_s") is not None:
        lines += [
            "",
            f"This invocation: {meta['cells_run']} cells run, {meta['cells_reused']} reused from disk, "
            f"{meta['sweep_wall_s']:.0f} s wall in total (compiles, renders and plots included).",
        ]
    lines += [
        "",
        "## The paper's Table I (for reference; not measured here)",
        "",
        "From `shared/paper/alp-mbd.tex`, Table I: N = 2048, T = 100, H = 50, 5 seeds; bold as in the paper.",
        "",
        "| Task | CEM | MPPI | VP-MBD | LP-MBD |",
        "|---|---|---|---|---|",
    ]
    for task in TABLE_TASK_ORDER:
        cells = []
        for m in METHOD_ORDER:
            mean, std, bold = PAPER_TABLE[task][m]
            text = f"{mean:.2f} ± {std:.2f}"
            cells.append(f"**{text}**" if bold else text)
        lines.append(f"| {TASK_LABEL[task]} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot_convergence(config: Table1Config, cells: dict, seed: int, path: Path) -> bool:
    """Best (solid) and mean (dashed) sample reward per level for every method on ``seed``; False if no data."""
    tasks = [t for t in TABLE_TASK_ORDER if t in config.tasks]
    have = [t for t in tasks if any((t, m, seed) in cells for m in config.methods)]
    if not have:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = min(3, len(have))
    rows = math.ceil(len(have) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.4 * rows), squeeze=False)
    colors = {"cem": "tab:gray", "mppi": "tab:orange", "vp": "tab:blue", "lp": "tab:red"}
    for ax, task in zip(axes.flat, have, strict=False):
        for m in config.methods:
            rec = cells.get((task, m, seed))
            if rec is None:
                continue
            h = rec["history"]
            it = np.arange(1, len(h["level"]) + 1)
            best = np.array([np.nan if v is None else v for v in h["best_sample_reward"]])
            mean = np.array([np.nan if v is None else v for v in h["mean_sample_reward"]])
            ax.plot(it, best, "-", color=colors[m], label=f"{METHOD_LABEL[m]} best")
            ax.plot(it, mean, "--", color=colors[m], alpha=0.7, label=f"{METHOD_LABEL[m]} mean")
        ax.set_title(f"{TASK_LABEL[task]} (seed {seed})")
        ax.set_xlabel("iteration (level T-1 down to 1)")
        ax.set_ylabel("per-step reward of the samples")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(have) :]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7, loc="best")
    b = config.budget
    fig.suptitle(f"Table I convergence: N={b.num_samples}, T={b.T}, H={b.horizon}")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return True


def render_cells(config: Table1Config, runner: Runner, cells: dict, seed: int, out: Path) -> list[str]:
    """Brax HTML renders of every method's final trajectory on ``seed``; returns the files written."""
    written = []
    for task_name in config.tasks:
        task = runner.task(task_name, config.backend)
        state0 = runner.reset_state(task, seed)
        for m in config.methods:
            rec = cells.get((task_name, m, seed))
            if rec is None:
                continue
            _, _, states = runner.rollout(task, state0, np.asarray(rec["actions"], np.float32))
            path = out / "render" / f"{task_name}-{m}.html"
            _atomic_write_text(path, task.render_html(state0, states))
            written.append(str(path))
    return written


def run(config: Table1Config, out: Path, progress: bool = True, runner: Runner | None = None) -> dict:
    """Run (or resume) the sweep into ``out`` and write the table; returns the ``table1.json`` payload.

    Raises:
      InputError: bad configuration, too few devices, a budget that does not fit in
        memory, or an ``out`` folder holding a sweep with a different budget.
    """
    from tqdm import tqdm

    from alpmbd.tasks import brax_tasks

    start = time.perf_counter()
    if runner is None:
        runner = Runner(brax_tasks.sample_mesh(config.devices), config.fast_compile)
    budget = config.budget
    for name in config.tasks:  # every task's memory before any work
        brax_tasks.check_memory(
            runner.task(name, config.backend), budget.num_samples, budget.horizon, budget.T - 1, runner.mesh
        )
    out.mkdir(parents=True, exist_ok=True)
    record = _config_record(config, runner)
    _check_same_sweep(out / "config.json", record)
    _atomic_write_text(out / "config.json", json.dumps(record, indent=2))

    todo, cells, unreadable = [], {}, []
    for task_name in config.tasks:
        task = runner.task(task_name, config.backend)
        for m in config.methods:
            for s in range(config.seeds):
                path = cell_path(out, task_name, m, s)
                rec = read_cell(path, _cell_key(config, task, m, s))
                if rec is None:
                    todo.append((task_name, m, s))
                    if path.exists():
                        unreadable.append(str(path))
                else:
                    cells[(task_name, m, s)] = rec
    total = len(config.tasks) * len(config.methods) * config.seeds
    with tqdm(total=total, initial=total - len(todo), desc="table1", unit="cell", disable=not progress) as bar:
        for path in unreadable:
            bar.write(f"table1: {path} is corrupt or from another budget; running that cell again.")
        for task_name, m, s in todo:
            bar.set_description(f"table1 {task_name}/{m}/seed{s}")
            rec = runner.run_cell(config, task_name, m, s)
            _atomic_write_text(cell_path(out, task_name, m, s), json.dumps(rec, indent=1, allow_nan=False))
            cells[(task_name, m, s)] = rec
            score = "non-finite" if rec["score"] is None else f"{rec['score']:.3f}"
            bar.set_postfix_str(f"score {score}, {rec['solve_s']:.1f} s")
            bar.update(1)

    files = {
        "table_md": str(out / "table1.md"),
        "table_json": str(out / "table1.json"),
        "config": str(out / "config.json"),
    }
    if config.render:
        if plot_convergence(config, cells, 0, out / "convergence.png"):
            files["convergence"] = str(out / "convergence.png")
        files["renders"] = render_cells(config, runner, cells, 0, out)
    rows = assemble(config, cells)
    meta = {
        "devices": runner.num_devices,
        "platform": runner.platform,
        "cells_run": len(todo),
        "cells_reused": total - len(todo),
        "cells_rerun_unreadable": unreadable,
        "sweep_wall_s": time.perf_counter() - start,
    }
    payload = {
        "experiment": "table1",
        "scale": config.scale,
        "budget": dataclasses.asdict(budget),
        "tasks": list(config.tasks),
        "methods": list(config.methods),
        "seeds": config.seeds,
        "rows": rows,
        "paper": {
            "source": "shared/paper/alp-mbd.tex, Table I (N=2048, T=100, H=50, 5 seeds)",
            "rows": {
                t: {m: {"mean": v[0], "std": v[1], "bold": v[2]} for m, v in r.items()} for t, r in PAPER_TABLE.items()
            },
        },
        "files": files,
    } | meta
    _atomic_write_text(out / "table1.json", json.dumps(payload, indent=2, allow_nan=False))
    _atomic_write_text(out / "table1.md", format_markdown(config, rows, meta))
    return payload


def _sweep_identity(record: dict) -> dict:
    cfg = record["config"]
    fields = ("sigma_max", "beta0", "beta1", "sigma", "elite_fraction", "backend", "temperature")
    return {"budget": {k: record["budget"][k] for k in ("num_samples", "T", "horizon")}} | {k: cfg[k] for k in fields}


def _check_same_sweep(path: Path, record: dict) -> None:
    try:
        old = json.loads(path.read_text())
        old_identity = _sweep_identity(old)
    except (OSError, ValueError, KeyError, TypeError):
        return  # no (readable) earlier config: nothing to protect
    new_identity = _sweep_identity(record)
    if old_identity != new_identity:
        diff = ", ".join(
            f"{k}: {old_identity[k]} -> {new_identity[k]}" for k in new_identity if old_identity[k] != new_identity[k]
        )
        raise validation.InputError(
            f"{path.parent} holds a table1 sweep with another budget or method parameters ({diff}); use another --out."
        )


def format_summary(payload: dict) -> str:
    """A short plain-text view of the table for the terminal."""
    methods = [m for m in METHOD_ORDER if m in payload["methods"]]
    lines = [f"{'task':<12} " + " ".join(f"{METHOD_LABEL[m]:>16}" for m in methods) + f" {'zero actions':>16}"]
    for task in [t for t in TABLE_TASK_ORDER if t in payload["tasks"]]:
        row = payload["rows"][task]
        cells = []
        for m in methods:
            text = _fmt(row["methods"][m]["score"]).replace("±", "+-")
            cells.append(f"{('*' + text) if m in row['best'] else text:>16}")
        lines.append(f"{task:<12} " + " ".join(cells) + f" {_fmt(row['zero_action']).replace('±', '+-'):>16}")
    b = payload["budget"]
    lines.append(
        f"(* = best; N={b['num_samples']}, T={b['T']}, H={b['horizon']}; {payload['cells_run']} cells run, "
        f"{payload['cells_reused']} reused; {payload['sweep_wall_s']:.0f} s)"
    )
    return "\n".join(lines)


def _split(value: str | None, name: str) -> tuple[str, ...] | None:
    if value is None:
        return None
    items = tuple(v.strip() for v in value.split(",") if v.strip())
    if not items:
        raise validation.InputError(f"--{name} must name at least one item, got {value!r}.")
    return items


def host_device_flags(num_devices: int, flags: str | None = None) -> str:
    """``XLA_FLAGS`` value that makes the CPU backend expose ``num_devices`` host devices.

    Put it in ``os.environ["XLA_FLAGS"]`` before JAX initializes its backends; an earlier
    ``--xla_force_host_platform_device_count`` in ``flags`` is replaced, other flags are kept.
    """
    validation.check_int_at_least("devices", num_devices, 1)
    kept = [f for f in (flags or "").split() if not f.startswith("--xla_force_host_platform_device_count")]
    return " ".join([*kept, f"--xla_force_host_platform_device_count={int(num_devices)}"])


def prepare_devices(devices: int | None) -> None:
    """Before JAX starts its backends: expose ``devices`` host devices (default: one per CPU core).

    Sets ``XLA_FLAGS=--xla_force_host_platform_device_count=K`` (CPU only; harmless on
    machines whose default backend is a GPU/TPU). Does nothing once a backend is up.
    """
    try:  # private, but the only way to ask; pinned jax has it
        from jax._src import xla_bridge

        if xla_bridge.backends_are_initialized():
            return
    except (ImportError, AttributeError):
        pass  # then set the flag anyway: it is harmless once the backend is up
    flags = os.environ.get("XLA_FLAGS", "")
    if devices is None and "--xla_force_host_platform_device_count" in flags:
        return  # the user chose already
    count = devices if devices is not None else (os.cpu_count() or 1)
    os.environ["XLA_FLAGS"] = host_device_flags(count, flags)


def _cmd(args: argparse.Namespace) -> int:
    if args.devices is not None:
        validation.check_int_at_least("--devices", args.devices, 1)
    defaults = Table1Config()
    config = Table1Config(
        scale=args.scale,
        tasks=_split(args.tasks, "tasks") or defaults.tasks,
        methods=_split(args.methods, "methods") or defaults.methods,
        seeds=args.seeds,
        devices=args.devices,
        backend=args.backend,
        temperature=args.temperature,
        num_samples=args.samples,
        T=args.T,
        horizon=args.horizon,
        render=not args.no_render,
    )
    prepare_devices(args.devices)  # after the checks, so bad input leaves XLA_FLAGS alone
    out = Path(args.out) if args.out else Path("runs") / f"table1-{time.strftime('%Y%m%d-%H%M%S')}"
    payload = run(config, out, progress=not args.quiet)
    print(format_summary(payload))
    print(f"table:   {out / 'table1.md'}\nresults: {out / 'table1.json'}\ncells:   {out / 'cells'}")
    if "convergence" in payload["files"]:
        print(f"figure:  {payload['files']['convergence']}\nrenders: {out / 'render'}")
    return 0


def add_subcommand(subparsers) -> None:
    """Register ``alpmbd table1`` (see the module docstring; ``--help`` lists the options)."""
    p = subparsers.add_parser("table1", help="the paper's Table I: open-loop Brax trajectory optimization")
    p.add_argument("--scale", default="quick", help="quick (N=192, T=12, H=50) or paper (N=2048, T=100, H=50) [quick]")
    p.add_argument(
        "--tasks", default=None, help="comma-separated: ant,halfcheetah,hopper,walker2d,reacher,pusher [all]"
    )
    p.add_argument("--methods", default=None, help="comma-separated: cem,mppi,vp,lp [all]")
    p.add_argument("--seeds", type=int, default=5, help="seeds 0..K-1 per task and method, >= 1 [5]")
    p.add_argument(
        "--devices",
        type=int,
        default=None,
        help="devices to shard samples over; on a CPU, host devices (one per core by default) [all]",
    )
    p.add_argument(
        "--backend",
        default=None,
        help="Brax backend for every task: positional, generalized, spring, mjx [each task's default]",
    )
    p.add_argument(
        "--temperature",
        type=float,
        default=None,
        help="weighting temperature for every task "
        "[each task's own: ant 0.1, halfcheetah 0.4, hopper 0.1, walker2d 0.1, reacher 1.0, pusher 1.0]",
    )
    p.add_argument("--samples", type=int, default=None, help="override N, samples per level")
    p.add_argument("--T", type=int, default=None, help="override T, noise levels (T-1 iterations), >= 2")
    p.add_argument("--horizon", type=int, default=None, help="override H, actions per sequence")
    p.add_argument("--no-render", action="store_true", help="skip the HTML renders and the convergence plot")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder [runs/table1-<time>]")
    p.set_defaults(func=_cmd)


if __name__ == "__main__":  # python -m alpmbd.experiments.table1 ...
    parser = argparse.ArgumentParser(prog="table1")
    add_subcommand(parser.add_subparsers(dest="command", required=True))
    parsed = parser.parse_args(["table1", *sys.argv[1:]])
    try:
        sys.exit(parsed.func(parsed))
    except validation.InputError as err:
        print(f"alpmbd table1: error: {err}", file=sys.stderr)
        sys.exit(2)

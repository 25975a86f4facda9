"""The ``mujoco`` backend (MuJoCo's C engine through ``mujoco.rollout``) of the Table I tasks.

Every task is built, reset, stepped and solved on a tiny budget; the per-step rewards equal
those of the ``mjx`` backend (the same model in JAX) over the first steps; results do not
depend on the thread count, the batch order or the chunking; ``pure_callback`` equals a
direct call; a diverging rollout scores NaN; bad input is one sentence. The ``generalized``
backend gets its own small test (``positional`` is tested in ``tests/test_brax_tasks.py``).
"""

import argparse
import json
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd import InputError, io, provenance
from alpmbd.experiments import table1
from alpmbd.experiments.table1 import report
from alpmbd.experiments.table1.cells import read_compact_book
from alpmbd.tasks import brax_tasks, mujoco_rollout

SOLVES = {
    "ant": ("cem", (64, 6, 10), 0.2),
    "hopper": ("lp", (64, 6, 10), 0.1),
    "halfcheetah": ("lp", (64, 6, 10), 0.3),
    "walker2d": ("lp", (128, 8, 20), 0.2),
    "reacher": ("cem", (128, 8, 50), 0.05),
    "pusher": ("cem", (128, 8, 50), 0.05),
}
"""Per task: (method, (N, T, H), least improvement over the all-zero sequence that counts as clear)."""
PARITY_STEPS = 5
PARITY_ATOL = 1e-4
"""Per-step rewards of ``mujoco`` (C, float64) and ``mjx`` (JAX, float32) agree to this over ``PARITY_STEPS``."""
PARITY_IN_CI = ("hopper", "reacher")
"""Tasks whose ``mjx`` parity runs by default (each compiles MJX's step: 7 to 17 s per task on the 2-core CPU);
``ALPMBD_MJX_PARITY=all`` runs all six (``docs/brax.md``)."""
LEAN = {"xla_cpu_use_fusion_emitters": False, "xla_backend_optimization_level": 0}


@pytest.fixture(scope="module")
def runner():
    return table1.Runner(brax_tasks.sample_mesh(1), optimize=False)


def _config(task: str, method: str, budget, **kwargs) -> table1.Table1Config:
    N, T, H = budget
    fields = {"seeds": 1, "render": False, "devices": 1, "backend": "mujoco"} | kwargs
    return table1.Table1Config(tasks=(task,), methods=(method,), num_samples=N, T=T, horizon=H, **fields)


@pytest.mark.parametrize("task", brax_tasks.TABLE_TASKS)
def test_every_task_is_built_reset_stepped_and_solved_clearly_above_zero_actions(runner, task):
    method, budget, margin = SOLVES[task]
    built = runner.task(task, "mujoco")
    spec = brax_tasks.TASK_SPECS[task]
    assert (built.backend, built.temperature, built.label) == ("mujoco", spec.temperature, spec.label)
    # the control period is the task's own on its default backend (Brax retunes the substeps)
    assert built.dt == pytest.approx({"reacher": 0.02, "hopper": 0.04, "walker2d": 0.04}.get(task, 0.05), rel=1e-6)
    state0 = runner.reset_state(built, 0)
    U = jax.random.uniform(jax.random.key(2), (3, built.nu), minval=-1, maxval=1)
    rewards, ok, states = runner.rollout(built, state0, U)
    assert ok and rewards.shape == (3,) and np.all(np.isfinite(rewards))
    assert states.q.shape == (3, built.engine.nq) and not np.allclose(states.q[0], states.q[2])

    cell = runner.run_cell(_config(task, method, budget), task, method, 0)
    assert cell["score"] is not None and cell["zero_action_score"] is not None
    assert cell["score"] > cell["zero_action_score"] + margin
    assert cell["key"]["backend"] == "mujoco" and cell["num_nonfinite_samples"] == 0
    rescored = runner.score(built, state0, np.asarray(cell["actions"], np.float32))
    assert rescored == pytest.approx(cell["score"], abs=1e-5)  # the sampler's callback and a direct rollout agree


@pytest.mark.parametrize("task", brax_tasks.TABLE_TASKS)
def test_rewards_equal_the_mjx_backend_over_the_first_steps(task):
    """Same reset key, same actions: the reset states and the per-step rewards of C and MJX agree."""
    if task not in PARITY_IN_CI and os.environ.get("ALPMBD_MJX_PARITY") != "all":
        pytest.skip("MJX compiles slowly on a CPU: set ALPMBD_MJX_PARITY=all to compare every task")
    c_task, mjx_task = brax_tasks.make_task(task, "mujoco", threads=1), brax_tasks.make_task(task, "mjx")
    key = brax_tasks.problem_keys(0)[0]
    U = jax.random.uniform(jax.random.key(1), (PARITY_STEPS, c_task.nu), minval=-1, maxval=1)

    def mjx_run(key, U):
        s0 = mjx_task.reset(key)
        rewards, ok = mjx_task.rollout(s0, U)
        return s0.pipeline_state.q, s0.pipeline_state.qd, rewards, ok

    q0, qd0, mjx_rewards, mjx_ok = jax.jit(mjx_run).lower(key, U).compile(LEAN)(key, U)
    s0 = c_task.reset(key)
    np.testing.assert_allclose(np.asarray(s0.q), np.asarray(q0), atol=1e-6)
    np.testing.assert_allclose(np.asarray(s0.qd), np.asarray(qd0), atol=1e-6)
    c_rewards, c_ok = c_task.rollout(s0, U)
    assert bool(mjx_ok) and bool(c_ok)
    np.testing.assert_allclose(np.asarray(c_rewards), np.asarray(mjx_rewards), atol=PARITY_ATOL, rtol=0)
    assert np.ptp(np.asarray(c_rewards)) > 10 * PARITY_ATOL  # the rewards move: the comparison is not vacuous


def test_results_do_not_depend_on_threads_batch_order_or_chunks(monkeypatch):
    one = brax_tasks.make_task("hopper", "mujoco", threads=1)
    two = brax_tasks.make_task("hopper", "mujoco", threads=2)
    assert (one.engine.threads, two.engine.threads) == (1, 2)
    s0 = jax.jit(one.reset)(brax_tasks.problem_keys(4)[0])
    q0, qd0 = np.asarray(s0.q), np.asarray(s0.qd)
    U = np.random.default_rng(0).uniform(-1, 1, (9, 6, one.nu))
    a = one.engine.rollout(q0, qd0, U).rewards
    b = two.engine.rollout(q0, qd0, U).rewards
    c = two.engine.rollout(q0, qd0, U[::-1]).rewards[::-1]
    monkeypatch.setattr(mujoco_rollout, "BUFFER_BYTES", 2 * two.engine.bytes_per_rollout(6))  # chunks of 2
    d = two.engine.rollout(q0, qd0, U).rewards
    for other in (b, c, d):
        np.testing.assert_array_equal(a, other)  # bit for bit
    assert len(set(a[:, -1])) == 9  # nine sequences, nine different rewards
    # pure_callback under jit (what the sampler calls) equals the direct call, rounded to float32
    jitted = jax.jit(two.reward_fn(s0))(jnp.asarray(U, jnp.float32))
    direct = two.engine.rollout(q0, qd0, np.asarray(jnp.asarray(U, jnp.float32))).rewards.mean(axis=1)
    np.testing.assert_allclose(np.asarray(jitted), direct.astype(np.float32), rtol=1e-6, atol=1e-7)


def test_a_diverging_or_nonfinite_rollout_scores_nan_not_a_reset():
    task = brax_tasks.make_task("hopper", "mujoco", threads=1)
    s0 = jax.jit(task.reset)(brax_tasks.problem_keys(0)[0])
    U = jnp.zeros((4, task.nu))
    assert np.isfinite(float(task.score(s0, U)))
    assert np.isnan(float(task.score(mujoco_rollout.MujocoState(s0.q, s0.qd.at[2].set(jnp.nan)), U)))
    # a huge velocity: MuJoCo flags a bad acceleration and stops the rollout, repeating a finite state
    # (so finite, meaningless rewards); it counts as non-finite. A moderate one runs to the end.
    q0, qd0 = np.asarray(s0.q), np.asarray(s0.qd)
    for v, finite in [(1e6, False), (1e30, False), (10.0, True)]:
        tr = task.engine.rollout(q0, qd0 + np.eye(task.engine.nv)[2] * v, np.zeros((1, 4, task.nu)))
        assert tr.finite[0] == finite and np.all(np.isnan(tr.rewards[0])) != finite


def test_generalized_backend_builds_resets_and_steps_with_brax_reward():
    """``--backend generalized`` (pusher's default): reacher's reward from its own states, 2 steps."""
    task = brax_tasks.make_task("reacher", "generalized")
    key = brax_tasks.problem_keys(0)[0]
    U = jnp.asarray([[0.5, -0.5], [-1.0, 1.0]], jnp.float32)

    def run(key, U):
        s0 = task.reset(key)
        return task.rollout(s0, U, keep_states=True)

    rewards, ok, states = jax.jit(run).lower(key, U).compile(LEAN)(key, U)
    assert bool(ok) and task.backend == "generalized" and task.dt == pytest.approx(0.02)
    x = states.x  # reacher's links: body0, body1 (+ fingertip fused), target
    rot = np.asarray(x.rot[:, 1])
    w, v = rot[:, :1], rot[:, 1:]
    offset = np.array([0.11, 0.0, 0.0])
    rotated = offset + 2 * w * np.cross(v, offset) + 2 * np.cross(v, np.cross(v, offset))
    tip = np.asarray(x.pos[:, 1]) + rotated
    expected = -np.linalg.norm(tip - np.asarray(x.pos[:, 2]), axis=1) - np.sum(np.asarray(U) ** 2, axis=1)
    np.testing.assert_allclose(np.asarray(rewards), expected, atol=1e-5)


def test_sweep_on_mujoco_writes_cells_that_resume_and_a_render(runner, tmp_path):
    config = _config("halfcheetah", "lp", (16, 3, 5), seeds=2, render=True, render_format="html")
    first = table1.run(config, tmp_path, progress=False, runner=runner)
    assert first["cells_run"] == 2
    path = table1.cell_path(tmp_path, "halfcheetah", "lp", 1)
    original = json.loads(path.read_text())
    path.unlink()
    second = table1.run(config, tmp_path, progress=False, runner=runner)
    assert (second["cells_run"], second["cells_reused"]) == (1, 1)
    again = json.loads(path.read_text())
    assert again["actions"] == original["actions"] and again["score"] == original["score"]
    assert again["threads"] == runner.task("halfcheetah", "mujoco").engine.threads
    assert again["code_revision"] == provenance.code_revision()  # which code solved the cell
    assert second["cells_code_revisions"] == {report.revision_label(provenance.code_revision()): 2}
    assert again["machine"] == provenance.machine()  # whose cores the timings are
    assert second["cells_machines"] == {report.machine_label(provenance.machine()): 2}
    html = (tmp_path / "render" / "halfcheetah-lp.html").read_text()
    assert "<html" in html.lower()
    record = json.loads((tmp_path / "config.json").read_text())
    assert record["tasks"]["halfcheetah"]["backend"] == "mujoco"


def test_cli_accepts_the_mujoco_backend_and_threads(tmp_path, monkeypatch):
    monkeypatch.setenv("XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))
    parser = argparse.ArgumentParser(prog="alpmbd")
    table1.add_subcommand(parser.add_subparsers(dest="command", required=True))
    argv = ["table1", "--backend", "mujoco", "--threads", "1", "--tasks", "reacher", "--methods", "lp"]
    argv += ["--seeds", "1", "--samples", "8", "--T", "3", "--horizon", "5", "--no-render", "--quiet"]
    args = parser.parse_args([*argv, "--out", str(tmp_path / "t1")])
    assert args.func(args) == 0
    cell = json.loads(table1.cell_path(tmp_path / "t1", "reacher", "lp", 0).read_text())
    assert cell["key"]["backend"] == "mujoco" and cell["threads"] == 1 and cell["devices"] == 1
    assert np.isfinite(cell["score"])
    for bad, message in [("0", "threads must be an integer >= 1, got 0."), ("100000", r"threads must be .* in \[1, ")]:
        args = parser.parse_args(["table1", "--backend", "mujoco", "--threads", bad, "--out", str(tmp_path / "x")])
        with pytest.raises(InputError, match=message) as err:
            args.func(args)
        assert len(str(err.value).splitlines()) == 1 and str(err.value).endswith(".")
    assert not (tmp_path / "x").exists()


def test_bad_input_is_one_sentence():
    cases = [
        (lambda: brax_tasks.make_task("hopper", "mujoco", threads=0), "threads must be an integer >= 1, got 0."),
        (lambda: table1.Table1Config(threads=10**6), r"threads must be an integer in \[1, \d+\]"),
        (
            lambda: brax_tasks.make_task("hopper", "spring"),
            "backend must be one of positional, generalized, mjx, mujoco",
        ),
    ]
    physics = mujoco_rollout.physics_of("hopper", brax_tasks.TASK_SPECS["hopper"].make_env("mjx"))
    missing = mujoco_rollout.Physics(**{**physics.__dict__, "asset": "no_such_model.xml"})
    cases.append((lambda: mujoco_rollout.load_model(missing), "MuJoCo cannot load the model of task hopper from .*"))
    for make, message in cases:
        with pytest.raises(InputError, match=message) as err:
            make()
        assert len(str(err.value).splitlines()) == 1 and str(err.value).endswith(".")
    assert "no_such_model.xml" in str(err.value)


def test_a_budget_beyond_memory_is_refused_before_running(runner, tmp_path):
    task = runner.task("hopper", "mujoco")
    assert brax_tasks.estimate_solve_bytes(task, 10**9, 50, 99) > 10**12
    assert brax_tasks.estimate_solve_bytes(task, 64, 10, 5) < 2**27  # host buffers: 64 rollouts fit in one call
    config = _config("hopper", "lp", (10**9, 100, 50))
    with pytest.raises(InputError, match="needs about .* GiB but only .* lower the number of samples"):
        table1.run(config, tmp_path / "big", progress=False, runner=runner)
    assert not (tmp_path / "big" / "cells").exists()


def test_a_sweep_resumes_on_a_fresh_folder_from_compact_records(runner, tmp_path):
    """``--records DIR``: compact records (no actions, no history) let a new ``--out`` skip the finished cells."""
    config = _config("halfcheetah", "lp", (16, 3, 5), seeds=2, render=True, render_format="html")
    records = tmp_path / "results"
    first = table1.run(config, tmp_path / "a", progress=False, runner=runner, records=records)
    assert first["cells_run"] == 2
    full = json.loads(table1.cell_path(tmp_path / "a", "halfcheetah", "lp", 1).read_text())
    book = read_compact_book(records)
    assert list(book) == ["halfcheetah/lp-seed0", "halfcheetah/lp-seed1"]  # one book, no file per cell
    assert not table1.cell_path(records, "halfcheetah", "lp", 1).exists()
    compact = book["halfcheetah/lp-seed1"]
    assert "actions" not in compact and "history" not in compact
    assert compact == {k: v for k, v in full.items() if k not in ("actions", "history")}
    fresh = table1.run(config, tmp_path / "b", progress=False, runner=runner, records=records)
    assert (fresh["cells_run"], fresh["cells_reused"]) == (0, 2)
    per_seed = [
        json.loads(table1.cell_path(tmp_path / "a", "halfcheetah", "lp", s).read_text())["score"] for s in (0, 1)
    ]
    assert fresh["rows"]["halfcheetah"]["methods"]["lp"]["per_seed"] == per_seed
    assert not (tmp_path / "b" / "cells").exists()  # nothing was solved, no render of a compact record
    # --report-only: the table of what the records hold, a seed not run shown as missing, nothing solved
    three = _config("halfcheetah", "lp", (16, 3, 5), seeds=3, render=False)
    report = table1.run(three, tmp_path / "d", progress=False, runner=runner, records=records, report_only=True)
    assert (report["cells_run"], report["cells_reused"], report["cells_missing"]) == (0, 2, [["halfcheetah", "lp", 2]])
    assert report["rows"]["halfcheetah"]["methods"]["lp"]["per_seed"] == per_seed
    recorded = [book[f"halfcheetah/lp-seed{s}"] for s in (0, 1)]
    # seed 1 reused seed 0's compiled solve (same runner): its compile_s is recorded, but only a cell that
    # paid for the compile counts it (seed 0 here, or neither if an earlier test compiled it)
    assert not recorded[1]["compiled_in_this_cell"] and recorded[1]["compile_s"] > 0
    paid = recorded[0]["compile_s"] if recorded[0]["compiled_in_this_cell"] else 0.0
    assert report["cells_wall_s"] == pytest.approx(recorded[0]["solve_s"] + recorded[1]["solve_s"] + paid)
    md = (tmp_path / "d" / "table1.md").read_text()
    assert "(2/3 seeds)" in md and "1 cells missing" in md and report["machine"]["logical_cores"] == os.cpu_count()
    assert not (tmp_path / "d" / "cells").exists() and list(read_compact_book(records)) == list(book)
    other = _config("halfcheetah", "lp", (16, 4, 5), render=False)  # another budget: the record is not its cell
    assert table1.run(other, tmp_path / "c", progress=False, runner=runner, records=records)["cells_run"] == 1
    # a records folder written before the book (one file per cell, the layout of --out) is read too
    legacy = tmp_path / "legacy"
    for name, record in book.items():
        io.write_json(legacy / "cells" / f"{name}.json", record)
    again = table1.run(config, tmp_path / "e", progress=False, runner=runner, records=legacy, report_only=True)
    assert (again["cells_reused"], again["cells_missing"]) == (2, [])
    assert again["rows"]["halfcheetah"]["methods"]["lp"]["per_seed"] == per_seed

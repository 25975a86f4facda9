"""Brax open-loop tasks (paper Table I) and the ``table1`` sweep, on tiny budgets.

Brax compiles slowly on a CPU, so one :class:`table1.Runner` (compiled solvers, reset
states, scorers) is shared by the whole module: every test uses the budgets below, and
the sweep test reuses the solvers compiled by the improvement tests. The parts of Table I
that need no Brax compile (registries, configuration, cell keys, report) are in
``tests/test_table1.py``.
"""

import json
import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd import InputError, devices
from alpmbd.experiments import table1
from alpmbd.tasks import brax_tasks

BUDGETS = {"hopper": (32, 6, 10), "reacher": (256, 12, 50)}
"""(N, T, H) per task for the tests."""
MARGIN = {"hopper": 0.1, "reacher": 0.02}
"""Least improvement over the all-zero sequence that counts as clear (per-step reward)."""


@pytest.fixture(scope="module")
def runners():
    mesh = brax_tasks.sample_mesh(1)
    # hopper's budget is so small that compiling dominates: XLA's optimization level 0 halves
    # the compile time; reacher's 70k env steps per solve run 5 times slower at level 0.
    return {"hopper": table1.Runner(mesh, optimize=False), "reacher": table1.Runner(mesh)}


@pytest.fixture(scope="module")
def runner(runners):
    return runners["hopper"]


def _config(task: str, methods=("lp",), seeds: int = 1, render: bool = False) -> table1.Table1Config:
    N, T, H = BUDGETS[task]
    # renders as Brax's HTML: these tests need no OpenGL (the GIFs: tests/test_mujoco_render.py)
    return table1.Table1Config(
        tasks=(task,), methods=methods, seeds=seeds, num_samples=N, T=T, horizon=H, render=render, devices=1,
        render_format="html",
    )  # fmt: skip


@pytest.mark.parametrize(
    ("task", "method"), [("hopper", "lp"), ("hopper", "cem"), ("reacher", "mppi"), ("reacher", "vp")]
)
def test_every_method_clearly_beats_the_zero_sequence(runners, task, method):
    """Each method once and each task twice (all 8 pairs would cost CI about 75 s more): hopper's two are the
    methods the sweep tests below reuse compiled."""
    runner = runners[task]
    cell = runner.run_cell(_config(task, (method,)), task, method, 0)
    assert cell["score"] is not None and cell["zero_action_score"] is not None
    assert cell["score"] > cell["zero_action_score"] + MARGIN[task]
    # the reported score is the rollout of the returned actions, scored again outside the solver
    state0 = runner.reset_state(runner.task(task), 0)
    rescored = runner.score(runner.task(task), state0, np.asarray(cell["actions"], np.float32))
    assert rescored == pytest.approx(cell["score"], abs=1e-5)
    assert len(cell["history"]["best_sample_reward"]) == BUDGETS[task][1] - 1


DEFAULT_BACKEND_SOLVES = {
    "ant": ("cem", (32, 4, 8), 0.1),
    "halfcheetah": ("lp", (32, 4, 8), 0.2),
    "walker2d": ("lp", (32, 4, 8), 0.1),
    "pusher": ("cem", (64, 6, 50), 0.02),
}
"""The other four tasks on their default Brax backend: (method, (N, T, H), least clear improvement)."""


ALL_TASKS_ON_DEFAULT_BACKEND = os.environ.get("ALPMBD_BRAX_ALL") == "1"
"""The four tests below *solve* four more tasks on their default Brax backend (pusher's ``generalized`` the
largest), which the 15-minute CI budget cannot hold: ``ALPMBD_BRAX_ALL=1`` runs them (ant, halfcheetah and
walker2d passed when added; pusher measured +0.030 over the zero sequence at this budget, against its 0.02
margin). CI builds, resets and steps every task on its default backend, and checks each reward against its
formula, in ``tests/test_task_rewards.py``."""


@pytest.mark.skipif(not ALL_TASKS_ON_DEFAULT_BACKEND, reason="set ALPMBD_BRAX_ALL=1 to run (CI time budget)")
@pytest.mark.parametrize("task", sorted(DEFAULT_BACKEND_SOLVES))
def test_the_other_tasks_are_built_reset_stepped_and_solved_on_their_default_backend(runner, task):
    method, (N, T, H), margin = DEFAULT_BACKEND_SOLVES[task]
    built = runner.task(task)
    spec = brax_tasks.TASK_SPECS[task]
    assert built.backend == spec.backend == ("generalized" if task == "pusher" else "positional")
    state0 = runner.reset_state(built, 0)
    U = jax.random.uniform(jax.random.key(0), (H, built.nu), minval=-1, maxval=1)
    _, finite, states = runner.rollout(built, state0, U)
    assert bool(finite)
    q = np.asarray(states.q)  # the joint positions after each action, (H, nq): the actions moved the system
    assert q.shape[0] == H and np.all(np.isfinite(q)) and np.max(np.abs(q[-1] - q[0])) > 1e-3
    config = table1.Table1Config(
        tasks=(task,), methods=(method,), seeds=1, num_samples=N, T=T, horizon=H, render=False, devices=1
    )
    cell = runner.run_cell(config, task, method, 0)
    assert cell["score"] > cell["zero_action_score"] + margin, (cell["score"], cell["zero_action_score"])


@pytest.mark.parametrize("name, z0", [("hopper", 1.0), ("walker2d", 1.1)])
def test_torso_reward_matches_its_definition_on_hand_built_states(name, z0):
    task = brax_tasks.make_task(name)
    spec = brax_tasks.TASK_SPECS[name]
    assert (task.temperature, task.backend, task.label) == (spec.temperature, spec.backend, spec.label)
    env = task.env
    assert env.z0 == z0 and env._n_frames == 20 and env.backend == "positional"
    assert env._reset_noise_scale == 5e-3
    cases = [(0.7, z0 - 1.25, 0.0), (-0.3, z0 - 1.25 + 0.4, 0.2), (1.5, 1.6, 0.5)]  # (x, rootz, expected penalty)
    q = np.tile(np.asarray(env.sys.init_q), (len(cases), 1))
    q[:, 0], q[:, 1] = [c[0] for c in cases], [c[1] for c in cases]  # rootx, rootz: torso at (0, 1.25) + them

    @jax.jit
    def torso_and_reward(q):
        ps = jax.vmap(lambda q: env.pipeline_init(q, jnp.zeros(env.sys.qd_size())))(q)
        return ps.x.pos[:, 0], jax.vmap(env.reward)(ps)

    pos, reward = map(np.asarray, torso_and_reward(jnp.asarray(q)))
    for (x, dz, penalty), p, r in zip(cases, pos, reward, strict=True):
        np.testing.assert_allclose(p[[0, 2]], [x, 1.25 + dz], atol=1e-6)
        # x - 0.5 clip(|z - z0|, 0, 1) with |z - z0| = 0, 0.4 and 1.6 (clipped to 1)
        assert float(r) == pytest.approx(x - penalty, abs=1e-6)
        assert float(brax_tasks.torso_reward(x, 1.25 + dz, z0)) == pytest.approx(x - penalty, abs=1e-6)


def test_hopper_score_is_the_mean_torso_reward_of_its_trajectory(runner):
    task = runner.task("hopper")
    state0 = runner.reset_state(task, 3)
    U = jax.random.uniform(jax.random.key(0), (BUDGETS["hopper"][2], task.nu), minval=-1, maxval=1)
    _, _, states = runner.rollout(task, state0, U)
    pos = np.asarray(states.x.pos[:, 0])  # torso after each action, (H, 3)
    expected = np.mean(pos[:, 0] - 0.5 * np.clip(np.abs(pos[:, 2] - 1.0), 0, 1))
    assert runner.score(task, state0, U) == pytest.approx(expected, abs=1e-5)
    # reset noise is 5e-3 on q and qd, and the reset state is a function of the seed only
    q = np.asarray(state0.pipeline_state.q)
    assert np.all(np.abs(q - np.asarray(task.env.sys.init_q)) <= 5e-3)
    again = runner.reset_state(task, 3)
    np.testing.assert_array_equal(np.asarray(again.pipeline_state.q), q)


def test_a_nonfinite_state_scores_nan(runner):
    task = runner.task("hopper")
    state0 = runner.reset_state(task, 0)
    U = jnp.zeros((BUDGETS["hopper"][2], task.nu))
    assert np.isfinite(runner.score(task, state0, U))
    ps = state0.pipeline_state  # positional dynamics integrate the links' centre-of-mass motion xd_i
    bad = ps.replace(xd_i=ps.xd_i.replace(vel=ps.xd_i.vel.at[1, 0].set(jnp.nan)))
    assert np.isnan(runner.score(task, state0.replace(pipeline_state=bad), U))


def test_sweep_resumes_and_reproduces_cells_bit_for_bit(runner, tmp_path):
    config = _config("hopper", ("lp", "cem"), seeds=2, render=True)
    first = table1.run(config, tmp_path, progress=False, runner=runner)
    assert first["cells_run"] == 4 and first["cells_reused"] == 0
    paths = {(m, s): table1.cell_path(tmp_path, "hopper", m, s) for m in ("lp", "cem") for s in (0, 1)}
    original = {k: json.loads(p.read_text()) for k, p in paths.items()}
    kept_mtime = paths[("lp", 0)].stat().st_mtime_ns

    paths[("lp", 1)].unlink()  # an interrupted sweep: the cell never got written
    paths[("cem", 0)].write_text('{"key": {"task": "hop')  # a corrupt cell file
    second = table1.run(config, tmp_path, progress=False, runner=runner)
    assert second["cells_run"] == 2 and second["cells_reused"] == 2
    assert second["cells_rerun_unreadable"] == [str(paths[("cem", 0)])]
    assert paths[("lp", 0)].stat().st_mtime_ns == kept_mtime  # done cells are not redone
    for k in [("lp", 1), ("cem", 0)]:
        again = json.loads(paths[k].read_text())
        assert again["actions"] == original[k]["actions"]  # bit for bit: floats round-trip through JSON
        assert again["score"] == original[k]["score"]
        assert again["history"] == original[k]["history"]

    table = json.loads((tmp_path / "table1.json").read_text())
    row = table["rows"]["hopper"]["methods"]
    assert row["lp"]["per_seed"] == [original[("lp", s)]["score"] for s in (0, 1)]
    assert row["lp"]["score"]["mean"] == pytest.approx(np.mean(row["lp"]["per_seed"]))
    md = (tmp_path / "table1.md").read_text()
    assert "The paper's Table I" in md and "**2.74 ± 0.01**" in md  # the paper's block, with its bold
    best = table["rows"]["hopper"]["best"]
    assert len(best) >= 1 and f"**{table1._fmt(row[best[0]]['score'])}**" in md
    assert (tmp_path / "convergence.png").stat().st_size > 10_000
    html = (tmp_path / "render" / "hopper-lp.html").read_text()
    assert "brax" in html.lower() and "<html" in html.lower()
    assert json.loads((tmp_path / "config.json").read_text())["budget"]["num_samples"] == BUDGETS["hopper"][0]

    other = table1.Table1Config(tasks=("hopper",), methods=("lp",), seeds=1, num_samples=8, T=3, horizon=5)
    with pytest.raises(InputError, match=r"another protocol, budget, .*\(budget: "):
        table1.run(other, tmp_path, progress=False, runner=runner)


def test_the_paper_protocol_runs_the_reference_methods_into_its_own_cells(runner, tmp_path):
    N, T, H = BUDGETS["hopper"]
    config = table1.Table1Config(
        protocol="paper", tasks=("hopper",), methods=("mppi-ref", "vp-ref"), seeds=1, num_samples=N, T=T,
        horizon=H, render=False, devices=1,
    )  # fmt: skip
    payload = table1.run(config, tmp_path, progress=False, runner=runner)
    assert payload["protocol"] == "paper" and payload["cells_run"] == 2
    cells = {m: json.loads(table1.cell_path(tmp_path, "hopper", m, 0).read_text()) for m in config.methods}
    for cell in cells.values():
        assert cell["key"]["protocol"] == "paper" and cell["key"]["temperature"] == 0.1  # the reference's hopper
        assert cell["score"] > cell["zero_action_score"]
    assert cells["mppi-ref"]["history"]["proposal_std"] == pytest.approx([1.0] * (T - 1))
    # VP's proposals of std sqrt(1 - abar), the reference code's form, from level T - 1 down to 1
    vp = table1.make_method("vp-ref", config.method_params("vp-ref"), config.budget, 0.1).schedule
    assert vp.std == "reference"
    assert cells["vp-ref"]["history"]["proposal_std"] == pytest.approx(list(vp.stds(T)[T - 1 : 0 : -1]), rel=1e-5)
    md = (tmp_path / "table1.md").read_text()
    assert md.splitlines()[2].startswith("Protocol `paper`: as the MBD reference code runs it")
    assert "Temperatures: Hopper 0.1 (the protocol's: the MBD reference code's)." in md
    assert "| Task | MPPI (MBD reference) | VP-MBD (MBD reference std) | zero actions |" in md
    ours = table1.Table1Config(tasks=("hopper",), methods=("lp",), seeds=1, num_samples=N, T=T, horizon=H)
    with pytest.raises(InputError, match=r"another protocol, .*\(protocol: paper -> ours"):
        table1.run(ours, tmp_path, progress=False, runner=runner)


def test_a_registered_method_is_a_column_of_the_sweep(runner, tmp_path, flat_method):
    assert table1.Table1Config().methods == ("cem", "mppi", "vp", "lp", "flat")  # registry order, by default
    config = _config("hopper", ("flat", "lp"), render=True)
    payload = table1.run(config, tmp_path, progress=False, runner=runner)
    assert payload["cells_run"] == 2 and payload["labels"]["methods"] == {"flat": "Flat-Test", "lp": "LP-MBD"}
    cell = json.loads(table1.cell_path(tmp_path, "hopper", "flat", 0).read_text())
    assert cell["key"]["params"] == {"sigma": 0.5}  # its registered default: no Table I override is set
    assert cell["score"] > cell["zero_action_score"]
    assert cell["history"]["proposal_std"] == pytest.approx([0.5] * (BUDGETS["hopper"][1] - 1))
    table = json.loads((tmp_path / "table1.json").read_text())
    assert table["rows"]["hopper"]["methods"]["flat"]["per_seed"] == [cell["score"]]
    md = (tmp_path / "table1.md").read_text()
    assert "| Task | LP-MBD | Flat-Test | zero actions |" in md  # columns in registry order, not the selection's
    assert (tmp_path / "convergence.png").stat().st_size > 10_000
    assert (tmp_path / "render" / "hopper-flat.html").is_file()
    assert "Flat-Test" in table1.format_summary(payload)


def test_rewards_sharded_over_two_devices_match_one_device_with_an_odd_batch(runners, tmp_path):
    runner = runners["reacher"]
    H = BUDGETS["reacher"][2]
    Y = np.random.default_rng(0).uniform(-1, 1, (5, H, 2)).astype(np.float32)  # 5 rows: padded to 6 for 2 devices
    np.save(tmp_path / "Y.npy", Y)
    code = f"""
import json, jax, numpy as np
from alpmbd.tasks import brax_tasks
task = brax_tasks.make_task("reacher")
s0 = jax.jit(task.reset)(brax_tasks.problem_keys(0)[0])
mesh = brax_tasks.sample_mesh(2)
Y = np.load({str(tmp_path / "Y.npy")!r})
options = {{"xla_cpu_use_fusion_emitters": False, "xla_backend_optimization_level": 0}}
rewards = jax.jit(task.reward_fn(s0, mesh)).lower(Y).compile(options)(Y)
print(json.dumps({{"devices": len(jax.devices()), "rewards": np.asarray(rewards).tolist()}}))
"""
    env = dict(os.environ, XLA_FLAGS=devices.host_device_flags(2, os.environ.get("XLA_FLAGS")))
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["devices"] == 2 and len(out["rewards"]) == 5
    task = runner.task("reacher")
    state0 = runner.reset_state(task, 0)
    one_device = [runner.score(task, state0, y) for y in Y]
    np.testing.assert_allclose(out["rewards"], one_device, atol=1e-4)
    assert len(set(np.round(one_device, 6))) == 5  # five different sequences, five different scores


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: brax_tasks.make_task("humanoid"), "task must be one of ant, halfcheetah"),
        (lambda: brax_tasks.make_task("hopper", backend="bullet"), "backend must be one of positional"),
        (
            lambda: table1.Table1Config(methods=("lp", "ppo")),
            "method must be one of cem, cem-ref, mppi, mppi-ref, vp, vp-ref, lp;",
        ),
        (lambda: table1.Table1Config(scale="huge"), "scale must be one of quick, paper"),
        (lambda: table1.Table1Config(seeds=0), "seeds must be an integer >= 1, got 0."),
        (lambda: table1.Table1Config(T=1), "T must be an integer >= 2, got 1."),
        (lambda: brax_tasks.sample_mesh(64), "devices must be at most"),
    ],
)
def test_bad_input_is_one_sentence(make, message):
    with pytest.raises(InputError, match=message) as err:
        make()
    assert len(str(err.value).splitlines()) == 1 and str(err.value).endswith(".")


def test_a_budget_beyond_memory_fails_before_running(runner, tmp_path):
    task = runner.task("hopper")
    need = brax_tasks.estimate_solve_bytes(task, 10**9, 50, 99)
    assert need > 10**12
    with pytest.raises(InputError, match="needs about .* GiB but only"):
        brax_tasks.check_memory(task, 10**9, 50, 99, runner.mesh)
    config = table1.Table1Config(tasks=("hopper",), num_samples=10**9, devices=1)
    with pytest.raises(InputError, match="lower the number of samples"):
        table1.run(config, tmp_path / "big", progress=False, runner=runner)
    assert not (tmp_path / "big" / "cells").exists()


def test_cli_subcommand_reports_bad_input_as_input_error(monkeypatch):
    import argparse

    monkeypatch.setenv("XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))  # restored after the test

    parser = argparse.ArgumentParser(prog="alpmbd")
    table1.add_subcommand(parser.add_subparsers(dest="command", required=True))
    for argv, message in [
        (["table1", "--tasks", "hopper,humanoid", "--out", "unused"], "task must be one of"),
        (["table1", "--methods", "lp,ilqr", "--out", "unused"], "method must be one of"),
        (["table1", "--devices", "0", "--out", "unused"], "--devices must be an integer >= 1, got 0."),
    ]:
        args = parser.parse_args(argv)
        with pytest.raises(InputError, match=message):
            args.func(args)


def test_cli_table1_shards_over_two_host_devices_and_resumes(tmp_path):
    """``alpmbd table1 --devices 2`` sets the host device count before JAX starts; a rerun reuses the cell."""
    flags = " ".join(f for f in os.environ.get("XLA_FLAGS", "").split() if "host_platform_device_count" not in f)
    env = dict(os.environ, XLA_FLAGS=flags)
    out = tmp_path / "t1"
    argv = [sys.executable, "-m", "alpmbd.cli", "table1", "--devices", "2", "--tasks", "reacher", "--methods", "lp"]
    argv += [
        "--seeds",
        "1",
        "--samples",
        "8",
        "--T",
        "3",
        "--horizon",
        "5",
        "--no-render",
        "--quiet",
        "--out",
        str(out),
    ]
    for run_index in range(2):
        proc = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr[-2000:]
        table = json.loads((out / "table1.json").read_text())
        assert table["devices"] == 2 and table["platform"] == "cpu"
        assert (table["cells_run"], table["cells_reused"]) == ((1, 0) if run_index == 0 else (0, 1))
    cell = json.loads(table1.cell_path(out, "reacher", "lp", 0).read_text())
    assert cell["devices"] == 2 and cell["key"]["N"] == 8 and np.isfinite(cell["score"])
    assert "reacher" in proc.stdout and "LP-MBD" in proc.stdout

"""The Table I task registry: a new task is one ``BraxTaskSpec`` plus one ``register_task_spec`` line.

A variant of hopper (another name, label and temperature; Brax's hopper and its MuJoCo spec) is
registered by a fixture and removed after the test: it is a row of ``alpmbd table1`` and builds
on the default backend and on ``mujoco``, with hopper's physics bit for bit. Both task classes
are :class:`~alpmbd.tasks.base.OpenLoopTask`; bad and duplicate registrations are refused in one sentence.
"""

import argparse
import dataclasses
import json
import os
import types

import jax
import numpy as np
import pytest

from alpmbd import InputError
from alpmbd.experiments import table1
from alpmbd.tasks import brax_tasks, mujoco_rollout
from alpmbd.tasks.base import OpenLoopTask
from alpmbd.tasks.physics import resets, specs

PAPER_ORDER = ("ant", "hopper", "halfcheetah", "walker2d", "reacher", "pusher")
NAME = "hopper_cool"
LEAN = {"xla_cpu_use_fusion_emitters": False, "xla_backend_optimization_level": 0}


@pytest.fixture
def variant():
    """Hopper at temperature 0.3 under its own name and label: one spec, one registry line; unregistered after."""
    spec = brax_tasks.register_task_spec(
        dataclasses.replace(brax_tasks.TASK_SPECS["hopper"], name=NAME, label="Hopper-Cool", temperature=0.3)
    )
    try:
        yield spec
    finally:
        brax_tasks.unregister_task_spec(NAME)
    assert NAME not in brax_tasks.TASK_SPECS and brax_tasks.TABLE_TASKS == PAPER_ORDER


def _one_sentence(make, message: str) -> str:
    with pytest.raises(InputError, match=message) as err:
        make()
    text = str(err.value)
    assert len(text.splitlines()) == 1 and text.endswith("."), text
    return text


def test_both_task_classes_are_open_loop_tasks():
    brax_task = brax_tasks.make_task("hopper")  # builds the env; compiles nothing
    mujoco_task = brax_tasks.make_task("hopper", "mujoco", threads=1)
    assert type(brax_task) is brax_tasks.BraxTask and type(mujoco_task) is mujoco_rollout.MujocoTask
    for task in (brax_task, mujoco_task):
        assert isinstance(task, OpenLoopTask)
        assert (task.name, task.label, task.temperature, task.nu) == ("hopper", "Hopper", 0.1, 3)
        assert task.dt == pytest.approx(0.04)
    no_score = types.SimpleNamespace(**{k: getattr(brax_task, k) for k in ("name", "backend", "temperature")})
    assert not isinstance(no_score, OpenLoopTask)


def test_the_registry_lists_the_six_tasks_in_the_papers_order_and_each_has_a_mujoco_spec():
    assert brax_tasks.TABLE_TASKS == brax_tasks.table_tasks() == specs.BUILTIN_TASKS == PAPER_ORDER
    assert brax_tasks.TASKS == tuple(sorted(PAPER_ORDER))
    assert brax_tasks.TASK_SPECS is specs.TASK_SPECS and brax_tasks.BraxTaskSpec is specs.BraxTaskSpec
    mujoco = {n: s.mujoco for n, s in specs.TASK_SPECS.items()}
    kinds = {n: (m.asset, m.reward, m.healthy, m.scale_controls) for n, m in mujoco.items()}
    assert kinds == {
        "ant": ("ant.xml", "forward", True, False),
        "hopper": ("hopper.xml", "torso", False, False),
        "halfcheetah": ("half_cheetah.xml", "forward", False, False),
        "walker2d": ("walker2d.xml", "torso", False, False),
        "reacher": ("reacher.xml", "reacher", False, False),
        "pusher": ("pusher.xml", "pusher", False, True),
    }
    assert mujoco_rollout.ASSETS == {n: k[0] for n, k in kinds.items()}
    assert specs.TASK_SPECS["hopper"].mujoco.reset == resets.NoisyReset(5e-3, 5e-3)
    assert specs.TASK_SPECS["ant"].mujoco.reset == resets.NoisyReset(0.1, 0.1, qd_normal=True)


def test_a_registered_task_runs_on_mujoco_and_the_default_backend_with_the_physics_it_reuses(variant):
    assert brax_tasks.TABLE_TASKS == (*PAPER_ORDER, NAME)  # a new row, after the paper's
    assert brax_tasks.TASKS == tuple(sorted((*PAPER_ORDER, NAME)))
    assert brax_tasks.get_task_spec(NAME) is variant and mujoco_rollout.ASSETS[NAME] == "hopper.xml"
    assert table1.Table1Config().tasks == (*PAPER_ORDER, NAME)  # the default sweep has it, as a registered method
    key = brax_tasks.problem_keys(3)[0]
    U = jax.random.uniform(jax.random.key(5), (4, 3), minval=-1, maxval=1)

    new, hopper = brax_tasks.make_task(NAME, "mujoco", threads=1), brax_tasks.make_task("hopper", "mujoco", threads=1)
    assert (new.name, new.label, new.temperature, new.backend) == (NAME, "Hopper-Cool", 0.3, "mujoco")
    assert new.engine.physics == dataclasses.replace(hopper.engine.physics, task=NAME)
    s_new, s_hopper = jax.jit(new.reset)(key), jax.jit(hopper.reset)(key)
    np.testing.assert_array_equal(np.asarray(s_new.q), np.asarray(s_hopper.q))
    assert float(new.score(s_new, U)) == float(hopper.score(s_hopper, U)) != 0.0  # bit for bit

    def scores(task):
        def run(key, U):
            s0 = task.reset(key)
            return task.score(s0, U)

        return float(jax.jit(run).lower(key, U).compile(LEAN)(key, U))

    new, hopper = brax_tasks.make_task(NAME), brax_tasks.make_task("hopper")
    assert type(new) is brax_tasks.BraxTask and isinstance(new, OpenLoopTask)
    assert (new.label, new.temperature, new.backend, new.nu, new.dt) == ("Hopper-Cool", 0.3, "positional", 3, hopper.dt)
    assert np.isfinite(scores(new)) and scores(new) == scores(hopper)  # Brax's hopper on positional, bit for bit


def test_a_registered_task_is_a_row_of_the_table1_cli(variant, tmp_path, monkeypatch):
    monkeypatch.setenv("XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))  # restored after the test
    parser = argparse.ArgumentParser(prog="alpmbd")
    table1.add_subcommand(parser.add_subparsers(dest="command", required=True))
    help_text = parser._subparsers._group_actions[0].choices["table1"].format_help()
    assert f"{NAME} 0.3" in " ".join(help_text.split())  # the temperatures
    assert f"ant,halfcheetah,hopper,{NAME},pusher,reacher,walker2d[all]" in "".join(help_text.split())  # --tasks
    argv = ["table1", "--backend", "mujoco", "--threads", "1", "--tasks", NAME, "--methods", "lp", "--seeds", "1"]
    argv += ["--samples", "8", "--T", "3", "--horizon", "5", "--no-render", "--quiet", "--out", str(tmp_path)]
    args = parser.parse_args(argv)
    assert args.func(args) == 0
    cell = json.loads(table1.cell_path(tmp_path, NAME, "lp", 0).read_text())
    assert cell["key"]["task"] == NAME and cell["key"]["temperature"] == 0.3 and cell["key"]["backend"] == "mujoco"
    assert np.isfinite(cell["score"]) and np.isfinite(cell["zero_action_score"])
    table = json.loads((tmp_path / "table1.json").read_text())
    assert list(table["rows"]) == [NAME] and table["rows"][NAME]["methods"]["lp"]["per_seed"] == [cell["score"]]
    assert "| Hopper-Cool | **" in (tmp_path / "table1.md").read_text()  # its label, from the spec


def test_registration_refuses_a_duplicate_a_bad_name_and_a_bad_spec(variant):
    hopper = brax_tasks.TASK_SPECS["hopper"]
    for name in ("hopper", NAME):
        text = _one_sentence(
            lambda n=name: brax_tasks.register_task_spec(dataclasses.replace(hopper, name=n)), "already registered"
        )
        assert text.startswith(f"task {name!r} is already registered; ") and "hopper_cool" in text
    assert brax_tasks.TASK_SPECS[NAME] is variant and brax_tasks.TASK_SPECS["hopper"] is hopper  # nothing replaced
    cases = [
        (lambda: dataclasses.replace(hopper, name="hopper-2"), "task name must be letters, digits or '_', got"),
        (lambda: brax_tasks.register_task_spec(hopper.mujoco), "a task spec must be a BraxTaskSpec, got MujocoSpec."),
        (lambda: brax_tasks.unregister_task_spec("hopper"), "task 'hopper' is one of Table I's built-in rows"),
        (lambda: dataclasses.replace(hopper, make_env="hopper.xml"), "make_env must be callable"),
        (lambda: dataclasses.replace(hopper, temperature_source="paper"), "temperature source must be one of MBD, "),
        (lambda: dataclasses.replace(hopper, backend="mujoco", mujoco=None), "runs on mujoco by default, so it needs"),
        (lambda: dataclasses.replace(hopper.mujoco, reward="walk"), "reward kind must be one of torso, forward, "),
        (lambda: dataclasses.replace(hopper.mujoco, healthy=True), "healthy needs the forward reward kind, got "),
        (lambda: dataclasses.replace(hopper.mujoco, asset="hopper"), "asset must be an MJCF file name ending in .xml"),
        (lambda: resets.NoisyReset(0.0, 5e-3), "q_noise must be finite and > 0, got 0"),
    ]
    for make, message in cases:
        _one_sentence(make, message)
    assert brax_tasks.TABLE_TASKS == (*PAPER_ORDER, NAME)
    with pytest.raises(TypeError):
        brax_tasks.TASK_SPECS["other"] = hopper  # the registry is changed by register_task_spec only


def test_a_task_without_a_mujoco_spec_runs_on_brax_only():
    spec = dataclasses.replace(brax_tasks.TASK_SPECS["hopper"], name="hopper_brax", mujoco=None)
    brax_tasks.register_task_spec(spec)
    try:
        assert brax_tasks.make_task("hopper_brax").env.z0 == 1.0
        text = _one_sentence(lambda: brax_tasks.make_task("hopper_brax", "mujoco", threads=1), "has no mujoco backend")
        assert (
            text == "task 'hopper_brax' has no mujoco backend (no MujocoSpec); use one of positional, generalized, mjx."
        )
        assert "hopper_brax" not in mujoco_rollout.ASSETS
    finally:
        brax_tasks.unregister_task_spec("hopper_brax")
    assert brax_tasks.TASKS == tuple(sorted(PAPER_ORDER))

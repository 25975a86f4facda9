"""The registry of schedulable tasks: built-ins, outside registrations, options from text, and ``alpmbd train
--task`` for a task that is one file plus one ``register_task`` line (the example's ``park``)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from alpmbd import cli
from alpmbd.adaptive import policy_io
from alpmbd.experiments import train_scheduler as ts
from alpmbd.tasks import registry
from alpmbd.tasks.point_gate import PointGateTask
from alpmbd.validation import InputError

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "own_scheduled_task.py"


def test_the_builtins_are_registered_and_options_come_from_text():
    assert {"vehicle", "point-gate"} <= set(registry.task_names())
    task = registry.make_task("point-gate", {"max_steps": "30", "omega": "1.5"})
    assert isinstance(task, PointGateTask) and task.max_steps == 30 and task.omega == 1.5
    assert "max_steps" in registry.option_names("point-gate")
    assert registry.parse_option("max-steps=30") == ("max_steps", "30")


@pytest.mark.parametrize(
    "call, words",
    [
        (lambda: registry.get_task("boat"), "unknown task 'boat'; registered: "),
        (lambda: registry.make_task("point-gate", {"wings": "2"}), "no option 'wings'; its options: dt"),
        (lambda: registry.make_task("point-gate", {"max_steps": "many"}), "must be int, got 'many'"),
        (lambda: registry.make_task("point-gate", {"dt": "-1"}), "dt must be finite and > 0, got -1"),
        (lambda: registry.register_task("Bad Name", PointGateTask), "is not allowed"),
        (lambda: registry.register_task("point-gate", PointGateTask), "already registered"),
        (lambda: registry.parse_option("max_steps"), "is not KEY=VALUE"),
    ],
)
def test_bad_registry_input_is_refused_in_one_sentence(call, words):
    with pytest.raises(InputError, match=words.replace("(", r"\(").replace(")", r"\)")):
        call()


def test_vehicle_options_belong_to_the_vehicle_only():
    with pytest.raises(InputError, match="track is an option of the vehicle task, not of task 'point-gate'"):
        ts.TrainConfig(task="point-gate", track="s")
    with pytest.raises(InputError, match="not --task-option"):
        ts.TrainConfig(task_options=(("max_steps", "3"),))
    config = ts.TrainConfig(task="point-gate", task_options=(("max_steps", "12"),))
    assert config.make_task().max_steps == 12
    assert ts.TrainConfig.from_dict(config.to_dict()) == config


def test_an_outside_task_trains_from_the_cli_and_its_policy_is_refused_for_the_vehicle(tmp_path, capsys):
    out = tmp_path / "park"
    argv = ["train", "--import", str(EXAMPLE), "--task", "park", "--task-option", "max_steps=12"]
    argv += ["--envs", "2", "--rollout", "4", "--steps", "16", "--quiet", "--out", str(out)]
    assert cli.main(argv) == 0
    meta = json.loads((out / "policy.json").read_text())
    assert meta["task"] == "park" and meta["task_options"] == {"max_steps": 12} and meta["iteration"] == 2
    assert meta["observation"] is None and len(meta["policy"]["obs_scale"]) == 4  # the park task's own observation
    config = json.loads((out / "config.json").read_text())
    assert config["task"] == "park" and config["imports"] == [str(EXAMPLE)]
    _, _, loaded = policy_io.load_policy(out, expect_task="park")
    assert policy_io.policy_task(loaded) == "park"

    capsys.readouterr()
    assert cli.main(["evaluate", "--policy", str(out), "--tracks", "s", "--quiet", "--out", str(tmp_path / "e")]) == 2
    err = capsys.readouterr().err
    assert "was trained on task 'park', not 'vehicle'" in err and err.count("\n") == 1
    assert cli.main(["evaluate", "--task", "point-gate", "--policy", str(out), "--out", str(tmp_path / "e")]) == 2
    assert "was trained on task 'park', not 'point-gate'" in capsys.readouterr().err

    # evaluable from the CLI on its own task, with its recorded options (max_steps 12)
    argv = ["evaluate", "--import", str(EXAMPLE), "--task", "park", "--policy", str(out), "--episodes", "3"]
    assert cli.main(argv + ["--samples", "16", "--horizon", "8", "--quiet", "--out", str(tmp_path / "pe")]) == 0
    printed = capsys.readouterr().out
    summary = json.loads((tmp_path / "pe" / "summary.json").read_text())
    assert summary["task"] == "park" and summary["summary"]["episodes"] == 3 and summary["num_steps"] == 12
    assert 2.0 <= summary["summary"]["mean_T"] <= 30.0 and summary["summary"]["reward"]["mean"] < 0
    assert summary["summary"]["collision_rate"] is None  # the park task has no collision metric
    assert "ALP-MBD on task park: 3 episodes" in printed
    assert policy_io.policy_task({"space": {}}) == "vehicle"  # policies written before the field: the vehicle


def test_a_fixed_method_on_a_registered_task_drives_the_episodes_evaluate_says(tmp_path):
    import jax
    import numpy as np

    from alpmbd import mpc, sampler, schedules
    from alpmbd.evaluation import task_evaluation
    from alpmbd.experiments import evaluate

    config = _gate_config(task_options=(("max_steps", "15"),), seed=4)
    summary = evaluate.run(config, tmp_path / "out", progress=False)
    records = json.loads((tmp_path / "out" / "episodes.json").read_text())["episodes"]
    assert summary["task"] == "point-gate" and [r["episode"] for r in records] == [0, 1, 2]
    assert summary["summary"]["mean_T"] == 3.0 and summary["num_steps"] == 15

    task = registry.make_task("point-gate", {"max_steps": 15})
    starts, keys = task_evaluation.episode_keys(4, 3)
    mpc_config = mpc.MPCConfig(horizon=6, sampler=sampler.SamplerConfig(num_samples=8, temperature=0.1))
    choose = lambda state, k: (3, schedules.LPSchedule(1.0))  # noqa: E731
    for i in range(3):  # episode i by hand: its start from its start key, its solves from its episode key
        episode = mpc.run_scheduled_episode(task, mpc_config, keys[i], task.random_start(starts[i]), 15, choose)
        reward = float(np.sum(np.asarray(episode.metrics.reward)[np.asarray(episode.valid)]))
        assert records[i]["reward"] == pytest.approx(reward, rel=1e-5, abs=1e-5)
    assert len({r["reward"] for r in records}) == 3  # three different starts
    assert jax.random.key_data(starts[0]).tolist() != jax.random.key_data(keys[0]).tolist()


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"seeds": 2}, "--seeds applies to the vehicle task"),
        ({"episodes": 0}, "episodes must be"),
    ],
)
def test_vehicle_only_evaluation_flags_are_refused_for_another_task(kwargs, words):
    from alpmbd.experiments import evaluate

    with pytest.raises(InputError, match=words):
        evaluate.EvaluateConfig(task="point-gate", method="lp", **kwargs)
    with pytest.raises(InputError, match="--task-option applies to a non-vehicle --task"):
        evaluate.EvaluateConfig(method="lp", task_options=(("max_steps", "3"),))


def _gate_config(**kwargs):
    from alpmbd.experiments import evaluate

    common = dict(
        task="point-gate",
        task_options=(("max_steps", "12"),),
        method="lp",
        T=3,
        sigma_max=1.0,
        episodes=3,
        num_samples=8,
        horizon=6,
        temperature=0.1,
        seed=2,
    )
    return evaluate.EvaluateConfig(**(common | kwargs))


def test_a_guard_on_a_fixed_method_of_another_task_counts_its_fallback_levels(tmp_path):
    import numpy as np

    from alpmbd import mpc, sampler, schedules
    from alpmbd.evaluation import task_evaluation
    from alpmbd.experiments import evaluate

    plain = evaluate.run(_gate_config(), tmp_path / "plain", progress=False)
    never = evaluate.run(_gate_config(guard=True, guard_threshold=-1e9), tmp_path / "never", progress=False)
    always = evaluate.run(
        _gate_config(guard=True, guard_threshold=1e9, guard_T=4, guard_sigma_max=0.5),
        tmp_path / "always",
        progress=False,
    )
    rows = {
        n: json.loads((tmp_path / n / "episodes.json").read_text())["episodes"] for n in ("plain", "never", "always")
    }
    # a guard that never fires changes nothing: the same rewards to the bit, no extra levels
    assert [r["reward"] for r in rows["never"]] == [r["reward"] for r in rows["plain"]]
    assert never["summary"]["mean_T"] == 3.0 and never["summary"]["guard_fire_rate"] == 0.0
    assert plain["summary"]["guard_fire_rate"] == 0.0 and plain["scheduler"].get("guard") is None
    # one that always fires solves again at every step: 3 + 4 levels per step, recorded with its settings
    assert always["summary"]["mean_T"] == 7.0 and always["summary"]["guard_fire_rate"] == 1.0
    assert always["scheduler"]["guard"] == {"threshold": 1e9, "T": 4, "schedule": "lp", "sigma_max": 0.5}
    assert 0.0 < always["summary"]["fallback_rate"] <= 1.0
    # and its episodes are the ones mpc.run_scheduled_episode drives with that guard
    task = registry.make_task("point-gate", {"max_steps": 12})
    starts, keys = task_evaluation.episode_keys(2, 3)
    config = mpc.MPCConfig(horizon=6, sampler=sampler.SamplerConfig(num_samples=8, temperature=0.1))
    guard = mpc.Guard(1e9, 4, schedules.LPSchedule(0.5))
    choose = lambda state, k: (3, schedules.LPSchedule(1.0))  # noqa: E731
    for i in range(3):
        episode = mpc.run_scheduled_episode(task, config, keys[i], task.random_start(starts[i]), 12, choose, guard)
        reward = float(np.sum(np.asarray(episode.metrics.reward)[np.asarray(episode.valid)]))
        assert rows["always"][i]["reward"] == pytest.approx(reward, rel=1e-5, abs=1e-5)
        assert rows["always"][i]["fallback_rate"] == pytest.approx(float(np.mean(np.asarray(episode.info.fallback))))


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"method": None, "T": None, "sigma_max": None, "oracle": True, "guard": True}, "not to the plan oracle"),
        ({"guard": True, "best_of": 2}, "--guard applies to one solve per step, not to --best-of."),
        ({"guard": True, "guard_T": 1}, "the guard's T must be an integer >= 2"),
    ],
)
def test_a_guard_on_another_task_is_refused_where_it_does_not_apply(kwargs, words):
    with pytest.raises(InputError, match=words):
        _gate_config(**kwargs)

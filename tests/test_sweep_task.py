"""``alpmbd sweep --task NAME``: the fixed-schedule grid on a registered non-vehicle task (its random starts, as
``alpmbd evaluate --task`` runs them), resumable point by point, for a built-in task and for one a plugin registers;
a policy trained on the task is a candidate; vehicle-only options are refused in one sentence."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from alpmbd import cli, records
from alpmbd.experiments import sweep
from alpmbd.validation import InputError

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "own_scheduled_task.py"
SIZES = ["--samples", "8", "--horizon", "5", "--temperature", "0.1", "--quiet"]
GATE = ["--task", "point-gate", "--task-option", "max_steps=6", "--episodes", "3"]


def _json(path: Path):
    return json.loads(path.read_text())


def _points(out: Path) -> dict:
    """``{name: point}`` of a sweep folder's book of points."""
    return records.read_book(out / sweep.POINTS_BOOK)


def test_a_sweep_on_point_gate_writes_its_points_and_pareto_and_resumes(tmp_path, capsys):
    out = tmp_path / "sweep"
    assert cli.main(["sweep", *GATE, "--quick", *SIZES, "--out", str(out)]) == 0
    names = [p.name for p in sweep.grid_points(sweep.QUICK_GRID)]
    assert sorted(_points(out)) == sorted(names) and not (out / "points").exists()
    payload = _json(out / "sweep.json")
    assert payload["config"]["task"] == "point-gate" and payload["config"]["task_options"] == [["max_steps", "6"]]
    assert payload["config"]["episodes"] == 3 and [r["name"] for r in payload["points"]] == names
    assert payload["pareto"]["T"] and payload["pareto"]["ms"] == []  # no latency measured on a task
    for row in payload["points"]:
        assert row["summary"]["episodes"] == 3 and row["summary"]["mean_T"] == row["scheduler"]["T"]
    md = (out / "pareto.md").read_text()
    assert md.startswith("# Sweep on task point-gate (3 episodes from its random starts, N=8, H=5)")
    assert (out / "pareto.png").stat().st_size > 10_000
    assert "sweep: 8 points (0 resumed from earlier runs)" in capsys.readouterr().out

    # a point is the episodes alpmbd evaluate --task gives for its schedule: task_evaluation's, not a copy
    argv = ["evaluate", *GATE, "--method", "lp", "--T", "3", "--sigma-max", "0.5", *SIZES, "--out", str(tmp_path / "e")]
    assert cli.main(argv) == 0
    alone = [e["reward"] for e in _json(tmp_path / "e" / "episodes.json")["episodes"]]
    assert [e["reward"] for e in _points(out)["lp-sigma0.5-T3"]["episodes"]] == alone

    # resume: a deleted point is redone to the same episodes, the others are read back
    before = _points(out)
    records.write_book(out / sweep.POINTS_BOOK, {n: r for n, r in before.items() if n != "lp-sigma0.5-T3"})
    assert cli.main(["sweep", *GATE, "--quick", *SIZES, "--out", str(out)]) == 0
    assert "(7 resumed from earlier runs)" in capsys.readouterr().out
    after = _points(out)
    assert [e["reward"] for e in after["lp-sigma0.5-T3"]["episodes"]] == alone
    assert all(after[n] == r for n, r in before.items() if n != "lp-sigma0.5-T3")

    other = ["sweep", "--task", "point-gate", "--task-option", "max_steps=7", "--episodes", "3", "--quick", *SIZES]
    assert cli.main([*other, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "holds a sweep with task_options=[['max_steps', '6']]" in err and err.count("\n") == 1
    assert cli.main(["sweep", "--quick", *SIZES, "--out", str(out)]) == 2  # the vehicle into a point-gate sweep
    assert "holds a sweep with task='point-gate', this run has task='vehicle'" in capsys.readouterr().err


def test_a_folder_written_before_task_resumes_as_the_vehicles(tmp_path):
    old = {k: v for k, v in json.loads(json.dumps(sweep.dataclasses.asdict(sweep.SweepConfig()))).items()}
    for key in ("task", "task_options", "imports", "episodes"):
        del old[key]
    (tmp_path / "config.json").write_text(json.dumps(old))
    sweep._check_resume(sweep.SweepConfig(), tmp_path)  # the same vehicle sweep
    with pytest.raises(InputError, match="holds a sweep with task='vehicle', this run has task='point-gate'"):
        sweep._check_resume(sweep.SweepConfig(task="point-gate"), tmp_path)


def test_a_sweep_on_a_plugin_task(tmp_path):
    out = tmp_path / "park"
    argv = ["sweep", "--import", str(EXAMPLE), "--task", "park", "--task-option", "max_steps=5", "--episodes", "2"]
    assert cli.main([*argv, "--quick", *SIZES, "--out", str(out)]) == 0
    payload = _json(out / "sweep.json")
    assert payload["config"]["task"] == "park" and payload["config"]["imports"] == ["examples/own_scheduled_task.py"]
    lp = _points(out)["lp-sigma1.8-T5"]
    assert lp["task"] == "park" and lp["num_steps"] == 5 and len(lp["episodes"]) == 2
    assert lp["summary"]["collision_rate"] is None and lp["summary"]["reward"]["mean"] < 0  # no collision metric
    assert "| - | - | - |" in (out / "pareto.md").read_text()


def test_a_policy_trained_on_the_task_is_a_candidate_of_its_sweep(tmp_path, capsys):
    policy = tmp_path / "gate-policy"
    argv = ["train", "--task", "point-gate", "--task-option", "max_steps=6", "--envs", "2", "--rollout", "4"]
    assert cli.main([*argv, "--steps", "16", "--quiet", "--out", str(policy)]) == 0
    out = tmp_path / "sweep"
    assert cli.main(["sweep", *GATE, "--quick", "--policies", str(policy), *SIZES, "--out", str(out)]) == 0
    payload = _json(out / "sweep.json")
    row = payload["points"][-1]
    assert (row["name"], row["kind"], row["method"]) == ("alp0-gate-policy", "alp", "ALP-MBD")
    (check,) = payload["target"]["policies"]
    assert check["name"] == "alp0-gate-policy" and len(check["all_compared"]) == len(payload["points"]) - 1
    assert check["collides_no_more"] is None and check["collision_rate"] is None  # point-gate: no collision metric
    assert "## The target: ALP against every fixed schedule" in (out / "pareto.md").read_text()
    # the candidate's episodes are those alpmbd evaluate --task --policy gives
    argv = ["evaluate", *GATE, "--policy", str(policy), *SIZES, "--out", str(tmp_path / "e")]
    assert cli.main(argv) == 0
    alone = [e["reward"] for e in _json(tmp_path / "e" / "episodes.json")["episodes"]]
    assert [e["reward"] for e in _points(out)["alp0-gate-policy"]["episodes"]] == alone

    capsys.readouterr()
    other = ["sweep", "--task", "point-gate", "--episodes", "3", "--quick", "--policies", str(policy), *SIZES]
    assert cli.main([*other, "--out", str(tmp_path / "x")]) == 2  # the policy's max_steps 6 is not the sweep's
    err = capsys.readouterr().err
    assert "records the task options {'max_steps': 6}, which change the sweep's task" in err
    assert err.count("\n") == 1 and not (tmp_path / "x").exists()
    # an evaluate folder on the sweep's episodes is a candidate as it is (read, not re-run); on others, refused
    evaluated = ["sweep", *GATE, "--quick", "--policies", str(tmp_path / "e"), *SIZES]
    assert cli.main([*evaluated, "--out", str(out)]) == 0
    placed = _json(out / "sweep.json")["points"][-1]
    assert (placed["name"], placed["summary"]["reward"]) == ("alp0-e", row["summary"]["reward"])
    # the same evaluation as if run with other episodes, or other task options: refused, nothing written
    import shutil

    for name, change in (("e2", {"episodes": 2}), ("e3", {"task_options": [["max_steps", "5"]]})):
        shutil.copytree(tmp_path / "e", tmp_path / name)
        (tmp_path / name / "config.json").write_text(json.dumps(_json(tmp_path / "e" / "config.json") | change))
    capsys.readouterr()
    for name, message in (
        ("e2", "has episodes=2, the sweep episodes=3"),
        ("e3", "has task options {'max_steps': '5'}, the sweep {'max_steps': '6'}"),
    ):
        again = ["sweep", *GATE, "--quick", "--policies", str(tmp_path / name), *SIZES]
        assert cli.main([*again, "--out", str(tmp_path / "x")]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1 and not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    "argv, message",
    [
        ([*GATE, "--tracks", "s"], "--tracks applies to the vehicle task, not to task 'point-gate'."),
        ([*GATE, "--seeds", "2"], "--seeds applies to the vehicle task, not to task 'point-gate'."),
        ([*GATE, "--policies", "somewhere"], "--policies entry somewhere is neither a policy folder (policy.json)"),
        ([*GATE, "--retime"], "--retime applies to the vehicle task"),
        (["--task-option", "max_steps=3"], "--task-option applies to a non-vehicle --task"),
        (["--task", "point-gate", "--task-option", "wings=2"], "task 'point-gate' has no option 'wings'"),
        (["--task", "boat"], "unknown task 'boat'"),
        ([*GATE, "--episodes", "0"], "episodes must be an integer >= 1, got 0."),
    ],
)
def test_vehicle_only_sweep_options_are_refused_for_another_task(argv, message, tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["sweep", *argv, "--quick", "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and not out.exists()

"""A non-vehicle evaluation's batches (:mod:`alpmbd.evaluation.batch_store`): kept as they finish, so that an
interrupted ``alpmbd evaluate`` resumes at its first unfinished batch with the records of an uninterrupted run;
batches of other settings are refused; the vehicle refuses a cluster executor. (On Ray: ``tests/test_executor.py``.)
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from alpmbd import InputError, cli
from alpmbd.evaluation import batch_store, task_evaluation
from alpmbd.experiments import evaluate

GATE = ["evaluate", "--task", "point-gate", "--task-option", "max_steps=6", "--episodes", "5", "--batch", "2"]
LP = ["--method", "lp", "--T", "3", "--samples", "8", "--horizon", "5", "--quiet"]


def _episodes(out: Path) -> list:
    return json.loads((out / "episodes.json").read_text())["episodes"]


def test_a_tree_of_arrays_round_trips_through_its_flat_names():
    tree = {"reward": np.arange(3.0), "tags": {"kind": np.array([1, 2, 0])}, "empty": {}}
    flat = batch_store.flatten(tree)
    assert sorted(flat) == ["empty/", "reward", "tags/kind"]
    back = batch_store.unflatten(flat)
    assert sorted(back) == ["empty", "reward", "tags"] and back["empty"] == {}
    np.testing.assert_array_equal(back["tags"]["kind"], [1, 2, 0])
    assert batch_store.fingerprint({"a": 1, "b": [2]}) == batch_store.fingerprint({"b": [2], "a": 1})
    assert batch_store.fingerprint({"a": 1}) != batch_store.fingerprint({"a": 2})


def test_an_interrupted_evaluation_resumes_at_its_first_unfinished_batch_with_the_same_records(tmp_path, monkeypatch):
    whole = tmp_path / "whole"
    assert cli.main([*GATE, *LP, "--out", str(whole)]) == 0
    expected = _episodes(whole)
    assert len(expected) == 5 and not (whole / evaluate.BATCHES).exists()  # 3 batches of 2, no batch left behind

    run_batch = task_evaluation.run_batch

    def stopped_at_batch_2(batches, b):
        if b == 2:
            raise KeyboardInterrupt
        return run_batch(batches, b)

    out = tmp_path / "resumed"
    monkeypatch.setattr(task_evaluation, "run_batch", stopped_at_batch_2)
    assert cli.main([*GATE, *LP, "--out", str(out)]) == 130  # Ctrl-C: what finished is kept
    assert sorted(p.name for p in (out / evaluate.BATCHES).iterdir()) == ["batch-00000.npz", "batch-00001.npz"]
    assert not (out / "episodes.json").exists()

    ran = []
    monkeypatch.setattr(task_evaluation, "run_batch", lambda batches, b: ran.append(b) or run_batch(batches, b))
    assert cli.main([*GATE, *LP, "--out", str(out)]) == 0
    assert ran == [2]  # only the unfinished batch
    assert _episodes(out) == expected
    summary = json.loads((out / "summary.json").read_text())
    assert (
        summary["resumed_batches"] == 2
        and summary["summary"] == json.loads((whole / "summary.json").read_text())["summary"]
    )
    assert not (out / evaluate.BATCHES).exists()


def test_batches_of_other_settings_are_refused_before_the_config_is_replaced(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"

    run_batch = task_evaluation.run_batch

    def stopped_at_batch_1(batches, b):
        if b == 1:
            raise KeyboardInterrupt
        return run_batch(batches, b)

    monkeypatch.setattr(task_evaluation, "run_batch", stopped_at_batch_1)
    assert cli.main([*GATE, *LP, "--out", str(out)]) == 130
    before = (out / "config.json").read_text()
    other = [*LP[:3], "4", *LP[4:]]  # --T 4
    assert cli.main([*GATE, *other, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert re.search(r"batch-00000\.npz is a batch of an evaluation with other settings; give a new --out", err)
    assert (out / "config.json").read_text() == before


def test_the_vehicle_evaluation_refuses_a_cluster_executor_in_one_sentence():
    from alpmbd.experiments import executor
    from alpmbd.experiments.evaluate_config import EvaluateConfig

    pytest.importorskip("ray")
    with pytest.raises(InputError, match=r"^--executor ray runs the batches of a non-vehicle --task; .*\)\.$"):
        evaluate.run(EvaluateConfig(method="lp"), Path("unused"), executor=executor.ExecutorConfig("ray"))

"""Where units run (:mod:`alpmbd.experiments.executor`): in order here, or on a local Ray cluster of 2 workers.

On Ray: 4 Table I cells, 2 sweep points, 2 training seeds and an evaluation's 3 batches give the records of the
serial run; a unit whose worker is killed on its first try still completes; a unit that raises fails once, with its
sentence, while the others are written; bad input is refused before anything is submitted.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import sys
from pathlib import Path

import pytest

from alpmbd import InputError, cli, records
from alpmbd.experiments import executor, sweep, table1

TIMING_FIELDS = {"solve_s", "compile_s", "compiled_in_this_cell", "finished_at", "threads"}
"""Fields of a cell record that say how long and where it ran, not what it found (the threads: the worker's
declared cores, against every core here)."""


def _double(x: int) -> int:
    return 2 * x


def _refuse(x: int) -> int:
    raise InputError(f"unit input {x} is out of range: it must be below 3.")


def test_local_units_run_in_order_here_and_a_failure_stops_at_once():
    seen = []
    units = [executor.Unit(f"u{i}", _double, (i,)) for i in range(3)]
    executor.run_units(units, executor.LOCAL, lambda unit, result: seen.append((unit.name, result)))
    assert seen == [("u0", 0), ("u1", 2), ("u2", 4)]
    seen.clear()
    units = [executor.Unit("a", _double, (1,)), executor.Unit("b", _refuse, (5,)), executor.Unit("c", _double, (2,))]
    with pytest.raises(InputError, match="unit input 5 is out of range"):
        executor.run_units(units, executor.LOCAL, lambda unit, result: seen.append(unit.name))
    assert seen == ["a"]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"kind": "slurm"}, "executor must be one of local, ray; got 'slurm'."),
        ({"cores_per_unit": 0}, "cores_per_unit must be an integer >= 1, got 0."),
        ({"kind": "ray", "cores_per_unit": 4, "num_cpus": 2}, "num_cpus must be an integer >= 4, got 2."),
        ({"address": "10.0.0.1:6379"}, "--address 10.0.0.1:6379 needs --executor ray"),
    ],
)
def test_a_bad_executor_is_refused_in_one_sentence(kwargs, message):
    with pytest.raises(InputError, match=re.escape(message)):
        executor.ExecutorConfig(**kwargs)


def test_a_unit_environment_declares_its_cores_to_jax_and_mujoco(monkeypatch):
    monkeypatch.setenv("XLA_FLAGS", "--xla_force_host_platform_device_count=8 --xla_cpu_enable_fast_math=false")
    one = executor.unit_environment(1)
    assert one["ALPMBD_UNIT_CORES"] == one["OMP_NUM_THREADS"] == "1"
    assert one["XLA_FLAGS"].split() == [
        "--xla_cpu_enable_fast_math=false",
        "--xla_force_host_platform_device_count=1",
        "--xla_cpu_multi_thread_eigen=false",
    ]
    assert executor.unit_environment(4)["XLA_FLAGS"].split()[-1] == "--xla_force_host_platform_device_count=4"
    monkeypatch.setenv("ALPMBD_UNIT_CORES", "3")
    assert executor.unit_cores() == 3


def test_without_ray_the_ray_executor_says_how_to_install_it_before_anything_runs(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    out = tmp_path / "t1"
    argv = ["table1", "--tasks", "hopper", "--methods", "lp", "--seeds", "1", "--backend", "mujoco"]
    assert cli.main([*argv, "--executor", "ray", "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--executor ray needs Ray, which is not installed: pip install 'alpmbd[cluster]'." in err
    assert err.count("\n") == 1 and not out.exists()


TRAIN = ["train", "--task", "point-gate", "--task-option", "max_steps=6", "--envs", "2", "--rollout", "4"]
TRAIN += ["--steps", "16", "--quiet"]


def _arrays(folder: Path) -> dict:
    import numpy as np

    with np.load(folder / "policy.npz") as f:
        return {k: f[k].tolist() for k in f.files}


@pytest.fixture(scope="module")
def serial_training(tmp_path_factory) -> Path:
    """A folder holding ``seeds`` (``TRAIN --seeds 0,1``) and ``one`` (``TRAIN --seed 1``), trained here, serially.

    The tests below that write into it copy it first; the Ray test compares its seeds with them."""
    folder = tmp_path_factory.mktemp("serial-training")
    assert cli.main([*TRAIN, "--seeds", "0,1", "--out", str(folder / "seeds")]) == 0
    assert cli.main([*TRAIN, "--seed", "1", "--out", str(folder / "one")]) == 0
    return folder


def test_train_seeds_are_the_runs_of_train_seed_and_a_rerun_resumes_them(serial_training, tmp_path, capsys):
    shutil.copytree(serial_training, tmp_path, dirs_exist_ok=True)
    out = tmp_path / "seeds"
    assert sorted(p.name for p in out.iterdir()) == ["seed0", "seed1"]
    assert _arrays(out / "seed1") == _arrays(tmp_path / "one") != _arrays(out / "seed0")
    assert json.loads((out / "seed1" / "config.json").read_text())["ppo"]["seed"] == 1
    capsys.readouterr()
    assert cli.main([*TRAIN, "--seeds", "0,1", "--out", str(out)]) == 0  # finished: resumed, nothing trained
    assert capsys.readouterr().out.count("trained 2 iterations into") == 2
    assert cli.main(["train", "--resume", str(out), "--quiet"]) == 0
    assert _arrays(out / "seed1") == _arrays(tmp_path / "one")
    for argv, message in [
        ([*TRAIN, "--seeds", "0,1", "--w-T", "0.5", "--out", str(out)], "holds a training run with another config"),
        ([*TRAIN, "--seeds", "0,1", "--seed", "3", "--out", str(tmp_path / "x")], "--seeds 0,1 and --seed 3 exclude"),
        ([*TRAIN, "--seeds", "0,0", "--out", str(tmp_path / "x")], "--seeds lists a seed more than once"),
        ([*TRAIN, "--executor", "ray", "--out", str(tmp_path / "x")], "--executor ray runs the seeds of --seeds"),
    ]:
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, err


# -- on a local Ray cluster of 2 workers ------------------------------------------------------------------------------
ray = pytest.importorskip("ray")
ON_RAY = executor.ExecutorConfig("ray", num_cpus=2)


@pytest.fixture(scope="module")
def cluster():
    """One local cluster of 2 CPUs for the module (the executor joins a running Ray and leaves it up)."""
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers get this module's units by value
    yield
    ray.shutdown()


def _cells(out: Path, config: table1.Table1Config) -> dict:
    return {
        (m, s): json.loads(table1.cell_path(out, "hopper", m, s).read_text())
        for m in config.methods
        for s in config.seed_range
    }


def test_ray_units_write_the_records_of_the_serial_run(cluster, serial_training, tmp_path, monkeypatch):
    # 4 Table I cells: mujoco hopper (MuJoCo's C engine: quick to build in a fresh worker), two methods x two seeds
    config = table1.Table1Config(
        tasks=("hopper",), methods=("lp", "cem"), seeds=2, num_samples=16, T=3, horizon=5, backend="mujoco",
        devices=1, render=False,
    )  # fmt: skip
    serial = table1.run(config, tmp_path / "serial", progress=False)
    on_ray = table1.run(config, tmp_path / "ray", progress=False, executor=ON_RAY, records=tmp_path / "records")
    assert serial["cells_run"] == on_ray["cells_run"] == 4 and on_ray["executor"]["kind"] == "ray"
    a, b = _cells(tmp_path / "serial", config), _cells(tmp_path / "ray", config)
    for cell in a:
        assert b[cell]["actions"] == a[cell]["actions"] and b[cell]["score"] == a[cell]["score"]
        assert {k: v for k, v in b[cell].items() if k not in TIMING_FIELDS} == {
            k: v for k, v in a[cell].items() if k not in TIMING_FIELDS
        }
        assert b[cell]["threads"] == 1  # the unit's declared core
    assert len(records.read_book(tmp_path / "records" / "cells.jsonl")) == 4  # compact records, written here
    rows = json.loads((tmp_path / "ray" / "table1.json").read_text())["rows"]["hopper"]["methods"]
    assert {m: r["per_seed"] for m, r in rows.items()} == {
        m: r["per_seed"] for m, r in serial["rows"]["hopper"]["methods"].items()
    }
    # interrupted on the cluster, resumed locally: nothing is run again
    assert table1.run(config, tmp_path / "ray", progress=False)["cells_run"] == 0

    # 2 sweep points: a serial sweep, two of its points deleted, then redone by the cluster
    out = tmp_path / "sweep"
    gate = ["--task", "point-gate", "--task-option", "max_steps=6", "--episodes", "3", "--quick"]
    sizes = ["--samples", "8", "--horizon", "5", "--temperature", "0.1", "--quiet", "--out", str(out)]
    assert cli.main(["sweep", *gate, *sizes]) == 0
    before = records.read_book(out / sweep.POINTS_BOOK)
    redo = ["lp-sigma0.5-T3", "cem-T3"]
    records.write_book(out / sweep.POINTS_BOOK, {n: r for n, r in before.items() if n not in redo})
    assert cli.main(["sweep", *gate, *sizes, "--executor", "ray"]) == 0
    after = records.read_book(out / sweep.POINTS_BOOK)
    assert sorted(after) == sorted(before)
    for name in redo:
        assert {k: v for k, v in after[name].items() if k != "wall_s"} == {
            k: v for k, v in before[name].items() if k != "wall_s"
        }

    # training seeds: each a unit that writes its own run folder, the run train --seed K makes
    assert cli.main([*TRAIN, "--seeds", "0,1", "--executor", "ray", "--out", str(tmp_path / "seeds")]) == 0
    for seed in ("seed0", "seed1"):
        assert _arrays(tmp_path / "seeds" / seed) == _arrays(serial_training / "seeds" / seed)
    assert _arrays(tmp_path / "seeds" / "seed1") == _arrays(serial_training / "one")

    # an evaluation's 3 batches (5 episodes, 2 a batch) of that policy, given relative to here: the serial records
    shutil.copytree(serial_training / "one", tmp_path / "one")
    monkeypatch.chdir(tmp_path)
    evaluate = ["evaluate", "--task", "point-gate", "--policy", "one", "--episodes", "5", "--batch", "2", "--quiet"]
    assert cli.main([*evaluate, "--samples", "8", "--horizon", "5", "--out", "ev-serial"]) == 0
    assert cli.main([*evaluate, "--samples", "8", "--horizon", "5", "--executor", "ray", "--out", "ev-ray"]) == 0
    serial, on_ray = (json.loads(Path(f"{o}/episodes.json").read_text()) for o in ("ev-serial", "ev-ray"))
    assert on_ray == serial and len(serial["episodes"]) == 5


def _killed_on_first_try(marker: str, x: int) -> int:
    """Kill this worker process the first time (a lost worker), then return ``2 x``."""
    path = Path(marker)
    if not path.exists():
        path.write_text("tried")
        os.kill(os.getpid(), signal.SIGKILL)
    return 2 * x


def _counted_refusal(counter: str, x: int) -> int:
    path = Path(counter)
    path.write_text(str(int(path.read_text() or 0) + 1) if path.exists() else "1")
    raise InputError(f"unit input {x} is out of range: it must be below 3.")


def test_a_lost_worker_is_retried_and_a_failing_unit_fails_once_after_the_others(cluster, tmp_path, monkeypatch):
    seen = {}
    units = [
        executor.Unit("killed", _killed_on_first_try, (str(tmp_path / "marker"), 21)),
        executor.Unit("refused", _counted_refusal, (str(tmp_path / "count"), 7)),
        executor.Unit("plain", _double, (5,)),
    ]
    with pytest.raises(InputError, match=r"^unit input 7 is out of range: it must be below 3\.$"):
        executor.run_units(units, ON_RAY, lambda unit, result: seen.__setitem__(unit.name, result))
    assert seen == {"killed": 42, "plain": 10}  # the lost worker's unit ran again; the others were written
    assert (tmp_path / "marker").read_text() == "tried" and (tmp_path / "count").read_text() == "1"

    # bad input is refused before anything is submitted: another budget in a Table I folder
    config = table1.Table1Config(tasks=("hopper",), methods=("lp",), seeds=1, num_samples=8, T=3, horizon=4,
                                 backend="mujoco", devices=1, render=False)  # fmt: skip
    (tmp_path / "t1").mkdir()
    (tmp_path / "t1" / "config.json").write_text(
        json.dumps(
            {
                "config": {"backend": "mujoco", "temperature": None},
                "budget": {"num_samples": 16, "T": 3, "horizon": 4},
                "methods": {},
            }
        )  # fmt: skip
    )
    submitted = []
    monkeypatch.setattr(executor, "run_units", lambda *a: submitted.append(a))
    with pytest.raises(InputError, match="holds a table1 sweep with another protocol, budget"):
        table1.run(config, tmp_path / "t1", progress=False, executor=ON_RAY)
    assert submitted == [] and not (tmp_path / "t1" / "cells").exists()

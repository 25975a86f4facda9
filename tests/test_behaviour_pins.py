"""Committed results re-run to their recorded numbers: the refactors of the code under them changed nothing.

Each test re-runs a small part of a committed result with today's code and compares it with the
record (its episodes' rewards to float32 rounding: a batch of another size rounds differently in
the last digit). Old run folders and policies load as they are.

The committed results each test reads are the constants below (one place to change when a
result folder moves).

The records were made on one CPU, and XLA compiles for the CPU it runs on: on a CPU with another vector
instruction set (``provenance.vector_isa``) the same code rounds differently in the last digits, and a
closed-loop episode drifts with it (a step or two over 140). Such a CPU's own numbers are pinned under
``MACHINE_PINS`` (``pytest tests/test_behaviour_pins.py -n 0 --record-machine-pins`` writes them, on code that
reproduces the records on their own CPU), and a re-run there is held to them as exactly as the records hold
their own CPU; a CPU of an instruction set with no pins is held to the records.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
from pathlib import Path

import pytest

from alpmbd import provenance, records
from alpmbd.adaptive import checkpoint, policy_io
from alpmbd.evaluation import batched_episodes as be
from alpmbd.experiments import train_scheduler as ts
from alpmbd.policies import SHIPPED_POLICY
from alpmbd.tasks.vehicle import seed_sets

ROOT = Path(__file__).resolve().parents[1]

SWEEP_POINTS = ROOT / "results/sweeps/val/points.jsonl"
"""The points of ``alpmbd sweep --tracks val``, one record each (its episodes too)."""
TRAINING_RUNS = ROOT / "results/training"
"""The development rounds' training runs (each ``<run>/policy.*``; curves and provenance in ``runs.jsonl``)."""
SHIPPED_RUN = ROOT / "alpmbd/policies/alp-tracks"
"""The run that made the shipped policy: its config, curve, policy and provenance."""
TABLE1_QUICK_MUJOCO = ROOT / "results/table1-quick-mujoco"
"""``alpmbd table1 --scale quick --backend mujoco``: ``config.json`` and the compact records (``records/``)."""
TABLE2_S20 = ROOT / "results/table2-s20"
"""``alpmbd table2`` on track ``s`` with 20 seeds: ``config.json`` and ``table2.json`` (per-seed episodes per row)."""
MACHINE_PINS = ROOT / "tests/machine_pins"
"""``<vector isa>/<pin>.json``: what a re-run below gives on CPUs of that instruction set, where it is not what the
records' CPU gave (``{"recorded": provenance, "values": ...}``)."""


@dataclasses.dataclass(frozen=True)
class MachinePins:
    """The numbers a re-run must give on this machine: its instruction set's pins where it has them, else the records'.

    ``record`` (``--record-machine-pins``) writes the re-run's numbers as this instruction set's pins and skips.
    """

    isa: str
    record: bool
    root: Path = MACHINE_PINS

    def expected(self, name: str, now, recorded):
        """``(what now must equal, where that came from)``: this instruction set's pin ``name``, else ``recorded``."""
        path = self.root / self.isa / f"{name}.json"
        if self.record:
            path.parent.mkdir(parents=True, exist_ok=True)
            origin = {"code_revision": provenance.code_revision(), "machine": provenance.machine()}
            payload = {"recorded": origin | {"libraries": provenance.library_versions()}, "values": now}
            path.write_text(json.dumps(payload, indent=1) + "\n")
            pytest.skip(f"recorded {provenance.portable_path(path)}")
        if path.exists():
            return json.loads(path.read_text())["values"], f"pinned for {self.isa} in {provenance.portable_path(path)}"
        return recorded, f"the records' (no pins for this CPU's {self.isa} in {provenance.portable_path(self.root)})"


@pytest.fixture
def pins(request) -> MachinePins:
    return MachinePins(provenance.vector_isa(), bool(request.config.getoption("--record-machine-pins")))


def test_a_machine_pin_is_what_its_instruction_set_is_held_to_and_the_records_elsewhere(tmp_path):
    with pytest.raises(pytest.skip.Exception, match="recorded"):
        MachinePins("x86_64-avx9", record=True, root=tmp_path).expected("pin", [1.5, 2], [0.0])
    payload = json.loads((tmp_path / "x86_64-avx9/pin.json").read_text())
    assert payload["values"] == [1.5, 2] and payload["recorded"]["machine"]["vector_isa"] == provenance.vector_isa()
    assert MachinePins("x86_64-avx9", record=False, root=tmp_path).expected("pin", [9], [0.0])[0] == [1.5, 2]
    assert MachinePins("x86_64-avx2", record=False, root=tmp_path).expected("pin", [9], [0.0])[0] == [0.0]


EPISODE_FIELDS = ("track", "steps", "collision_steps", "reached_goal", "reward")
"""What a sweep point's pin holds of each episode."""


def test_a_committed_sweep_point_re_runs_to_its_recorded_episodes(pins):
    # results/sweeps/val (alpmbd sweep --tracks val): LP-MBD sigma_max 0.3 at T = 5, the first two validation tracks
    recorded = records.read_book(SWEEP_POINTS)["lp-sigma0.3-T5"]["episodes"][:2]
    scheduler = be.fixed_scheduler("lp", 5, {"sigma_max": 0.3}, num_samples=100, temperature=0.03)
    result = be.evaluate_episodes(seed_sets.validation_tracks()[:2], scheduler, progress=False)
    now = [{k: e[k] for k in EPISODE_FIELDS} for e in result["episodes"]]
    expected, source = pins.expected("sweep-lp-sigma0.3-T5", now, [{k: e[k] for k in EPISODE_FIELDS} for e in recorded])
    for a, b in zip(now, expected, strict=True):
        exact = ("track", "steps", "collision_steps", "reached_goal")
        assert {k: a[k] for k in exact} == {k: b[k] for k in exact}, source
        assert a["reward"] == pytest.approx(b["reward"], rel=1e-5), source


def test_old_run_folders_and_the_shipped_policies_still_load():
    for name in ("alp-tracks", "alp-s"):
        policy, params, meta = policy_io.load_policy(ROOT / "alpmbd/policies" / name, expect_task="vehicle")
        assert policy_io.policy_task(meta) == "vehicle" and policy.config.obs_dim in (5, 13)
    assert Path(SHIPPED_POLICY).name == "alp-tracks"
    # the development runs are records of runs.jsonl (the vehicle's) and traffic.jsonl that hold their policy
    # (policy.json and policy.npz) beside the curve, loaded in place as BOOK#NAME; no run is a folder
    assert sorted(TRAINING_RUNS.glob("*/policy.json")) == []
    vehicle = records.read_book(TRAINING_RUNS / "runs.jsonl")
    sources = [(f"{TRAINING_RUNS / 'runs.jsonl'}#{name}", record, "vehicle") for name, record in vehicle.items()]
    traffic = {}
    for book in ("traffic.jsonl", "traffic-2.jsonl"):  # rounds 1-2, then round 3 on (each book under 2 MiB)
        runs = records.read_book(TRAINING_RUNS / book)
        assert (TRAINING_RUNS / book).stat().st_size < 2 * 2**20 and not set(runs) & set(traffic)
        traffic |= runs
        sources += [(f"{TRAINING_RUNS / book}#{name}", record, "traffic") for name, record in runs.items()]
    for source, record, task in sources:
        policy, params, meta = policy_io.load_policy(source, expect_task=task)
        config = ts.TrainConfig.from_dict(meta["train_config"])
        assert config.task == task and config.observation in ("paper", "preview")
        assert dict(config.task_options) == ({} if task == "vehicle" else {"count": 256})
        assert config.sigma_low > 0 and config.ppo.reward_scale > 0
        assert record["curve"]["iteration"][-1] == meta["iteration"]
        assert config.guard == name_of(source).startswith("traffic-guard-")  # only round 3's runs trained with it
        # round 5's adaptive CEM is the only ACEM scheduler, and solves with CEM's elites
        acem = name_of(source).startswith("traffic-acem-")
        assert (policy.space.kind == "acem") == acem == (config.scheduler == "acem")
        assert (policy.space.sampler_config(8, 0.1).weighting == "elite") == acem
    # round 3: w_T 0.1 and 0.3 (seed 0); round 4: narrow, seeds 0-2; round 5: acem, seeds 0-2, w_T 0.1 and 0.3
    assert (len(vehicle), len(traffic)) == (9, 25)


def name_of(source) -> str:
    """A training run's name: its folder's, or its record's in a book (``BOOK#NAME``)."""
    return str(source).rsplit("#", 1)[-1] if "#" in str(source) else Path(source).name


def test_the_first_ppo_iteration_of_the_shipped_run_re_runs_to_its_curve(pins):
    # the run that made alpmbd/policies/alp-tracks (8 x 64 steps per iteration, N = 100, H = 50, 2,048
    # generated tracks): its config.json rebuilds the run, and ppo.train reproduces its curve
    from alpmbd.adaptive import ppo

    run = SHIPPED_RUN
    config = ts.TrainConfig.from_dict(checkpoint.load_json(run / "config.json"))
    env, policy = config.build()
    rows = []
    ppo.train(
        env,
        policy,
        config.ppo,
        until=1,
        on_iteration=lambda s, m: rows.append(ts._curve_row(int(s.iteration), 0, 0, m)),
    )
    floats = ("sigma_max", "reward", "task_reward", "policy_loss", "value_loss", "entropy")
    now = [{k: float(row[k]) for k in ("collisions", "episodes", "T", *floats)} for row in rows]
    recorded = [{k: float(row[k]) for k in now[0]} for row in ts.read_curve(run / "curve.csv")[:1]]
    expected, source = pins.expected("ppo-first-iteration", now, recorded)
    for a, b in zip(now, expected, strict=True):
        assert (a["collisions"], a["episodes"], a["T"]) == (b["collisions"], b["episodes"], b["T"]), source
        if expected is not recorded:  # this instruction set's own numbers
            assert a == pytest.approx(b, rel=1e-6), source
            continue
        # What is exact on any CPU: the sampled actions' T and the episode counts. The floats are exact on the
        # CPU the run was recorded on; on another one (measured on a 2-core AMD EPYC with AVX-512, 2026-12-24)
        # the networks' dot products round differently (sigma_max 7.6e-5 relative), the closed-loop episodes
        # drift with it, and the first iteration's reward differs by 2.1e-3 relative, its policy loss by 1.8e-4
        # (absolute), its value loss by 9e-6 and its entropy by 4.4e-4 relative. The bounds are 5x those.
        assert a["sigma_max"] == pytest.approx(b["sigma_max"], rel=4e-4), source
        for key in ("reward", "task_reward"):
            assert a[key] == pytest.approx(b[key], rel=1.1e-2), (key, source)
        assert a["policy_loss"] == pytest.approx(b["policy_loss"], abs=1e-3), source
        assert a["value_loss"] == pytest.approx(b["value_loss"], rel=5e-5), source
        assert a["entropy"] == pytest.approx(b["entropy"], rel=2.2e-3), source


def test_a_committed_table1_row_re_runs_to_its_recorded_scores(tmp_path):
    # the Reacher row of the quick MuJoCo sweep (N = 192, T = 12, H = 50; MuJoCo's C engine, protocol ours): every
    # method's 5 seeds, re-run by the sweep itself from the recorded configuration (10 to 15 s on a 2-core CPU),
    # against the committed compact records; bit-identical on a 2-core Intel Xeon (recorded on an AMD EPYC; jax
    # 0.10.2); rel 1e-6 leaves room for float32 rounding
    pytest.importorskip("mujoco")
    from alpmbd.experiments import table1
    from alpmbd.experiments.table1 import cells as cells_lib

    fields = checkpoint.load_json(TABLE1_QUICK_MUJOCO / "config.json")["config"]
    config = table1.Table1Config(**{k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()})
    assert (config.backend, config.budget, config.protocol) == ("mujoco", table1.QUICK, "ours") and not config.render
    config = dataclasses.replace(config, tasks=("reacher",))
    book = cells_lib.read_compact_book(TABLE1_QUICK_MUJOCO / "records")
    then = {(t, m, s): book[cells_lib.cell_name(t, m, s)] for t, m, s in itertools.product(
        config.tasks, config.methods, config.seed_range)}  # fmt: skip
    now_cells = {}
    payload = table1.run(config, tmp_path / "table1", progress=False)
    for cell in then:
        now_cells[cell] = json.loads(table1.cell_path(tmp_path / "table1", *cell).read_text())
    for cell, record in then.items():
        assert now_cells[cell]["key"] == record["key"], cell  # the same cell: protocol, temperature, budget
        for field in ("score", "best_sample_reward", "zero_action_score"):
            assert now_cells[cell][field] == pytest.approx(record[field], rel=1e-6), (cell, field)
    now, recorded = payload["rows"]["reacher"], table1.assemble(config, then)["reacher"]
    assert list(now["methods"]) == list(recorded["methods"]) == list(config.methods)
    assert now["best"] == recorded["best"]
    assert [(p["a"], p["b"], p["wins"]) for p in now["paired"]] == [
        (p["a"], p["b"], p["wins"]) for p in recorded["paired"]
    ]


def test_a_committed_table2_re_runs_to_its_recorded_episodes(tmp_path, pins):
    # results/table2-s20 (alpmbd table2, track s, 20 seeds): episode i of every row drives key(seed + i) alone on
    # the per-step path, so the first two seeds of each row (VP-MBD, LP-MBD, ALP-MBD with the shipped policy)
    # reproduce the record's first two episodes (about 15 s on a 2-core CPU, most of it compiling; bit-identical here)
    from alpmbd.experiments import table2

    fields = checkpoint.load_json(TABLE2_S20 / "config.json")
    fields.pop("provenance")
    fields["policy"] = str(ROOT / fields["policy"])  # recorded relative to the checkout
    config = dataclasses.replace(table2.Table2Config(**fields), seeds=2)
    kept = ("collisions", "reached_goal", "steps_to_goal", "steps", "nonfinite", "episode_reward", "mean_lateral_error")
    then = {
        r["method"]: [{k: e[k] for k in kept} for e in r["per_seed"][:2]]
        for r in checkpoint.load_json(TABLE2_S20 / "table2.json")["rows"]
    }
    rows = table2.run(config, tmp_path / "table2", progress=False)["rows"]
    now = {r["method"]: [{k: e[k] for k in kept} for e in r["per_seed"]] for r in rows}
    expected, source = pins.expected("table2-s20-two-seeds", now, then)
    assert list(now) == list(expected) == ["VP-MBD", "LP-MBD", "ALP-MBD"]
    for method, episodes in now.items():
        assert len(episodes) == 2
        for a, b in zip(episodes, expected[method], strict=True):
            exact = ("collisions", "reached_goal", "steps_to_goal", "steps", "nonfinite")
            assert {k: a[k] for k in exact} == {k: b[k] for k in exact}, (method, source)
            assert a["episode_reward"] == pytest.approx(b["episode_reward"], rel=1e-6), (method, source)
            assert a["mean_lateral_error"] == pytest.approx(b["mean_lateral_error"], rel=1e-6), (method, source)

"""Table I without Brax compiles: registries, configuration, cell keys, sweep identity, report, devices.

The sweep itself (solves, resume, renders) is tested on tiny budgets in ``tests/test_brax_tasks.py``.
"""

import argparse
import dataclasses
import json
import math
import statistics
import subprocess
import sys
import types

import pytest

from alpmbd import InputError, devices
from alpmbd import methods as methods_lib
from alpmbd.experiments import common, table1
from alpmbd.experiments.table1 import paper, report, sweep
from alpmbd.tasks import brax_tasks

PAPER_ORDER = ("ant", "hopper", "halfcheetah", "walker2d", "reacher", "pusher")


def _fake_task(name: str, backend: str | None = None):
    spec = brax_tasks.TASK_SPECS[name]
    return types.SimpleNamespace(name=name, backend=backend or spec.backend, temperature=spec.temperature)


def _cell(config, task: str, method: str, seed: int, score: float) -> dict:
    """A finished cell record as :meth:`table1.Runner.run_cell` writes it (made up numbers)."""
    levels = config.budget.T - 1
    return {
        "key": table1.cell_key(config, _fake_task(task), method, seed),
        "score": score,
        "best_sample_reward": score + 0.1,
        "zero_action_score": -0.5,
        "num_nonfinite_samples": 0,
        "actions": [[0.0]],
        "history": {
            "level": list(range(levels, 0, -1)),
            "proposal_std": [0.3] * levels,
            "best_sample_reward": [score + 0.1] * levels,
            "mean_sample_reward": [score - 0.1 * i for i in range(levels)],
        },
        "solve_s": 1.5,
        "compile_s": 2.0,
        "compiled_in_this_cell": seed == 0,
        "devices": 1,
        "platform": "cpu",
        "finished_at": "2024-01-01T00:00:00",
    }


def _meta() -> dict:
    return {"devices": 1, "platform": "cpu", "cells_run": 0, "cells_reused": 0, "sweep_wall_s": 1.0}


def test_rows_labels_choices_and_temperatures_come_from_the_task_specs():
    specs = brax_tasks.TASK_SPECS
    assert tuple(specs) == PAPER_ORDER == brax_tasks.TABLE_TASKS == table1.Table1Config().tasks
    assert [(s.name, s.label) for s in specs.values()] == list(paper.PAPER_ROWS)
    assert brax_tasks.TASKS == tuple(sorted(PAPER_ORDER))
    assert {n: s.temperature for n, s in specs.items()} == {  # chosen on seeds 100-104 (the last test)
        "ant": 1.0,
        "hopper": 0.1,
        "halfcheetah": 0.1,
        "walker2d": 0.1,
        "reacher": 1.0,
        "pusher": 1.0,
    }
    assert {s.temperature_source for s in specs.values()} == {"ours"}
    assert {n: s.backend for n, s in specs.items() if s.backend != "positional"} == {"pusher": "generalized"}
    with pytest.raises(dataclasses.FrozenInstanceError):
        specs["ant"].temperature = 0.2
    with pytest.raises(TypeError):
        specs["humanoid"] = specs["ant"]  # read-only registry
    with pytest.raises(InputError, match="backend must be one of positional"):
        brax_tasks.BraxTaskSpec("x", "X", "bullet", 0.1, lambda backend: None)

    # every task is a row, in the paper's order, under its label (none drops out of the table)
    config = table1.Table1Config(tasks=tuple(reversed(PAPER_ORDER)), methods=("lp",), seeds=1)
    cells = {(t, "lp", 0): _cell(config, t, "lp", 0, 0.25) for t in PAPER_ORDER}
    md = table1.format_markdown(config, table1.assemble(config, cells), _meta())
    ours = md[: md.index("## The paper's Table I")]
    assert "mean ± std over 1 seed (population std)" in ours
    positions = [ours.index(f"| {specs[t].label} | **0.25 ± 0.00** |") for t in PAPER_ORDER]
    assert positions == sorted(positions)

    parser = argparse.ArgumentParser()
    table1.add_subcommand(parser.add_subparsers(dest="command"))
    help_text = parser._subparsers._group_actions[0].choices["table1"].format_help()
    for spec in specs.values():
        assert f"{spec.name} {spec.temperature}" in " ".join(help_text.split())


def test_cell_keys_keep_their_format_so_old_cell_files_are_reused(tmp_path):
    config = table1.Table1Config(tasks=("hopper", "reacher"), seeds=1, num_samples=16, T=3)
    expected_params = {
        "cem": {"sigma": 0.3, "elite_fraction": 0.1},
        "mppi": {"sigma": 0.3},
        "vp": {"beta0": 0.0001, "beta1": 0.01},
        "lp": {"sigma_max": 1.8},
    }
    for method, params in expected_params.items():
        key = table1.cell_key(config, _fake_task("hopper"), method, 0)
        assert key == {
            "protocol": "ours",
            "task": "hopper",
            "backend": "positional",
            "method": method,
            "seed": 0,
            "N": 16,
            "T": 3,
            "H": 50,
            "temperature": 0.1,
            "params": params,
        }
        assert list(key["params"]) == list(params)  # the registered parameters' order
    # a cell file as the single-module table1 wrote it (the same key, through JSON, before keys held the
    # protocol) is reused as the protocol `ours`, and never by the protocol `paper`
    old = _cell(config, "reacher", "vp", 0, -0.2)
    old["key"] = {k: v for k, v in old["key"].items() if k != "protocol"}
    path = table1.cell_path(tmp_path, "reacher", "vp", 0)
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps(old, indent=1))
    key = table1.cell_key(config, _fake_task("reacher"), "vp", 0)
    assert table1.read_cell(path, key) == old
    assert table1.read_cell(path, key | {"protocol": "paper"}) is None
    assert table1.read_cell(path, key | {"T": 4}) is None  # stale: another budget
    assert table1.read_cell(path, key | {"params": {"beta0": 0.001, "beta1": 0.01}}) is None
    table1.write_cell(tmp_path / "again", old)
    assert table1.read_cell(table1.cell_path(tmp_path / "again", "reacher", "vp", 0), key) == old


def test_method_parameters_are_the_registered_ones_with_table1_overrides():
    config = table1.Table1Config()
    assert config.methods == methods_lib.default_methods() == ("cem", "mppi", "vp", "lp")
    # the reference's: beside ours, run when named
    assert methods_lib.method_names() == ("cem", "cem-ref", "mppi", "mppi-ref", "vp", "vp-ref", "lp")
    for name in config.methods:
        assert config.method_params(name) == methods_lib.get_spec(name).defaults()
    overridden = table1.Table1Config(sigma=0.5, sigma_max=2.0, beta1=0.02, elite_fraction=0.2)
    assert overridden.method_params("cem") == {"sigma": 0.5, "elite_fraction": 0.2}
    assert overridden.method_params("mppi") == {"sigma": 0.5}
    assert overridden.method_params("vp") == {"beta0": 1e-4, "beta1": 0.02}
    assert overridden.method_params("lp") == {"sigma_max": 2.0}
    registered = "cem, cem-ref, mppi, mppi-ref, vp, vp-ref, lp"
    with pytest.raises(InputError, match=f"method must be one of {registered}; got 'ilqr'."):
        config.method_params("ilqr")  # no silent fallback to another method's parameters
    for kwargs, message in [
        ({"sigma_max": 0}, "sigma_max must be finite and > 0, got 0."),
        ({"beta0": 1.5}, "beta0 must lie in (0, 1), got 1.5."),
        ({"sigma": -1}, "sigma must be finite and > 0, got -1."),
        ({"elite_fraction": 0}, "elite_fraction must lie in (0, 1], got 0."),
    ]:
        with pytest.raises(InputError, match=message.replace("(", r"\(").replace(")", r"\)")):
            table1.Table1Config(**kwargs)

    budget = config.budget
    built = table1.make_method("cem", config.method_params("cem"), budget, 0.4)
    assert built == methods_lib.cem(
        sigma=0.3, elite_fraction=0.1, num_samples=budget.num_samples, temperature=0.4, history=budget.T - 1
    )


def test_a_registered_method_gets_a_column_label_colour_and_cli_choice(tmp_path, flat_method):
    config = table1.Table1Config(tasks=("hopper", "reacher"), seeds=2, num_samples=16, T=4)
    assert config.methods[-1] == "flat" and config.method_params("flat") == {"sigma": 0.5}
    assert table1.Table1Config(sigma=0.2).method_params("flat") == {"sigma": 0.2}  # the override applies to it too
    cells = {
        (t, m, s): _cell(config, t, m, s, score)
        for t in config.tasks
        for m, score in (("lp", 0.3), ("flat", 0.6))
        for s in range(2)
    }
    config = dataclasses.replace(config, methods=("flat", "lp"))
    rows = table1.assemble(config, cells)
    assert rows["hopper"]["best"] == ["flat"] and rows["hopper"]["methods"]["flat"]["seeds_done"] == 2
    md = table1.format_markdown(config, rows, _meta())
    assert "| Task | LP-MBD | Flat-Test | zero actions |" in md  # registry order
    assert "mean ± std over 2 seeds (population std)" in md
    assert "| Hopper | 0.30 ± 0.00 | **0.60 ± 0.00** | -0.50 ± 0.00 |" in md
    payload = {
        "methods": list(config.methods),
        "tasks": list(config.tasks),
        "rows": rows,
        "budget": dataclasses.asdict(config.budget),
        "cells_run": 0,
        "cells_reused": 8,
        "sweep_wall_s": 1.0,
    }
    summary = table1.format_summary(payload)
    assert "Flat-Test" in summary.splitlines()[0] and "*0.60 +- 0.00" in summary
    assert table1.plot_convergence(config, cells, 0, tmp_path / "convergence.png")
    assert (tmp_path / "convergence.png").stat().st_size > 10_000

    parser = argparse.ArgumentParser()
    table1.add_subcommand(parser.add_subparsers(dest="command"))
    help_text = " ".join(parser._subparsers._group_actions[0].choices["table1"].format_help().split())
    help_text = help_text.replace("- ", "-")  # argparse may wrap a line after a name's hyphen
    choices = "comma-separated: cem,cem-ref,mppi,mppi-ref,vp,vp-ref,lp,flat"
    assert f"{choices} [the protocol's; ours: cem,mppi,vp,lp,flat, every registered" in help_text

    methods_lib.unregister_method("flat")
    registered = "cem, cem-ref, mppi, mppi-ref, vp, vp-ref, lp"
    with pytest.raises(InputError, match=f"method must be one of {registered}; got 'flat'."):
        table1.Table1Config(methods=("flat",))


def _record(methods: dict, num_samples: int = 16, backend=None, protocol=None, tasks=None) -> dict:
    """The parts of ``config.json`` the sweep identity reads (plus fields it ignores); without ``protocol`` and
    ``tasks``, as the single-module table1 wrote it."""
    record = {
        "experiment": "table1",
        "config": {"backend": backend, "temperature": None, "sigma_max": 1.8, "seeds": 1},
        "budget": {"num_samples": num_samples, "T": 3, "horizon": 50, "env_steps_per_cell": 1},
        "methods": methods,
    }
    if protocol is not None:
        record["config"]["protocol"] = protocol
    if tasks is not None:
        record["tasks"] = {t: {"backend": "positional", "temperature": v} for t, v in tasks.items()}
    return record


def test_an_out_folder_of_another_sweep_is_refused_in_one_sentence(tmp_path):
    path = tmp_path / "config.json"
    defaults = {m: methods_lib.get_spec(m).defaults() for m in ("cem", "lp")}
    path.write_text(json.dumps(_record(defaults)))  # as the single-module table1 wrote it
    sweep.check_same_sweep(path, _record(defaults))
    sweep.check_same_sweep(path, _record({"lp": defaults["lp"], "vp": {"beta0": 0.5, "beta1": 0.6}}))
    for record, what in [
        (_record({"lp": {"sigma_max": 2.0}}), "lp: {'sigma_max': 1.8} -> {'sigma_max': 2.0}"),
        (_record(defaults, num_samples=32), "budget: "),
        (_record(defaults, backend="generalized"), "backend: None -> generalized"),
        (_record(defaults, protocol="paper"), "protocol: ours -> paper"),
    ]:
        message = "holds a table1 sweep with another protocol, budget, temperature or method parameters"
        with pytest.raises(InputError, match=message) as err:
            sweep.check_same_sweep(path, record)
        assert what in str(err.value) and len(str(err.value).splitlines()) == 1
    # a task's temperature: refused when a task both sweeps run has another; other tasks may differ
    path.write_text(json.dumps(_record(defaults, protocol="ours", tasks={"hopper": 0.1, "reacher": 1.0})))
    sweep.check_same_sweep(path, _record(defaults, tasks={"hopper": 0.1, "pusher": 0.3}))
    with pytest.raises(InputError, match=r"\(reacher temperature: 1.0 -> 0.3\); use another --out.$"):
        sweep.check_same_sweep(path, _record(defaults, tasks={"hopper": 0.1, "reacher": 0.3}))
    path.write_text("{not json")
    sweep.check_same_sweep(path, _record({"lp": {"sigma_max": 2.0}}))  # unreadable: nothing to protect


PAPER_BLOCK = (
    (
        "## The paper's Table I (for reference; not measured here)\n\n"
        "From the paper *Adaptive Linear Path Model-Based Diffusion*, Table I: 5 seeds, the same T, H and N for every "
        "method (the paper gives no values; N = 2048, T = 100, H = 50, our paper scale, are the MBD reference code's "
        "defaults); bold as in the paper.\n"
    )
    + """
| Task | CEM | MPPI | VP-MBD | LP-MBD |
|---|---|---|---|---|
| Ant | **3.80 ± 0.43** | 2.06 ± 0.44 | 3.67 ± 0.29 | 3.76 ± 0.15 |
| Hopper | 2.24 ± 0.05 | 2.31 ± 0.05 | 2.74 ± 0.03 | **2.74 ± 0.01** |
| HalfCheetah | 1.65 ± 2.33 | 2.10 ± 0.11 | 2.53 ± 0.31 | **2.73 ± 0.12** |
| Walker2D | 2.07 ± 0.02 | 2.08 ± 0.04 | 2.31 ± 0.02 | **2.36 ± 0.02** |
| Reacher | -0.28 ± 0.04 | -0.81 ± 0.06 | **-0.17 ± 0.04** | **-0.17 ± 0.04** |
| Pusher | -0.95 ± 0.11 | -3.47 ± 0.26 | **-0.53 ± 0.11** | -0.74 ± 0.10 |
"""
)
"""The paper's Table I as printed (copied from the paper, not from the code), bold as in the paper."""


def test_the_paper_block_is_rendered_verbatim_after_our_measured_table():
    assert "\n".join(paper.paper_markdown()) + "\n" == PAPER_BLOCK
    # table1.md: our table from our cells (its own bold), then the paper's block verbatim at the end
    config = table1.Table1Config(tasks=("hopper", "pusher"), methods=("cem", "lp"), seeds=1)
    scores = {("hopper", "cem"): 1.234, ("hopper", "lp"): 0.5, ("pusher", "cem"): -2.0, ("pusher", "lp"): -1.004}
    cells = {(t, m, 0): _cell(config, t, m, 0, v) for (t, m), v in scores.items()}
    md = table1.format_markdown(config, table1.assemble(config, cells), _meta())
    assert md.endswith("\n" + PAPER_BLOCK)
    assert md.count(PAPER_BLOCK) == 1
    ours = md[: md.index("## The paper's Table I")]
    assert "| Hopper | **1.23 ± 0.00** | 0.50 ± 0.00 | -0.50 ± 0.00 |" in ours  # CEM best here, not the paper's LP
    assert "| Pusher | -2.00 ± 0.00 | **-1.00 ± 0.00** | -0.50 ± 0.00 |" in ours
    assert "2.74" not in ours and "3.80" not in ours  # no paper number leaks into our table

    record = paper.paper_record()
    assert record["source"] == (
        "Adaptive Linear Path Model-Based Diffusion, Table I (5 seeds; the same T, H and N for every method, "
        "values not given)"
    )
    assert record["rows"]["pusher"]["vp"] == {"mean": -0.53, "std": 0.11, "bold": True}
    assert record["rows"]["halfcheetah"]["cem"] == {"mean": 1.65, "std": 2.33, "bold": False}
    bold = {(t, m) for t, row in record["rows"].items() for m, v in row.items() if v["bold"]}
    assert bold == {("ant", "cem"), ("hopper", "lp"), ("halfcheetah", "lp"), ("walker2d", "lp")} | {
        ("reacher", "vp"),
        ("reacher", "lp"),
        ("pusher", "vp"),
    }


def test_the_best_samples_score_is_its_own_table_from_the_same_cells():
    # _cell records a best sample 0.1 above the mean sequence's score: its table has its own bold
    config = table1.Table1Config(tasks=("hopper", "pusher"), methods=("cem", "lp"), seeds=1)
    scores = {("hopper", "cem"): 1.234, ("hopper", "lp"): 0.5, ("pusher", "cem"): -2.0, ("pusher", "lp"): -1.004}
    cells = {(t, m, 0): _cell(config, t, m, 0, v) for (t, m), v in scores.items()}
    cells[("hopper", "lp", 0)]["best_sample_reward"] = 4.66  # a collapsed mean, a good best sample (as ant's VP)
    md = table1.format_markdown(config, table1.assemble(config, cells), _meta())
    best = md[md.index("The best sample's score") : md.index("Wall time per cell")]
    assert "| Task | CEM | LP-MBD |\n|---|---|---|\n" in best
    assert "| Hopper | 1.33 ± 0.00 | **4.66 ± 0.00** |" in best
    assert "| Pusher | -1.90 ± 0.00 | **-0.90 ± 0.00** |" in best
    assert "| Hopper | **1.23 ± 0.00** | 0.50 ± 0.00 | -0.50 ± 0.00 |" in md  # the mean sequence's table keeps CEM
    assert "should keep the best sample" in best


def test_host_device_flags_replace_an_earlier_count_and_keep_other_flags():
    flags = devices.host_device_flags(2, "--xla_a=1 --xla_force_host_platform_device_count=8 --xla_b=2")
    assert flags == "--xla_a=1 --xla_b=2 --xla_force_host_platform_device_count=2"
    assert table1.host_device_flags is devices.host_device_flags  # the old name still works
    with pytest.raises(InputError, match="devices must be an integer >= 1, got 0."):
        devices.host_device_flags(0)


def test_importing_table1_and_building_its_cli_does_not_import_brax():
    code = (
        "import argparse, sys\n"
        "from alpmbd.experiments import table1\n"
        "table1.add_subcommand(argparse.ArgumentParser().add_subparsers())\n"
        "table1.Table1Config(tasks=('pusher',), methods=('lp',))\n"
        "print(sorted(m for m in ('brax', 'mujoco', 'matplotlib', 'tqdm') if m in sys.modules))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "[]"


def test_result_format_is_an_int_stored_by_the_runner():
    import inspect

    from alpmbd.experiments.table1 import runner

    assert type(table1.RESULT_FORMAT) is int and table1.RESULT_FORMAT >= 1
    assert '"result_format": RESULT_FORMAT' in inspect.getsource(runner.Runner.run_cell)


def test_resume_reruns_cells_of_another_result_format_and_reuses_current_ones(tmp_path):
    config = table1.Table1Config(tasks=("reacher",), methods=("vp", "lp"), seeds=2, num_samples=16, T=3)
    tasks = {"reacher": _fake_task("reacher")}
    formats = {("vp", 0): table1.RESULT_FORMAT, ("vp", 1): table1.RESULT_FORMAT + 1, ("lp", 0): None}
    for (method, seed), fmt in formats.items():  # ("lp", 1) is never written
        record = _cell(config, "reacher", method, seed, -0.1)
        if fmt is not None:
            record["result_format"] = fmt
        table1.write_cell(tmp_path, record)
    done, todo, unreadable, stale = table1.scan_cells(config, tasks, tmp_path)
    assert list(done) == [("reacher", "vp", 0)]
    assert todo == [("reacher", "vp", 1), ("reacher", "lp", 0), ("reacher", "lp", 1)]
    assert unreadable == []
    assert stale == [str(table1.cell_path(tmp_path, "reacher", m, s)) for m, s in (("vp", 1), ("lp", 0))]


def test_the_sweep_identity_ignores_the_provenance_of_config_json(tmp_path):
    from alpmbd.experiments import common

    defaults = {m: methods_lib.get_spec(m).defaults() for m in ("cem", "lp")}
    old = _record(defaults) | {"provenance": {"alpmbd_version": "0.0.0", "code_revision": {"commit": "abc"}}}
    (tmp_path / "config.json").write_text(json.dumps(old))
    sweep.check_same_sweep(tmp_path / "config.json", _record(defaults))  # another code revision: same sweep
    common.write_config(tmp_path, _record(defaults))
    assert json.loads((tmp_path / "config.json").read_text())["provenance"]["code_revision"] != old["provenance"]
    sweep.check_same_sweep(tmp_path / "config.json", _record(defaults))


def test_a_sweep_split_into_seed_jobs_scans_and_assembles_only_its_seeds(tmp_path):
    """``--seeds A:B`` runs seeds A..B-1 into a shared ``--out``; a run over all seeds assembles every job's cells."""
    assert (
        table1.parse_seeds("5") == (0, 5)
        and table1.parse_seeds("3:4") == (3, 1)
        and table1.parse_seeds("0:2") == (0, 2)
    )
    for bad, message in [
        ("0", "--seeds must be an integer >= 1, got 0."),
        ("4:3", "0 <= A < B, got '4:3'."),
        ("a:b", "A:B"),
    ]:
        with pytest.raises(InputError, match=message) as err:
            table1.parse_seeds(bad)
        assert len(str(err.value).splitlines()) == 1
    with pytest.raises(InputError, match="first seed must be an integer >= 0, got -1."):
        table1.Table1Config(first_seed=-1)
    job = table1.Table1Config(tasks=("hopper",), methods=("lp",), seeds=2, first_seed=3, num_samples=16, T=3)
    assert list(job.seed_range) == [3, 4]
    tasks = {"hopper": _fake_task("hopper")}
    for s in (0, 1, 2, 3):  # cells another job (0..2) and this one (3) wrote into the shared folder
        table1.write_cell(tmp_path, _cell(job, "hopper", "lp", s, 0.1 * s) | {"result_format": table1.RESULT_FORMAT})
    done, todo, _, _ = table1.scan_cells(job, tasks, tmp_path)
    assert sorted(done) == [("hopper", "lp", 3)] and todo == [("hopper", "lp", 4)]
    cells = {
        k: table1.read_cell(table1.cell_path(tmp_path, *k), table1.cell_key(job, tasks["hopper"], "lp", k[2]))
        for k in [("hopper", "lp", s) for s in range(4)]
    }
    row = table1.assemble(job, cells)["hopper"]["methods"]["lp"]
    assert row["per_seed"] == [pytest.approx(0.3)] and row["seeds_done"] == 1
    everything = dataclasses.replace(job, seeds=4, first_seed=0)
    done, todo, _, _ = table1.scan_cells(everything, tasks, tmp_path)
    assert len(done) == 4 and todo == []
    assert table1.assemble(everything, done)["hopper"]["methods"]["lp"]["per_seed"] == pytest.approx([0, 0.1, 0.2, 0.3])


def test_methods_are_compared_seed_by_seed_with_a_student_t_interval():
    config = table1.Table1Config(tasks=("hopper",), methods=("lp", "cem", "mppi"), seeds=4)
    scores = {
        "cem": [1.0, 1.2, 1.1, 0.9],
        "lp": [2.0, 2.1, 2.3, 0.0],
        "mppi": [1.5, 0.8, 1.6, 1.4],
    }
    cells = {
        ("hopper", m, s): _cell(config, "hopper", m, s, v) for m, vals in scores.items() for s, v in enumerate(vals)
    }
    cells[("hopper", "lp", 3)]["score"] = None  # a non-finite final: seed 3 leaves the pairs with LP
    rows = table1.assemble(config, cells)
    paired = {(p["a"], p["b"]): p for p in rows["hopper"]["paired"]}
    assert list(paired) == [("cem", "mppi"), ("cem", "lp"), ("mppi", "lp")]  # registry order, a before b
    lp = paired[("cem", "lp")]
    diffs = [-1.0, -0.9, -1.2]
    half = common.student_t_quantile(0.95, 2) * statistics.stdev(diffs) / math.sqrt(3)
    assert (lp["n"], lp["wins"]) == (3, 0)
    assert (lp["mean"], lp["low"], lp["high"]) == pytest.approx((-31 / 30, -31 / 30 - half, -31 / 30 + half))
    mppi = paired[("cem", "mppi")]
    assert (mppi["n"], mppi["wins"]) == (4, 1)  # CEM ahead at seed 1 only
    assert mppi["low"] < 0 < mppi["high"]

    md = table1.format_markdown(config, rows, _meta())
    assert "| Task | CEM − MPPI | CEM − LP-MBD | MPPI − LP-MBD |" in md
    line = next(x for x in md.splitlines() if x.startswith("| Hopper | ") and "[" in x)
    cells_md = line.split(" | ")[1:]
    assert not cells_md[0].startswith("**") and cells_md[0].endswith(" 1/4")  # interval covers 0: not bold
    assert cells_md[1] == f"**{lp['mean']:+.3f} [{lp['low']:+.3f}, {lp['high']:+.3f}]** 0/3"

    one = table1.Table1Config(tasks=("hopper",), methods=("lp", "cem"), seeds=1)
    md = table1.format_markdown(one, table1.assemble(one, cells), _meta())
    assert "| Hopper | -1.000 (0/1) |" in md  # one seed: a difference, no interval


def test_the_table_counts_the_cells_each_code_revision_and_machine_solved():
    config = table1.Table1Config(tasks=("hopper",), methods=("cem", "lp"), seeds=3)
    sha_a, sha_b = "a" * 40, "b" * 40
    revisions = {
        ("cem", 0): {"commit": sha_a, "dirty": False},
        ("cem", 1): {"commit": sha_a, "dirty": False},
        ("cem", 2): {"commit": sha_a, "dirty": True},
        ("lp", 0): {"commit": sha_b, "dirty": False},
        ("lp", 1): {"commit": None, "dirty": None},  # run from an installed wheel
        ("lp", 2): None,  # written before records held their revision
    }
    cells = {}
    for (m, s), revision in revisions.items():
        cells[("hopper", m, s)] = _cell(config, "hopper", m, s, 0.1 * s)
        if revision is not None:
            cells[("hopper", m, s)]["code_revision"] = revision
    counts = report.code_revisions(cells)
    assert counts == {sha_a: 2, sha_a + "+dirty": 1, sha_b: 1, "no git checkout": 1, "not recorded": 1}
    assert list(counts)[0] == sha_a  # most cells first, then by label
    for (m, s), cpu in {("cem", 0): "Xeon", ("cem", 1): "EPYC", ("lp", 0): "EPYC"}.items():
        cells[("hopper", m, s)]["machine"] = {"os": "Linux", "cpu": cpu, "logical_cores": 2}
    machines = report.cell_machines(cells)
    assert machines == {"not recorded": 3, "EPYC, 2 logical cores": 2, "Xeon, 2 logical cores": 1}
    meta = _meta() | {"cells_wall_s": 21.0, "machine": {}, "cells_code_revisions": counts, "cells_machines": machines}
    md = table1.format_markdown(config, table1.assemble(config, cells), meta)
    assert (
        "Machines that solved them: not recorded (3 cells), EPYC, 2 logical cores (2 cells), Xeon, 2 logical cores "
        "(1 cell). Code revisions that solved them: aaaaaaa (2 cells), aaaaaaa+dirty (1 cell), bbbbbbb (1 cell), "
        "no git checkout (1 cell), not recorded (1 cell)." in md
    )
    plain = table1.format_markdown(config, table1.assemble(config, cells), _meta())
    assert "Code revisions" not in plain and "Machines that" not in plain


def test_cell_seconds_count_a_compile_shared_by_seeds_once():
    """A process compiles a task and method once; each of its cells records that ``compile_s``, one paid it."""
    cells = {
        ("hopper", "lp", 0): {"solve_s": 2.0, "compile_s": 5.0, "compiled_in_this_cell": True},
        ("hopper", "lp", 1): {"solve_s": 3.0, "compile_s": 5.0, "compiled_in_this_cell": False},
        ("hopper", "cem", 0): {"solve_s": 1.0, "compile_s": 0.5},  # a record without the flag counts its compile
    }
    assert report.cells_seconds(cells) == pytest.approx(11.5)
    assert report.cells_seconds({}) == 0.0


def test_the_protocol_picks_the_columns_and_the_temperatures_and_is_in_every_cell_key():
    ours, ref = table1.Table1Config(), table1.Table1Config(protocol="paper")
    assert ours.methods == ("cem", "mppi", "vp", "lp")
    assert ref.methods == table1.PROTOCOL_METHODS["paper"] == ("cem-ref", "mppi-ref", "vp-ref", "lp")
    expected = {"ant": 0.1, "hopper": 0.1, "halfcheetah": 0.4, "walker2d": 0.1, "reacher": 0.1, "pusher": 0.1}
    assert {t: ref.temperature_of(_fake_task(t)) for t in PAPER_ORDER} == expected  # mbd/planners temp_recommend
    specs = brax_tasks.TASK_SPECS
    assert {t: ours.temperature_of(_fake_task(t)) for t in PAPER_ORDER} == {t: specs[t].temperature for t in specs}
    # precedence: --temperature X over TASK=X over the protocol's
    per_task = table1.Table1Config(protocol="paper", temperatures={"reacher": 1.0})
    assert per_task.temperatures == (("reacher", 1.0),)
    assert per_task.temperature_of(_fake_task("reacher")) == 1.0 and per_task.temperature_of(_fake_task("ant")) == 0.1
    both = table1.Table1Config(temperature=0.3, temperatures=(("reacher", 1.0),))
    assert both.temperature_of(_fake_task("reacher")) == 0.3
    key_ours = table1.cell_key(ours, _fake_task("hopper"), "lp", 0)
    key_ref = table1.cell_key(ref, _fake_task("hopper"), "lp", 0)
    assert key_ours["protocol"] == "ours" and key_ref["protocol"] == "paper"
    key_ref["protocol"] = "ours"
    assert key_ours == key_ref  # the same cell in all else
    # the reference methods' parameters are their registered ones
    assert ref.method_params("cem-ref") == {"sigma": 1.0}
    assert ref.method_params("vp-ref") == {"beta0": 1e-4, "beta1": 0.01}
    vp_ref = table1.make_method("vp-ref", ref.method_params("vp-ref"), ref.budget, 0.1)
    assert (vp_ref.name, vp_ref.schedule.std) == ("vp-ref", "reference")
    for kwargs, message in [
        ({"protocol": "mbd"}, "protocol must be one of ours, paper; got 'mbd'."),
        ({"temperatures": {"reacher": 0.0}}, "temperature of reacher must be finite and > 0, got 0."),
        ({"tasks": ("hopper",), "temperatures": {"reacher": 1.0}}, "task of a per-task temperature must be one of"),
        ({"temperatures": 3}, "temperatures must be (task, value) pairs or a mapping of task to a number, got 3."),
    ]:
        with pytest.raises(InputError, match=message.replace("(", r"\(").replace(")", r"\)")):
            table1.Table1Config(**kwargs)


def test_the_temperature_flag_takes_one_value_or_task_pairs():
    assert table1.parse_temperature(None) == (None, ())
    assert table1.parse_temperature("0.3") == (0.3, ())
    assert table1.parse_temperature("reacher=1, pusher=0.3") == (None, (("reacher", 1.0), ("pusher", 0.3)))
    for bad in ["", "hot", "reacher=", "reacher=1=2", "reacher:1"]:
        with pytest.raises(InputError, match=r"^--temperature must be a number > 0 or TASK=X pairs separated by"):
            table1.parse_temperature(bad)


def _rows_of(means: dict) -> dict:
    """``assemble``-shaped rows with one mean per (task, method)."""
    return {t: {"methods": {m: {"score": {"mean": v, "std": 0.0}} for m, v in r.items()}} for t, r in means.items()}


def test_row_orderings_are_compared_with_the_papers_leader_and_diffusion_above_mppi():
    assert paper.paper_leaders("hopper") == ("vp", "lp") and paper.paper_leaders("ant") == ("cem",)
    methods = ("cem-ref", "mppi-ref", "vp-ref", "lp")
    rows = _rows_of(
        {
            "ant": {"cem-ref": 3.0, "mppi-ref": 1.0, "vp-ref": 2.0, "lp": 2.5},  # as the paper: CEM leads
            "hopper": {"cem-ref": 1.0, "mppi-ref": 0.5, "vp-ref": 1.2, "lp": 1.1},  # VP leads: a paper leader
            "reacher": {"cem-ref": -0.1, "mppi-ref": -0.3, "vp-ref": -0.2, "lp": -0.25},  # CEM leads: not the paper's
            "pusher": {"cem-ref": -0.9, "mppi-ref": -0.4, "vp-ref": -0.3, "lp": -0.5},  # LP below MPPI
        }
    )
    check = paper.ordering_check(rows, methods)
    assert check["columns"] == {"cem": "cem-ref", "mppi": "mppi-ref", "vp": "vp-ref", "lp": "lp"}
    assert {t: r["matches"] for t, r in check["rows"].items()} == {
        "ant": True,
        "hopper": True,
        "reacher": False,
        "pusher": False,
    }
    assert check["rows"]["reacher"]["leader"] == "cem-ref" and check["rows"]["reacher"]["diffusion_above_mppi"]
    assert not check["rows"]["pusher"]["diffusion_above_mppi"] and check["rows"]["pusher"]["leader_matches"]
    assert (check["matching_rows"], check["rows_compared"]) == (2, 4)
    labels = report.method_labels(methods)
    md = "\n".join(paper.ordering_markdown(check, labels, report.task_labels(rows)))
    assert "Rows ordered as in the paper: 2 of 4." in md
    assert "| Reacher | CEM (MBD reference) (VP-MBD or LP-MBD) | yes | no |" in md
    assert "| Pusher | VP-MBD (MBD reference std) (VP-MBD) | no | no |" in md
    # no check without the paper's four columns once each (two CEMs; a column missing)
    assert paper.ordering_check(rows, ("cem", "cem-ref", "mppi-ref", "vp-ref", "lp")) is None
    assert paper.ordering_check(rows, ("cem-ref", "mppi-ref", "lp")) is None


def test_the_tasks_temperatures_are_the_ones_chosen_on_seeds_that_are_not_reported():
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("choose_temperatures", root / "studies/table1/choose_temperatures.py")
    chooser = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(chooser)
    choice = chooser.choose(root / "results" / "table1-temperatures" / "cells.jsonl")  # the rule, on the records
    assert choice["seeds"] == list(range(100, 105)) and not set(choice["seeds"]) & set(range(5))
    assert choice["grid"] == [0.1, 0.3, 1.0, 3.0] and set(choice["tasks"]) == set(PAPER_ORDER)
    for task, row in choice["tasks"].items():
        means = {float(lam): v["mean"] for lam, v in row["by_temperature"].items()}
        assert None not in means.values()  # every cell of the study is there and finite
        assert row["chosen"] == max(means, key=means.get)
        assert brax_tasks.TASK_SPECS[task].temperature == row["chosen"], task
    table = chooser.markdown(choice)
    assert f"| Ant | {choice['tasks']['ant']['by_temperature']['0.1']['mean']:.3f} (" in table


def test_one_book_of_records_holds_both_protocols_cells(tmp_path):
    from alpmbd import records as books
    from alpmbd.experiments.table1 import cells as cells_lib

    ours_config = table1.Table1Config(tasks=("hopper",), seeds=1, num_samples=16, T=3)
    paper_config = dataclasses.replace(ours_config, protocol="paper")
    ours = _cell(ours_config, "hopper", "lp", 0, 0.25) | {"result_format": table1.RESULT_FORMAT}
    paper_cell = _cell(paper_config, "hopper", "lp", 0, 0.5) | {"result_format": table1.RESULT_FORMAT}
    cells_lib.write_compact(tmp_path, ours)
    cells_lib.write_compact(tmp_path, paper_cell)
    assert list(books.read_book(tmp_path / "cells.jsonl")) == ["hopper/lp-seed0", "paper/hopper/lp-seed0"]
    assert cells_lib.read_compact(tmp_path, ours["key"])["score"] == 0.25
    assert cells_lib.read_compact(tmp_path, paper_cell["key"])["score"] == 0.5
    # a book written before keys held the protocol: its records are ours, found under their old names
    legacy = {k: v for k, v in ours.items() if k not in cells_lib.COMPACT_DROPPED}
    legacy["key"] = {k: v for k, v in ours["key"].items() if k != "protocol"}
    books.put_record(tmp_path / "old" / "cells.jsonl", "hopper/lp-seed0", legacy)
    assert cells_lib.read_compact(tmp_path / "old", ours["key"])["score"] == 0.25
    assert cells_lib.read_compact(tmp_path / "old", paper_cell["key"]) is None

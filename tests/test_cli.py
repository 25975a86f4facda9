"""The CLI: every experiment's subcommand, schedule output, the demo's wiring, and one-sentence errors with exit 2."""

import argparse
import dataclasses
import importlib
import inspect
import json
import pkgutil
import subprocess
import sys

import pytest

from alpmbd import cli, experiments, validation
from alpmbd.experiments import demo, schedule


def _subcommands(parser):
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return action.choices


EXPERIMENT_MODULES = [importlib.import_module(f"alpmbd.experiments.{name}") for name in experiments.EXPERIMENTS]


def test_each_experiment_registers_exactly_its_one_subcommand_and_the_parser_lists_them_in_order():
    names = []
    for module in EXPERIMENT_MODULES:
        sub = argparse.ArgumentParser().add_subparsers(dest="command")
        module.add_subcommand(sub)
        assert list(sub.choices) == [module.COMMAND], module.__name__
        assert callable(sub.choices[module.COMMAND].get_default("func")), module.__name__
        names.append(module.COMMAND)
    assert len(set(names)) == len(names) == len(set(experiments.EXPERIMENTS)) == len(experiments.EXPERIMENTS) > 0
    assert list(_subcommands(cli.build_parser())) == names


def test_every_experiment_module_has_the_shape_of_a_command():
    for module in EXPERIMENT_MODULES:
        name = module.__name__
        assert dataclasses.is_dataclass(module.Config) and module.Config.__dataclass_params__.frozen, name
        assert list(inspect.signature(module.run).parameters)[:3] == ["config", "out", "progress"], name
        assert callable(module.format_summary) and callable(module.add_subcommand), name
        assert isinstance(module.COMMAND, str) and module.COMMAND, name


def test_every_module_that_registers_a_subcommand_is_an_experiment():
    found = []
    for info in pkgutil.iter_modules(experiments.__path__):
        module = importlib.import_module(f"alpmbd.experiments.{info.name}")
        if hasattr(module, "add_subcommand"):
            found.append(info.name)
    assert sorted(found) == sorted(experiments.EXPERIMENTS)


def test_schedule_json_lists_levels_0_to_T_minus_1(capsys):
    assert cli.main(["schedule", "lp", "--T", "5", "--sigma-max", "1.8", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["kind"] == "lp" and payload["T"] == 5 and len(payload["std"]) == 5
    assert payload["std"][0] == 0.0 and payload["std"][-1] == pytest.approx(1.8)
    assert cli.main(["schedule", "vp", "--T", "2", "--json"]) == 0
    std = json.loads(capsys.readouterr().out)["std"]
    assert [round(s, 2) for s in std] == [0.01, 0.1]


def test_schedule_module_payload_and_summary():
    payload = schedule.run(schedule.Config("lp", 4, sigma_max=1.0))
    assert payload == {"kind": "lp", "T": 4, "std": pytest.approx([0.0, 0.2, 0.5, 1.0]), "sigma_max": 1.0}
    text = schedule.format_summary(payload).splitlines()
    assert text[0] == "LP schedule, T=4 (sigma_max=1): proposal std per level"
    assert len(text) == 5 and text[1].endswith("(clean level, never sampled)") and text[4] == "  level    3: 1"
    vp = schedule.run(schedule.Config("vp", 3))
    assert (vp["beta0"], vp["beta1"]) == (1e-4, 1e-2) and len(vp["std"]) == 3
    with pytest.raises(validation.InputError, match="kind must be one of vp, lp; got 'constant'."):
        schedule.Config("constant", 4)


def test_schedule_plot(tmp_path, capsys):
    assert cli.main(["schedule", "vp", "--T", "10", "--plot", str(tmp_path / "s.png")]) == 0
    assert "level    9" in capsys.readouterr().out
    assert (tmp_path / "s.png").stat().st_size > 1000


@pytest.mark.parametrize(
    "argv, message",
    [
        (["schedule", "lp", "--T", "1"], "T must be an integer >= 2, got 1."),
        (["schedule", "lp", "--T", "4", "--sigma-max", "0"], "sigma_max must be finite and > 0, got 0."),
        (["schedule", "vp", "--T", "4", "--beta1", "1.2"], "beta1 must lie in (0, 1), got 1.2."),
        (["schedule", "vp", "--T", "4", "--sigma-max", "1"], "--sigma-max applies to the lp schedule"),
        (["schedule", "lp", "--T", "4", "--beta0", "0.1"], "--beta0/--beta1 apply to the vp schedule, not lp."),
        (["numerics", "--seeds", "0", "--out", "unused"], "--seeds must be an integer >= 1, got 0."),
        (["train", "--w-T", "-1", "--out", "unused"], "w_T must be >= 0, got -1.0."),
        (["train", "--resume", "no/such/run"], "does not exist"),
        (["table2", "--policy", "no/such/policy", "--out", "unused"], "does not exist"),
        (["table2", "--seeds", "0", "--out", "unused"], "seeds must be an integer >= 1, got 0."),
        (["table2", "--temperature", "0", "--out", "unused"], "temperature must be finite and > 0, got 0."),
        (["table1", "--tasks", "hopper,humanoid", "--out", "unused"], "task must be one of ant, halfcheetah"),
        (["table1", "--samples", "0", "--out", "unused"], "samples (N) must be an integer >= 1, got 0."),
        (["generalize", "--track", "moon", "--out", "unused"], "track must be one of"),
        (["generalize", "--temperature", "-0.5", "--out", "unused"], "temperature must be finite and > 0, got -0.5."),
    ],
)
def test_bad_input_is_one_sentence_and_exit_2(argv, message, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err
    assert len(err.splitlines()) == 1


def test_table2_temperature_reaches_every_method(tmp_path, monkeypatch):
    from alpmbd.experiments import table2

    seen = []
    monkeypatch.setattr(table2, "run", lambda config, out, progress=True: seen.append(config) or {})
    monkeypatch.setattr(table2, "format_summary", lambda payload: "")
    assert cli.main(["table2", "--temperature", "0.1", "--quiet", "--out", str(tmp_path / "t")]) == 0
    assert cli.main(["table2", "--quiet", "--out", str(tmp_path / "u")]) == 0
    assert [c.temperature for c in seen] == [0.1, table2.Table2Config().temperature]


def test_generalize_temperature_reaches_the_drive(tmp_path, monkeypatch):
    from alpmbd.experiments import generalization, table2

    class Stop(Exception):
        pass

    seen = []

    def drive(config, track, progress):  # table2's adaptive drive, as generalize calls it
        seen.append(config)
        raise Stop

    monkeypatch.setattr(table2, "run_adaptive", drive)
    for argv in (["--temperature", "0.2"], []):
        with pytest.raises(Stop):
            cli.main(["generalize", *argv, "--quiet", "--out", str(tmp_path / f"g{len(seen)}")])
    assert [c.temperature for c in seen] == [0.2, generalization.GeneralizationConfig().temperature]
    assert generalization.GeneralizationConfig().temperature == table2.Table2Config().temperature


def test_console_script_exit_status_and_no_traceback():
    proc = subprocess.run(
        [sys.executable, "-m", "alpmbd.cli", "schedule", "lp", "--T", "0"], capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert "T must be an integer >= 2, got 0." in proc.stderr


def test_demo_runs_table2_then_generalization_into_subfolders(tmp_path, monkeypatch, capsys):
    calls = []

    def fake_table2(config, out, progress=True):
        calls.append(("table2", config, out, progress))
        return {"rows": "T2"}

    def fake_generalization(config, out, progress=True):
        calls.append(("generalize", config, out, progress))
        return {"analysis": "GEN"}

    monkeypatch.setattr(demo.table2, "run", fake_table2)
    monkeypatch.setattr(demo.table2, "format_summary", lambda p: f"table2 summary of {p['rows']}")
    monkeypatch.setattr(demo.generalization, "run", fake_generalization)
    monkeypatch.setattr(demo.generalization, "format_summary", lambda p: f"oval summary of {p['analysis']}")
    assert cli.main(["demo", "--quiet", "--out", str(tmp_path)]) == 0
    (n1, c1, o1, p1), (n2, c2, o2, p2) = calls
    assert (n1, o1, p1, c1.seeds) == ("table2", tmp_path / "table2", False, 2)
    assert c1 == demo.table2.Table2Config(seeds=2)
    assert (n2, o2, p2) == ("generalize", tmp_path / "generalize", False)
    assert c2 == demo.generalization.GeneralizationConfig()
    out = capsys.readouterr().out
    assert out.startswith("alpmbd demo: ALP-MBD (shipped policy) vs VP-MBD and LP-MBD on the S track, 2 seeds\n")
    assert "table2 summary of T2\nthe same policy on the unseen oval track:\noval summary of GEN\n" in out
    assert str(tmp_path / "generalize" / "generalization.png") in out

"""A new sampler method with a new parameter is one file plus one ``register_method`` line, and every command that
takes a method (``evaluate``, ``vehicle``, ``table1``) runs it with its parameter's flag, the value reaching the
sampler (recorded, and changing the result); a flag given for a method without that parameter is one sentence."""

from __future__ import annotations

import json
import sys
import textwrap

import pytest

from alpmbd import cli, methods
from alpmbd.experiments import method_args
from alpmbd.tasks.vehicle import tracks
from alpmbd.tasks.vehicle.track_files import save_track

PLUGIN = textwrap.dedent(
    '''
    """A method of one's own: a constant proposal std ``width`` (nothing else in alpmbd is edited)."""
    from alpmbd import methods, schedules
    from alpmbd.sampler import SamplerConfig


    def wide(width=0.5, **config):
        return methods.Method("wide", schedules.make_schedule("constant", sigma=width), SamplerConfig(**config))


    methods.register_method(
        methods.MethodSpec("wide", "Wide", wide, "tab:green", (methods.MethodParam("width", 0.5, "constant std > 0"),))
    )
    '''
)
MODULE = "alpmbd_plugin_wide_method"
"""The module name :func:`alpmbd.tasks.registry.import_plugin` gives the file."""
SIZES = ["--T", "3", "--samples", "8", "--horizon", "5", "--quiet"]


@pytest.fixture
def plugin(tmp_path):
    """The plugin file; afterwards the method is unregistered and the module forgotten (so it registers again)."""
    path = tmp_path / "wide_method.py"
    path.write_text(PLUGIN)
    yield str(path)
    methods.unregister_method("wide")
    sys.modules.pop(MODULE, None)


def _json(path):
    return json.loads(path.read_text())


def test_evaluate_runs_the_plugin_method_with_its_flag_on_a_task(plugin, tmp_path, capsys):
    base = ["evaluate", "--import", plugin, "--method", "wide", "--task", "point-gate", "--task-option"]
    base += ["max_steps=6", "--episodes", "2", "--temperature", "0.1", *SIZES]
    rewards = {}
    for width in ("0.2", "1.5"):
        out = tmp_path / f"w{width}"
        assert cli.main([*base, "--width", width, "--out", str(out)]) == 0
        summary = _json(out / "summary.json")
        assert summary["method"] == "Wide" and summary["scheduler"]["params"] == {"width": float(width)}
        assert summary["scheduler"]["sigma_max"] == pytest.approx(float(width))  # the schedule's std is the width
        config = _json(out / "config.json")
        assert config["params"] == [["width", float(width)]] and config["imports"] == [plugin]
        rewards[width] = [e["reward"] for e in _json(out / "episodes.json")["episodes"]]
    assert rewards["0.2"] != rewards["1.5"]  # the parameter reached the sampler

    out = tmp_path / "default"
    assert cli.main([*base, "--out", str(out)]) == 0
    assert _json(out / "summary.json")["scheduler"]["params"] == {"width": 0.5}  # the registered default

    capsys.readouterr()
    with pytest.raises(SystemExit):
        cli.main(["evaluate", "--import", plugin, "--help"])
    flat = " ".join(capsys.readouterr().out.split())
    assert "--width X constant std > 0 (method wide) [0.5]" in flat
    assert "{cem,cem-ref,mppi,mppi-ref,vp,vp-ref,lp,wide}" in flat


def test_a_plugin_parameter_for_another_method_is_one_sentence_and_nothing_is_written(plugin, tmp_path, capsys):
    for argv, message in [
        (["--method", "lp", "--width", "1"], "--width applies to --method wide, not lp."),
        (["--method", "wide", "--sigma-max", "1"], "--sigma-max applies to --method lp, not wide."),
        (["--method", "wide", "--width", "0"], "sigma must be finite and > 0, got 0."),
    ]:
        out = tmp_path / "out"
        assert cli.main(["evaluate", "--import", plugin, *argv, "--tracks", "s", "--quiet", "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1 and not out.exists()
    assert cli.main(["vehicle", "--import", plugin, "--method", "vp", "--width", "1", "--out", str(out)]) == 2
    assert "--width applies to --method wide, not vp." in capsys.readouterr().err and not out.exists()
    assert cli.main(["table1", "--import", plugin, "--methods", "lp,vp", "--width", "1", "--out", str(out)]) == 2
    assert "--width applies to --methods wide, not lp, vp." in capsys.readouterr().err and not out.exists()
    assert cli.main(["evaluate", "--import", str(tmp_path / "missing.py"), "--method", "lp"]) == 2
    assert "no such file" in capsys.readouterr().err


def test_vehicle_runs_the_plugin_method_with_its_flag(plugin, tmp_path):
    road = tracks.Track(name="road", start=(0.0, 0.0, 0.0), segments=((3.0, 0.0),), obstacles=())
    track = str(save_track(road, tmp_path / "road.json"))
    base = ["vehicle", "--import", plugin, "--method", "wide", "--track", track, "--seeds", "1", *SIZES]
    results = {}
    for width in ("0.2", "1.5"):
        out = tmp_path / f"v{width}"
        assert cli.main([*base, "--width", width, "--out", str(out)]) == 0
        payload = _json(out / "vehicle.json")
        assert payload["method"] == "wide" and payload["sigma_max"] == pytest.approx(float(width))
        assert payload["config"]["params"] == [["width", float(width)]]
        results[width] = payload["per_seed"][0]["episode_reward"]
    assert results["0.2"] != results["1.5"]


def test_table1_runs_the_plugin_method_with_its_flag(plugin, tmp_path):
    pytest.importorskip("mujoco")
    argv = ["table1", "--import", plugin, "--methods", "wide", "--tasks", "reacher", "--backend", "mujoco"]
    argv += ["--threads", "1", "--seeds", "1", "--samples", "8", "--T", "3", "--horizon", "5", "--no-render"]
    scores = {}
    for width in ("0.2", "1.5"):
        out = tmp_path / f"t{width}"
        assert cli.main([*argv, "--width", width, "--quiet", "--out", str(out)]) == 0
        (cell,) = (out / "cells").rglob("*.json")
        record = _json(cell)
        assert record["key"]["method"] == "wide" and record["key"]["params"] == {"width": float(width)}
        config = _json(out / "config.json")
        assert config["methods"] == {"wide": {"width": float(width)}} and config["config"]["imports"] == [plugin]
        scores[width] = record["score"]
    assert scores["0.2"] != scores["1.5"]


def test_flags_come_from_the_registry_and_a_clash_with_a_commands_option_is_refused(capsys):
    assert method_args.param_names() == ("sigma", "elite_fraction", "beta0", "beta1", "sigma_max")
    assert [s.name for s in method_args.param_owners()["sigma"]] == ["cem", "cem-ref", "mppi", "mppi-ref"]  # one flag
    clash = methods.MethodSpec("clash", "Clash", methods.mppi, "k", (methods.MethodParam("seeds", 1.0, "seeds"),))
    methods.register_method(clash)
    try:
        assert cli.main(["evaluate", "--method", "clash"]) == 2
        err = capsys.readouterr().err
        assert "parameter 'seeds' of method clash clashes with the option --seeds" in err and err.count("\n") == 1
    finally:
        methods.unregister_method("clash")

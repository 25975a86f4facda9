"""A command's options come from its Config dataclass (:mod:`alpmbd.experiments.config_args`): name, type, default,
help and choices declared once on the field; the commands on :mod:`alpmbd.experiments.command` build theirs so."""

from __future__ import annotations

import argparse
import dataclasses

import pytest

from alpmbd import cli, methods
from alpmbd.experiments import config_args, sweep, vehicle_tracking
from alpmbd.experiments.config_args import option


@dataclasses.dataclass(frozen=True)
class Demo:
    count: int = option(3, "how many, >= 1")
    scale: float | None = option(None, "a scale > 0")
    kind: str = option("b", "the kind", choices=lambda: ("a", "b"))
    num_samples: int = option(100, "N", flag="--samples")
    fast: bool = option(False, "go fast")
    hidden: int = 7  # not an option


def _parser(cls) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="demo")
    config_args.add_config_args(parser, cls)
    return parser


def test_options_take_the_fields_type_default_help_and_choices():
    parser = _parser(Demo)
    assert Demo(**config_args.config_kwargs(Demo, parser.parse_args([]))) == Demo()
    args = parser.parse_args(["--count", "5", "--scale", "0.5", "--kind", "a", "--samples", "8", "--fast"])
    assert vars(args) == {"count": 5, "scale": 0.5, "kind": "a", "samples": 8, "fast": True}
    assert Demo(**config_args.config_kwargs(Demo, args)) == Demo(5, 0.5, "a", 8, True)
    text = " ".join(parser.format_help().split())
    assert "--count COUNT how many, >= 1 [3]" in text and "--kind {a,b} the kind [b]" in text
    assert "--samples SAMPLES N [100]" in text and "--fast go fast" in text and "hidden" not in text
    with pytest.raises(SystemExit):
        parser.parse_args(["--kind", "c"])

    @dataclasses.dataclass(frozen=True)
    class On:
        loud: bool = option(True, "a switch that is already on")

    with pytest.raises(TypeError, match="its default must be False"):
        _parser(On)


@pytest.mark.parametrize("command, cls", [("vehicle", vehicle_tracking.VehicleRunConfig), ("sweep", sweep.SweepConfig)])
def test_a_commands_defaults_are_its_configs(command, cls):
    (action,) = [a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    args = action.choices[command].parse_args([])
    fields = config_args.option_fields(cls)
    assert fields and config_args.config_kwargs(cls, args) == {f.name: getattr(cls(), f.name) for f in fields}
    if command == "vehicle":
        assert tuple(action.choices[command]._option_string_actions["--method"].choices) == methods.method_names()


def test_every_option_field_of_every_commands_config_is_an_argument_of_its_subcommand():
    import importlib

    from alpmbd import experiments

    (action,) = [a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    declaring = []
    for name in experiments.EXPERIMENTS:
        module = importlib.import_module(f"alpmbd.experiments.{name}")
        by_dest = {a.dest: a for a in action.choices[module.COMMAND]._actions}
        for f in config_args.option_fields(module.Config):
            arg = by_dest[config_args.dest_of(f)]
            flag = config_args.flag_of(f)
            assert arg.option_strings == ([flag] if flag.startswith("-") else []), (name, f.name)
            required = f.default is dataclasses.MISSING
            assert arg.required == required, (name, f.name)
            if not required:
                assert arg.default == (None if f.metadata["shown"] is not None else f.default), (name, f.name)
            assert (arg.help or "").startswith(f.metadata["help"] or ""), (name, f.name)
            declaring.append(module.COMMAND)
    assert {"schedule", "numerics2d", "vehicle", "table2", "generalize", "sweep"} <= set(declaring)

"""Every subcommand's ``--help`` has a description, and lists the values of options that take one of a set."""

import argparse
import importlib

import pytest

from alpmbd import cli, experiments, methods
from alpmbd.adaptive.spaces import space_kinds
from alpmbd.experiments.table1 import config as table1_config
from alpmbd.tasks import brax_tasks, vehicle


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    """``{subcommand: its parser}`` of the real CLI."""
    parser = cli.build_parser()
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(action.choices)


SUBCOMMANDS = tuple(_subparsers())

CHOICES = {
    ("schedule", "kind"): ("vp", "lp"),
    ("vehicle", "--method"): methods.method_names(),
    ("train", "--observation"): vehicle.OBSERVATIONS,
    ("evaluate", "--observation"): vehicle.OBSERVATIONS,
    ("evaluate", "--method"): methods.method_names(),
    ("train", "--scheduler"): space_kinds(),
    ("table1", "--scale"): table1_config.SCALES,
    ("table1", "--backend"): brax_tasks.BACKENDS,
    ("table1", "--render"): table1_config.RENDER_FORMATS,
}
"""Options that must take one of a set (others keep the project's one-sentence error for a bad value)."""


def _help(command: str, capsys) -> str:
    with pytest.raises(SystemExit) as exit_:
        cli.main([command, "--help"])
    assert exit_.value.code == 0
    return capsys.readouterr().out


def test_every_experiment_is_a_subcommand_with_a_line_in_the_top_help(capsys):
    declared = [importlib.import_module(f"alpmbd.experiments.{name}").COMMAND for name in experiments.EXPERIMENTS]
    assert list(SUBCOMMANDS) == declared and len(declared) == len(experiments.EXPERIMENTS) > 0
    with pytest.raises(SystemExit) as exit_:
        cli.main(["--help"])
    assert exit_.value.code == 0
    text = capsys.readouterr().out
    (action,) = [a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    helps = {a.dest: a.help for a in action._choices_actions}
    flat = "".join(text.split())  # argparse wraps long lines, also at a hyphen
    for command in SUBCOMMANDS:
        assert helps[command] and command + "".join(helps[command].split()) in flat, command


@pytest.mark.parametrize("command", SUBCOMMANDS)
def test_help_has_a_description_and_lists_every_choice(command, capsys):
    parser = _subparsers()[command]
    assert parser.description and parser.description.strip().endswith(".")
    text = _help(command, capsys)
    flat = " ".join(text.split())  # argparse wraps long lines
    assert " ".join(parser.description.split()) in flat
    for action in parser._actions:
        if action.choices is not None:
            assert "{" + ",".join(action.choices) + "}" in flat, action.dest


@pytest.mark.parametrize("command, option", sorted(CHOICES))
def test_options_of_a_set_have_choices(command, option, capsys):
    parser = _subparsers()[command]
    (action,) = [a for a in parser._actions if option in a.option_strings or a.dest == option]
    assert tuple(action.choices) == tuple(CHOICES[command, option])
    assert "{" + ",".join(CHOICES[command, option]) + "}" in _help(command, capsys)


@pytest.mark.parametrize("command, option", sorted(c for c in CHOICES if c[1].startswith("--")))
def test_a_value_outside_the_choices_is_refused_by_argparse_with_exit_2(command, option, tmp_path, capsys):
    out = tmp_path / "unused"
    with pytest.raises(SystemExit) as exit_:
        cli.main([command, option, "pid", "--out", str(out)])
    assert exit_.value.code == 2
    assert f"argument {option}: invalid choice: 'pid'" in capsys.readouterr().err
    assert not out.exists()

"""The shared command runner (:mod:`alpmbd.experiments.command`): a subparser from a module's Config, and the
handler that builds the config, runs the module and prints its summary and files."""

from __future__ import annotations

import argparse
import sys
import textwrap

import pytest

from alpmbd import validation
from alpmbd.experiments import command

MODULE = textwrap.dedent(
    """
    import dataclasses
    from pathlib import Path

    from alpmbd import validation
    from alpmbd.experiments import command
    from alpmbd.experiments.config_args import option

    COMMAND = "toy"
    RUNS = []


    @dataclasses.dataclass(frozen=True)
    class Config:
        kind: str = option(dataclasses.MISSING, None, flag="kind", choices=("a", "b"))
        count: int = option(dataclasses.MISSING, "how many, >= 1")
        policy: str = option("/a/long/path", "a folder", metavar="DIR", shown="the shipped one")
        scale: float = option(0.5, "a scale")
        hidden: int = 7

        def __post_init__(self):
            validation.check_int_at_least("count", self.count, 1)


    def run(config, out, progress=True):
        RUNS.append((config, out, progress))
        Path(out).mkdir(parents=True, exist_ok=True)
        (Path(out) / "toy.json").write_text("{}")
        return {"count": config.count}


    def format_summary(payload):
        return f"toy summary {payload['count']}"


    def add_subcommand(subparsers):
        command.add_command(
            subparsers,
            __name__,
            help="a toy",
            description="A toy command.",
            outputs=(
                ("results", ("toy.json", "toy.md")),
                ("figure", ("toy.png",)),
                ("", ()),
                ("animation", ("a.gif",)),
            ),
            arguments=lambda p: p.add_argument("--extra", action="store_true", help="an argument of its own"),
            header=lambda config: f"toy with {config.count}",
        )
    """
)


@pytest.fixture
def toy(tmp_path, monkeypatch):
    (tmp_path / "toy_command.py").write_text(MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    import toy_command

    yield toy_command
    sys.modules.pop("toy_command", None)


def _parser(module) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="alpmbd")
    module.add_subcommand(parser.add_subparsers(dest="command", required=True))
    return parser


def test_the_subparser_has_the_configs_options_then_its_own_then_out_and_quiet(toy):
    parser = _parser(toy)
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    sub = action.choices["toy"]
    assert sub.description == "A toy command."
    dests = [a.dest for a in sub._actions if a.dest != "help"]
    assert dests == ["kind", "count", "policy", "scale", "extra", "quiet", "out"]
    text = " ".join(sub.format_help().split())
    assert "{a,b}" in text and "--count COUNT how many, >= 1" in text and "how many, >= 1 [" not in text
    assert "--policy DIR a folder [the shipped one]" in text and "/a/long/path" not in text
    assert "--scale SCALE a scale [0.5]" in text and "hidden" not in text
    with pytest.raises(SystemExit):
        parser.parse_args(["toy", "a"])  # --count is required
    with pytest.raises(SystemExit):
        parser.parse_args(["toy", "c", "--count", "1"])  # not a choice
    args = parser.parse_args(["toy", "b", "--count", "2"])
    assert args.policy is None and args.scale == 0.5 and not args.extra and not args.quiet and args.out is None
    config = command.config_from_args("toy_command", args)
    assert config == toy.Config("b", 2) and config.policy == "/a/long/path"
    args = parser.parse_args(["toy", "b", "--count", "2", "--policy", "p", "--scale", "2"])
    assert command.config_from_args("toy_command", args) == toy.Config("b", 2, policy="p", scale=2.0)


def test_the_handler_runs_the_module_and_prints_its_summary_and_files(toy, tmp_path, capsys):
    args = _parser(toy).parse_args(["toy", "a", "--count", "3", "--quiet", "--out", str(tmp_path / "o")])
    assert args.func(args) == 0
    ((config, out, progress),) = toy.RUNS
    assert config == toy.Config("a", 3) and out == tmp_path / "o" and progress is False
    o = tmp_path / "o"
    assert capsys.readouterr().out == (
        f"toy with 3\ntoy summary 3\nresults: {o / 'toy.json'}, {o / 'toy.md'}\nfigure:  {o / 'toy.png'}\n\n"
        f"animation: {o / 'a.gif'}\n"
    )


def test_bad_input_is_refused_before_the_run(toy, tmp_path):
    args = _parser(toy).parse_args(["toy", "a", "--count", "0", "--out", str(tmp_path / "o")])
    with pytest.raises(validation.InputError, match="count must be an integer >= 1, got 0."):
        args.func(args)
    (tmp_path / "file").write_text("")
    args = _parser(toy).parse_args(["toy", "a", "--count", "1", "--out", str(tmp_path / "file")])
    with pytest.raises(validation.InputError, match="--out must be a folder"):
        args.func(args)
    assert toy.RUNS == [] and not (tmp_path / "o").exists()

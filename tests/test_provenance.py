"""``config.json`` records where a result came from: the package version, git revision and library versions."""

import argparse
import json

from alpmbd import __version__, provenance
from alpmbd.experiments import common, numerics_1d

FIELDS = {"alpmbd_version", "code_revision", "library_versions"}


def _check_provenance(config: dict) -> None:
    record = config["provenance"]
    assert set(record) == FIELDS
    assert record["alpmbd_version"] == __version__
    assert set(record["code_revision"]) == {"commit", "dirty"}
    assert record["code_revision"] == provenance.code_revision()
    assert record["library_versions"]["python"] and "numpy" in record["library_versions"]


def test_write_config_adds_provenance_to_the_payload(tmp_path):
    path = common.write_config(tmp_path / "run", {"seeds": 3, "provenance": "replaced"})
    assert path == tmp_path / "run" / "config.json"
    config = json.loads(path.read_text())
    assert config["seeds"] == 3 and set(config) == {"seeds", "provenance"}
    _check_provenance(config)


def test_a_commands_config_json_has_provenance(tmp_path, monkeypatch):
    monkeypatch.setattr(numerics_1d, "QUICK", numerics_1d.Numerics1DConfig(seeds=20, num_samples=16, seed=2))
    parser = argparse.ArgumentParser()
    numerics_1d.add_subcommand(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["numerics", "--quick", "--seeds", "1", "--out", str(tmp_path)])
    assert args.func(args) == 0
    config = json.loads((tmp_path / "config.json").read_text())
    assert (config["seeds"], config["num_samples"]) == (1, 16)
    _check_provenance(config)

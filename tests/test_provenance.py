"""``config.json`` records where a result came from: the package version, git revision and library versions."""

import argparse
import json
import platform
import re
import subprocess
from pathlib import Path

import pytest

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


ABSOLUTE = re.compile(r"""(?:^|[\s"'`(=\[,])(/(?:work|home|root|tmp|Users|mnt|private|var/folders)/[^\s"'`)\],]+)""")
"""An absolute path on a machine (Unix-style folders where checkouts, homes and scratch live)."""


def test_no_tracked_file_names_an_absolute_path_of_a_machine():
    root = Path(__file__).resolve().parent.parent
    listed = subprocess.run(["git", "-C", str(root), "ls-files"], capture_output=True, text=True)
    if listed.returncode != 0:
        pytest.skip("not a git checkout: no tracked files to scan")
    files = [root / f for f in listed.stdout.splitlines() if f != "tests/test_provenance.py"]
    assert len(files) > 100
    found = []
    for path in files:
        if not path.is_file() or path.suffix in {".png", ".gif", ".npz", ".pdf", ".mp4"}:
            continue
        text = path.read_text(errors="replace")
        found += [f"{path.relative_to(root)}: {m.group(1)}" for m in ABSOLUTE.finditer(text)]
    assert not found, f"{len(found)} absolute paths, e.g. {found[:3]}"
    assert ABSOLUTE.search('{"policy": "/work/wt3/alpmbd/policies/alp-tracks"}')  # the pattern finds what it is for


def test_portable_path_is_relative_to_the_checkout_or_the_working_directory(tmp_path, monkeypatch):
    from alpmbd.policies import SHIPPED_POLICY

    assert provenance.portable_path(SHIPPED_POLICY) == "alpmbd/policies/alp-tracks"
    monkeypatch.chdir(tmp_path)
    (tmp_path / "runs").mkdir()
    assert provenance.portable_path(tmp_path / "runs") == "runs"
    assert provenance.portable_path("already/relative") == "already/relative"
    elsewhere = tmp_path.parent
    assert provenance.portable_path(elsewhere) == elsewhere.as_posix()  # outside both: as given
    payload = {"policy": str(SHIPPED_POLICY), "tracks": ["val", str(tmp_path / "runs")], "missing": "/no/such/x"}
    assert provenance.portable_paths(payload) == {
        "policy": "alpmbd/policies/alp-tracks",
        "tracks": ["val", "runs"],
        "missing": "/no/such/x",
    }


def test_vector_isa_names_the_widest_vector_instruction_set_of_the_cpuinfo_flags():
    arch = platform.machine()
    assert provenance.vector_isa(["model name\t: X", "flags\t\t: fpu sse2 avx avx2 fma avx512f avx512bw"]) == (
        f"{arch}-avx512"
    )
    assert provenance.vector_isa(["flags\t\t: fpu sse2 avx avx2 fma"]) == f"{arch}-avx2"
    assert provenance.vector_isa(["flags\t\t: fpu sse2 sse4_2"]) == f"{arch}-sse"
    assert provenance.vector_isa(["Features\t: fp asimd sve"]) == arch  # no x86 flags line: the architecture alone
    assert provenance.machine()["vector_isa"] == provenance.vector_isa()

"""Bad input and OS errors: one sentence on stderr, exit 2 (input) or 1 (OS), no traceback, nothing written."""

from __future__ import annotations

import errno
import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from alpmbd import cli, io
from alpmbd.adaptive.policy_io import load_policy
from alpmbd.policies import SHIPPED_POLICY
from alpmbd.validation import InputError


def _files(root: Path) -> list[str]:
    """Every path under ``root`` (files and folders), relative, sorted."""
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def _fails(argv: list[str], capsys, status: int = 2) -> str:
    """Run the CLI, check the status, that stderr is one line without a traceback; returns that line."""
    assert cli.main(argv) == status
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in err and err.startswith(f"alpmbd {argv[0]}: error: ")
    return err


# -- --out pointing at a file ---------------------------------------------------------------------
@pytest.mark.parametrize(
    "argv",
    [
        ["table1", "--tasks", "hopper", "--methods", "lp", "--seeds", "1", "--quiet"],
        ["table2", "--seeds", "1", "--quiet"],
        ["vehicle", "--seeds", "1", "--quiet"],
        ["generalize", "--quiet"],
        ["numerics", "--seeds", "1"],
    ],
    ids=lambda argv: argv[0],
)
@pytest.mark.parametrize("below", [False, True], ids=["the-file", "below-the-file"])
def test_out_at_an_existing_file_is_one_sentence_and_writes_nothing(argv, below, tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("XLA_FLAGS", raising=False)
    target = tmp_path / "results.txt"
    target.write_text("keep me\n")
    out = target / "run" if below else target
    err = _fails([*argv, "--out", str(out)], capsys)
    shown = f"{str(target)!r} (in {str(out)!r})" if below else repr(str(out))
    assert err.endswith(f"--out must be a folder (existing or new), but {shown} is an existing file.")
    assert target.read_text() == "keep me\n" and _files(tmp_path) == ["results.txt"]
    assert "XLA_FLAGS" not in os.environ  # table1 sets up devices only after the checks


# -- schedule ------------------------------------------------------------------------------------
def test_schedule_plot_with_an_unknown_format_is_refused_before_anything_is_printed(tmp_path, capsys):
    err = _fails(["schedule", "lp", "--T", "3", "--plot", str(tmp_path / "x.pdfx")], capsys)
    assert "--plot must end in one of" in err and ".pdf" in err and ".png" in err and "x.pdfx" in err
    assert _files(tmp_path) == []


def test_schedule_plot_into_a_file_as_folder_is_refused(tmp_path, capsys):
    (tmp_path / "f").write_text("")
    err = _fails(["schedule", "lp", "--T", "3", "--plot", str(tmp_path / "f" / "x.png")], capsys)
    assert f"but {str(tmp_path / 'f')!r} is a file." in err
    assert _files(tmp_path) == ["f"]


@pytest.mark.parametrize("existing_folder", [False, True])
def test_schedule_plot_without_a_suffix_writes_png_and_prints_the_real_path(existing_folder, tmp_path, capsys):
    name = tmp_path / "figure"
    if existing_folder:
        name.mkdir()
    assert cli.main(["schedule", "lp", "--T", "3", "--plot", str(name)]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[-1] == f"plot: {name}.png"
    assert Path(f"{name}.png").stat().st_size > 1000
    assert _files(tmp_path) == (["figure", "figure.png"] if existing_folder else ["figure.png"])


def _strict_json(text: str):
    def refuse(constant):
        raise AssertionError(f"not valid JSON: {constant}")

    return json.loads(text, parse_constant=refuse)


@pytest.mark.parametrize(
    "argv, message",
    [
        (
            ["lp", "--T", "3", "--sigma-max", "1e17"],
            "sigma_max must be finite, > 0 and below 1.67772e+07 (2**24: the LP schedule overflows float32 from "
            "there on), got 1e+17.",
        ),
        (["lp", "--T", "3", "--sigma-max", "16777216"], "got 16777216."),
        (
            ["vp", "--T", "200", "--beta0", "0.5", "--beta1", "0.5"],
            "the VP schedule with beta0=0.5, beta1=0.5 and T=200 overflows float32 at its top level",
        ),
    ],
)
def test_schedule_values_that_overflow_float32_are_refused(argv, message, capsys):
    err = _fails(["schedule", *argv, "--json"], capsys)
    assert message in err


def test_schedule_json_just_inside_the_float32_range_is_valid_json(capsys):
    assert cli.main(["schedule", "lp", "--T", "3", "--sigma-max", "16777215", "--json"]) == 0
    payload = _strict_json(capsys.readouterr().out)
    assert payload["std"][-1] == pytest.approx(16777215.0)
    assert cli.main(["schedule", "vp", "--T", "128", "--beta0", "0.5", "--beta1", "0.5", "--json"]) == 0
    std = _strict_json(capsys.readouterr().out)["std"]
    assert all(np.isfinite(std)) and std[-1] < np.finfo(np.float32).max


# -- vehicle -------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "argv, message",
    [
        (["--T", "3000000000"], "T must be an integer in [2, 2147483647] (int32), got 3000000000."),
        (["--T", "2147483648"], "T must be an integer in [2, 2147483647] (int32), got 2147483648."),
        (["--method", "vp", "--T", "100000"], "the VP schedule with beta0=0.0001, beta1=0.01 and T=100000 overflows"),
        (["--sigma-max", "1e9"], "sigma_max must be finite, > 0 and below 1.67772e+07"),
    ],
)
def test_vehicle_bad_T_or_schedule_writes_nothing(argv, message, tmp_path, capsys):
    err = _fails(["vehicle", *argv, "--seeds", "1", "--quiet", "--out", str(tmp_path / "run")], capsys)
    assert message in err
    assert _files(tmp_path) == []


# -- corrupt policies: table2 and generalize -----------------------------------------------------
def _policy_copy(tmp_path: Path, name: str = "policy") -> Path:
    folder = tmp_path / name
    shutil.copytree(SHIPPED_POLICY, folder)
    return folder


def _edit_meta(folder: Path, **changes) -> None:
    meta = json.loads((folder / "policy.json").read_text())
    meta.update(changes)
    (folder / "policy.json").write_text(json.dumps(meta))


def _nonfinite_policy(tmp_path: Path) -> Path:
    folder = _policy_copy(tmp_path, "nan-policy")
    with np.load(folder / "policy.npz") as data:
        arrays = {k: data[k] for k in data.files}
    key = sorted(arrays)[0]
    arrays[key] = arrays[key].copy()
    arrays[key].flat[3] = np.nan
    with open(folder / "policy.npz", "wb") as f:
        np.savez(f, **arrays)
    return folder


def test_a_policy_with_nonfinite_parameters_is_refused_naming_the_file(tmp_path):
    folder = _nonfinite_policy(tmp_path)
    with pytest.raises(InputError) as err:
        load_policy(folder)
    message = str(err.value)
    assert message.startswith(f"{folder / 'policy.npz'} holds non-finite parameters (NaN or infinity) in [")
    assert message.endswith("; every parameter must be finite.") and len(message.splitlines()) == 1
    load_policy(SHIPPED_POLICY)  # the shipped one is finite


@pytest.mark.parametrize("command", ["generalize", "table2"])
@pytest.mark.parametrize("corruption", ["observation-kind", "observation-length", "nonfinite", "train-config"])
def test_a_corrupt_policy_is_one_sentence_and_nothing_is_written(command, corruption, tmp_path, capsys):
    if corruption == "nonfinite":
        folder, message = _nonfinite_policy(tmp_path), "holds non-finite parameters"
    elif corruption == "observation-kind":
        folder = _policy_copy(tmp_path)
        _edit_meta(folder, observation="lidar")
        message = "names the observation 'lidar'; it must be one of paper, preview."
    elif corruption == "observation-length":  # networks for the preview's 13 inputs, told to read the paper's 5
        folder = _policy_copy(tmp_path)
        assert json.loads((folder / "policy.json").read_text())["observation"] == "preview"
        _edit_meta(folder, observation="paper")
        message = "reads 13 observation components, but the 'paper' observation of track"
    else:  # a malformed training record, then a bad observation in it (a file without the top-level field)
        folder = _policy_copy(tmp_path)
        meta = json.loads((folder / "policy.json").read_text())
        meta.pop("observation")
        (folder / "policy.json").write_text(json.dumps(meta))
        _edit_meta(folder, train_config={"observation": 7})
        message = "names the observation '7'"
    out = tmp_path / "out"
    before = _files(tmp_path)
    err = _fails([command, "--policy", str(folder), "--seeds", "1", "--quiet", "--out", str(out)], capsys)
    assert message in err
    assert not out.exists() and _files(tmp_path) == before


def test_generalize_with_a_malformed_train_config_list_still_checks_first(tmp_path, capsys):
    folder = _policy_copy(tmp_path)
    _edit_meta(folder, train_config=["not", "a", "dict"], observation="nope")
    err = _fails(["generalize", "--policy", str(folder), "--quiet", "--out", str(tmp_path / "out")], capsys)
    assert "names the observation 'nope'" in err and not (tmp_path / "out").exists()


# -- OS errors -----------------------------------------------------------------------------------
def test_a_full_disk_is_one_sentence_exit_1_and_leaves_no_partial_file(tmp_path, capsys, monkeypatch):
    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(io.os, "fsync", full)
    target = tmp_path / "s.png"
    err = _fails(["schedule", "lp", "--T", "3", "--plot", str(target)], capsys, status=1)
    assert err == f"alpmbd schedule: error: {os.strerror(errno.ENOSPC)} (OSError)."
    assert _files(tmp_path) == []  # neither the figure nor the temporary file beside it


def test_a_permission_error_names_the_target_not_the_temporary_file(tmp_path, capsys, monkeypatch):
    real_replace = os.replace

    def refuse(src, dst):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), src, None, dst)

    monkeypatch.setattr(io.os, "replace", refuse)
    target = tmp_path / "s.png"
    err = _fails(["schedule", "lp", "--T", "3", "--plot", str(target)], capsys, status=1)
    monkeypatch.setattr(io.os, "replace", real_replace)
    assert err == f"alpmbd schedule: error: cannot write or read {target}: {os.strerror(errno.EACCES)}."
    assert _files(tmp_path) == []


def test_an_os_error_of_a_command_is_one_sentence_exit_1(tmp_path, capsys, monkeypatch):
    from alpmbd.experiments import schedule

    def boom(args):
        raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(tmp_path / ".table.md.tmp-42"))

    monkeypatch.setattr(schedule, "_cmd", boom)
    err = _fails(["schedule", "lp", "--T", "3"], capsys, status=1)
    assert err == f"alpmbd schedule: error: cannot write or read {tmp_path / 'table.md'}: {os.strerror(errno.EISDIR)}."

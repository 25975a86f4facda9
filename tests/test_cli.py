"""The CLI: schedule output, and one-sentence errors with exit status 2."""

import json
import subprocess
import sys

import pytest

from alpmbd import cli


def test_schedule_json_lists_levels_0_to_T_minus_1(capsys):
    assert cli.main(["schedule", "lp", "--T", "5", "--sigma-max", "1.8", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["kind"] == "lp" and payload["T"] == 5 and len(payload["std"]) == 5
    assert payload["std"][0] == 0.0 and payload["std"][-1] == pytest.approx(1.8)
    assert cli.main(["schedule", "vp", "--T", "2", "--json"]) == 0
    std = json.loads(capsys.readouterr().out)["std"]
    assert [round(s, 2) for s in std] == [0.01, 0.1]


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
        (["numerics", "--seeds", "0", "--out", "unused"], "--seeds must be an integer >= 1, got 0."),
        (["train", "--scheduler", "xyz", "--out", "unused"], "scheduler must be one of"),
        (["train", "--w-T", "-1", "--out", "unused"], "w_T must be >= 0, got -1.0."),
        (["train", "--resume", "no/such/run"], "does not exist"),
        (["table2", "--policy", "no/such/policy", "--out", "unused"], "does not exist"),
        (["table2", "--seeds", "0", "--out", "unused"], "seeds must be an integer >= 1, got 0."),
        (["table1", "--tasks", "hopper,humanoid", "--out", "unused"], "task must be one of ant, halfcheetah"),
        (["table1", "--scale", "huge", "--out", "unused"], "scale must be one of quick, paper"),
        (["table1", "--samples", "0", "--out", "unused"], "samples (N) must be an integer >= 1, got 0."),
        (["generalize", "--track", "moon", "--out", "unused"], "track must be one of"),
    ],
)
def test_bad_input_is_one_sentence_and_exit_2(argv, message, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err
    assert len(err.splitlines()) == 1


def test_console_script_exit_status_and_no_traceback():
    proc = subprocess.run(
        [sys.executable, "-m", "alpmbd.cli", "schedule", "lp", "--T", "0"], capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert "T must be an integer >= 2, got 0." in proc.stderr

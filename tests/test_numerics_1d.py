"""The paper's 1-D claims, small seed count: both methods solve (a) at T=20, only LP (b) at T=2 and (c) at T=5."""

import argparse
import json

import pytest

from alpmbd import validation
from alpmbd.experiments import numerics_1d


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    out = tmp_path_factory.mktemp("numerics")
    config = numerics_1d.Numerics1DConfig(seeds=6, num_samples=256, seed=7)
    recs = numerics_1d.run(config, out)
    assert (out / "numerics_1d.png").stat().st_size > 10_000
    assert json.loads((out / "numerics_1d.json").read_text()) == recs
    assert json.loads((out / "config.json").read_text())["seeds"] == 6
    return {(r["example"], r["method"]): r for r in recs}


def test_a_both_methods_reach_the_optimum_at_T20(records):
    for method in ("vp", "lp"):
        r = records[("mbd", method)]
        assert r["T"] == 20
        assert r["abs_error_max"] < 0.05


def test_b_at_T2_lp_reaches_the_far_optimum_and_vp_does_not(records):
    assert records[("gaussian", "lp")]["abs_error_max"] < 0.05
    assert records[("gaussian", "vp")]["abs_error_mean"] > 0.5
    assert records[("gaussian", "vp")]["max_std"] == pytest.approx(0.1, rel=0.02)
    assert records[("gaussian", "lp")]["max_std"] == pytest.approx(1.8)


def test_c_at_T5_lp_finds_the_better_mode_and_vp_does_not(records):
    assert records[("mixture", "lp")]["abs_error_max"] < 0.05
    assert records[("mixture", "vp")]["abs_error_mean"] > 0.5
    assert records[("mixture", "vp")]["regret_mean"] > 10 * records[("mixture", "lp")]["regret_mean"]


def test_claims_summary_agrees(records):
    assert all(numerics_1d.claims(list(records.values())).values())


def test_summary_lists_every_example_and_method_then_the_claims(records):
    lines = numerics_1d.format_summary(list(records.values())).splitlines()
    assert len(lines) == 1 + 6 + 3
    assert lines[1].split()[:3] == ["mbd", "VP-MBD", "20"] and lines[6].split()[:3] == ["mixture", "LP-MBD", "5"]
    assert all(line.startswith("  holds: ") for line in lines[7:])


def test_command_overrides_the_seed_count_of_the_quick_budget(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(numerics_1d, "QUICK", numerics_1d.Numerics1DConfig(seeds=20, num_samples=64, seed=2))
    parser = argparse.ArgumentParser()
    numerics_1d.add_subcommand(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["numerics", "--quick", "--seeds", "2", "--out", str(tmp_path)])
    assert args.func(args) == 0
    config = json.loads((tmp_path / "config.json").read_text())
    assert (config["seeds"], config["num_samples"], config["seed"]) == (2, 64, 2)
    recs = json.loads((tmp_path / "numerics_1d.json").read_text())
    assert len(recs) == 6 and all(len(r["final_x"]) == 2 for r in recs)
    printed = capsys.readouterr().out
    assert printed.count("-MBD") == 6 and f"results: {tmp_path / 'numerics_1d.json'}" in printed
    assert (tmp_path / "numerics_1d.png").stat().st_size > 10_000


def test_command_rejects_zero_seeds():
    with pytest.raises(validation.InputError, match="--seeds must be an integer >= 1, got 0."):
        numerics_1d.config_from_args(True, 0)

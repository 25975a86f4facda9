"""The paper's 1-D claims hold on a small seed count (DESIGN section 3 (a)-(c))."""

import json

import pytest

from alpmbd.experiments import numerics_1d


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    out = tmp_path_factory.mktemp("numerics")
    config = numerics_1d.Numerics1DConfig(seeds=6, num_samples=256, seed=7)
    recs = numerics_1d.main(config, out)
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

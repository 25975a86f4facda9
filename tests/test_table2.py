"""Table II, the generalization study and the shipped policy (small runs, one seed)."""

from __future__ import annotations

import json

import jax
import numpy as np
import pytest

from alpmbd.adaptive.controller import choose_schedule
from alpmbd.adaptive.policy_io import load_policy
from alpmbd.experiments import generalization, table2
from alpmbd.experiments import train_scheduler as ts
from alpmbd.policies import shipped_policy
from alpmbd.tasks import vehicle

PAPER_BLOCK = """## The paper's Table II (as printed; its own reward weights and track, PyTorch on an RTX 4090)

| Methods | Steps T | sigma_max | Reward | Runtime [ms] |
| --- | --- | --- | --- | --- |
| VP-MBD | 17 | - | -3498 ± 116 | 38.3 |
| LP-MBD | 17 | 1.8 | -3465 ± 147 | 36.9 |
| ALP-MBD | 16.9 ± 1.14 | 1.82 ± 0.18 | -3342 ± 128 | 45.5 |
"""
"""The paper's Table II as printed (copied from the paper, not from the code)."""

PAPER_ROWS = [
    {"method": "VP-MBD", "T": "17", "sigma_max": "-", "reward": "-3498 ± 116", "runtime_ms": "38.3"},
    {"method": "LP-MBD", "T": "17", "sigma_max": "1.8", "reward": "-3465 ± 147", "runtime_ms": "36.9"},
    {
        "method": "ALP-MBD",
        "T": "16.9 ± 1.14",
        "sigma_max": "1.82 ± 0.18",
        "reward": "-3342 ± 128",
        "runtime_ms": "45.5",
    },
]


def _row(method: str, T: dict, sigma_max: dict | None, reward: dict, runtime_ms: float, collisions: int) -> dict:
    return {
        "method": method,
        "T": T,
        "sigma_max": sigma_max,
        "episode_reward": reward,
        "runtime_ms": runtime_ms,
        "collisions": collisions,
    }


def test_table2_markdown_renders_our_numbers_then_the_paper_block_verbatim():
    payload = {
        "config": {"track": "s", "seeds": 3, "num_samples": 100, "horizon": 50},
        "rows": [
            _row("VP-MBD", {"mean": 17.0, "std": 0.0}, None, {"mean": -60.123, "std": 2.5}, 4.0, 0),
            _row("LP-MBD", {"mean": 17.0, "std": 0.0}, {"mean": 1.8, "std": 0.0}, {"mean": -55.5, "std": 1.25}, 3.5, 1),
            _row(
                "ALP-MBD",
                {"mean": 12.345, "std": 3.21},
                {"mean": 1.234, "std": 0.5},
                {"mean": -57.0, "std": 0.0},
                4.5,
                0,
            ),
        ],
    }
    md = table2.to_markdown(payload)
    ours, theirs = md.split("## The paper's Table II")
    assert "## The paper's Table II" + theirs == PAPER_BLOCK
    assert ours.startswith("# Table II: average single-episode reward on track 's' (3 seeds, N=100, H=50)\n")
    assert "| VP-MBD | 17 | - | -60.12 ± 2.50 | 4.00 | 0 | - |" in ours
    assert "| LP-MBD | 17 | 1.80 | **-55.50 ± 1.25** | **3.50** | 1 | - |" in ours  # best reward and fastest
    assert "| ALP-MBD | 12.35 ± 3.21 | 1.23 ± 0.50 | -57.00 ± 0.00 | 4.50 | 0 | - |" in ours  # no per-step field
    assert "the mean over seeds of each seed's mean ± the std across seeds" in ours
    spread = {"T_per_step": {"mean": 12.1, "std": 5.0}, "sigma_max_per_step": {"mean": 1.2, "std": 0.7}}
    with_spread = payload | {"rows": payload["rows"][:2] + [payload["rows"][2] | spread]}
    row = "| ALP-MBD | 12.35 ± 3.21 | 1.23 ± 0.50 | -57.00 ± 0.00 | 4.50 | 0 | 12.10 ± 5.00, 1.20 ± 0.70 |"
    assert row in table2.to_markdown(with_spread)
    assert "3498" not in ours and "45.5" not in ours  # no paper number in our table
    assert "- ALP-MBD minus" not in md  # no differences in the payload: none printed
    diffs = {"VP-MBD": {"mean": 3.123, "low": 1.0, "high": 5.246, "n": 3}, "LP-MBD": {"mean": None}}
    ours = table2.to_markdown(payload | {"adaptive_minus_fixed": diffs}).split("## The paper's Table II")[0]
    # the difference is a list of its own after the notes (a blank line before), one item per fixed row with data
    item = "- ALP-MBD minus VP-MBD, seed by seed: 3.12 (95% CI over 3 seeds [1.00, 5.25])."
    assert f"policy forward pass).\n\n{item}\n\n" in ours
    assert "minus LP-MBD" not in ours


def test_table2_markdown_lists_the_risk_against_each_fixed_row():
    from alpmbd.evaluation import risk
    from alpmbd.experiments import common

    def seeds(rewards, collisions):
        return {"per_seed": [{"episode_reward": r, "collisions": c} for r, c in zip(rewards, collisions, strict=True)]}

    alp, vp = seeds([-30.0, -636.0, -31.0], [0, 6, 0]), seeds([-33.0, -47.0, -35.0], [0, 0, 0])
    c = table2._paired_risk(alp, vp)
    assert c["difference"] == common.t_interval([3.0, -589.0, 4.0]) and c["unit"] == "episode"  # seeds: the samples
    assert (
        c["difference"]
        == risk.compare(table2._episode_records(alp), table2._episode_records(vp), by_track=False)["difference"]
    )
    assert c["worst"] == {"difference": -589.0, "track_index": 0, "seed": 1} and c["a_collides_only"] == 1
    payload = {
        "config": {"track": "s", "seeds": 3, "num_samples": 100, "horizon": 50},
        "rows": [
            _row("VP-MBD", {"mean": 17.0, "std": 0.0}, None, {"mean": -38.3, "std": 6.0}, 4.0, 0),
            _row(
                "ALP-MBD", {"mean": 12.0, "std": 3.0}, {"mean": 0.2, "std": 0.1}, {"mean": -232.3, "std": 285.0}, 4, 6
            ),
        ],
        "adaptive_against_fixed": {"VP-MBD": c},
    }
    md = table2.to_markdown(payload)
    assert "ALP-MBD against each fixed row, seed by seed" in md and "episodes only ALP-MBD collides" in md
    assert "| VP-MBD | -194.00 [" in md and "| -589.00 (track 0, seed 1) | -589.00 | 1 | 0 |" in md


def test_shipped_policy_is_an_alp_policy_made_by_the_committed_config():
    policy, params, meta = load_policy(table2.SHIPPED_POLICY, expect_kind="alp")
    config = ts.TrainConfig.from_dict(meta["train_config"])
    # trained on the bank of generated tracks, with the preview, at the vehicle task's temperature
    assert config.scheduler == "alp" and config.track == "random" and config.observation == "preview"
    assert meta["observation"] == "preview" and config.temperature == vehicle.TEMPERATURE
    assert meta["code_revision"]["dirty"] is False and len(meta["code_revision"]["commit"]) == 40
    assert {"jax", "flax", "optax", "numpy"} <= set(meta["library_versions"])
    assert meta["iteration"] == config.ppo.iterations
    assert json.loads((table2.SHIPPED_POLICY / "config.json").read_text()) == meta["train_config"]
    rows = ts.read_curve(table2.SHIPPED_POLICY / "curve.csv")
    assert len(rows) == config.ppo.iterations
    assert all(float(r["num_clipped"]) == 0 for r in rows)  # the squashed sigma_max is never clipped
    # training moved the policy away from its initial one (uniform T, sigma_max 1.8)
    init = policy.init(jax.random.PRNGKey(config.ppo.seed))
    task = vehicle.make_task("s", observation="preview")
    obs = task.observation(task.reset())
    assert not np.allclose(policy.dist(params, obs).logits, policy.dist(init, obs).logits, atol=0.05)
    _, schedule, _, _ = choose_schedule(policy, params, obs, jax.random.key(0), deterministic=True)
    assert float(schedule.sigma_max) < 1.0  # far below the initial 1.8: the small noise the sweep found best


def test_the_s_trained_policy_stays_shipped_beside_it():
    policy, _, meta = load_policy(shipped_policy("alp-s"), expect_kind="alp")
    assert ts.TrainConfig.from_dict(meta["train_config"]).track == "s" and policy.space.sigma_param == "clip"


def test_table2_and_generalization_write_their_files(tmp_path):
    payload = table2.run(table2.Table2Config(seeds=1), tmp_path / "t2", progress=False)
    assert [r["method"] for r in payload["rows"]] == ["VP-MBD", "LP-MBD", "ALP-MBD"]
    for r in payload["rows"]:
        assert r["episode_reward"]["mean"] is not None and r["collisions"] == 0 and r["reached_goal"] == 1
        assert r["runtime_ms"] > 0
    alp = payload["rows"][2]
    for fixed in payload["rows"][:2]:  # one seed: the difference is that seed's, with no interval
        c = payload["adaptive_against_fixed"][fixed["method"]]
        d = c["difference"]
        assert d["n"] == 1 and d["low"] is None and d["high"] is None
        assert d["mean"] == pytest.approx(alp["episode_reward"]["mean"] - fixed["episode_reward"]["mean"])
        assert c["worst"]["difference"] == pytest.approx(d["mean"]) and c["a_collides_only"] == 0
        assert fixed["risk"]["worst"] == fixed["episode_reward"]["mean"]
    assert alp["T_per_step"]["std"] > 0, "the scheduler should change T along the track"
    assert (alp["T"]["n"], alp["T"]["std"]) == (1, 0.0)  # across seeds: one seed, no spread
    assert alp["T"]["mean"] == pytest.approx(alp["T_per_step"]["mean"])  # one seed: its mean is every step's
    assert alp["compiles"] == 1
    md = (tmp_path / "t2" / "table2.md").read_text()
    assert md.endswith(PAPER_BLOCK) and md.count("-3342 ± 128") == 1
    assert json.loads((tmp_path / "t2" / "table2.json").read_text())["paper"] == PAPER_ROWS
    for r in payload["rows"]:  # our rows are our measurements, rendered from the payload
        assert f"| {r['method']} | " in md[: md.index("## The paper's Table II")]
    assert (tmp_path / "t2" / "table2.png").stat().st_size > 10_000

    gen = generalization.run(generalization.GeneralizationConfig(), tmp_path / "gen", progress=False)
    steps = gen["steps"][0]
    assert len(steps["T"]) == len(steps["sigma_max"]) == len(steps["obstacle_distance_m"]) > 50
    assert min(steps["obstacle_distance_m"]) < 3.0
    assert gen["analysis"]["corr_T_vs_obstacle_proximity"] is not None
    assert (tmp_path / "gen" / "generalization.png").stat().st_size > 10_000


def test_generalization_analysis_numbers_by_hand():
    ep = {
        "T": np.asarray([5, 5, 20, 20]),
        "sigma_max": np.asarray([1.0, 1.0, 2.0, 2.0]),
        "obstacle_distance": np.asarray([10.0, 8.0, 1.0, 0.5]),
        "curvature": np.asarray([0.0, 0.125, 0.0, -0.125]),
    }
    a = generalization.analyse([ep], near_m=3.0)
    assert a["T_near_obstacle_vs_elsewhere"] == {"inside": 20.0, "outside": 5.0, "n_inside": 2}
    assert a["corr_T_vs_obstacle_proximity"] == pytest.approx(np.corrcoef([5, 5, 20, 20], [-10, -8, -1, -0.5])[0, 1])
    assert a["T_on_curves_vs_straights"]["inside"] == pytest.approx(12.5)


def test_table2_and_generalize_subcommand_options():
    import argparse

    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    table2.add_subcommand(sub)
    generalization.add_subcommand(sub)
    for argv, expected in (
        (["table2"], {"policy": None, "track": "s", "seeds": 5}),
        (["generalize"], {"policy": None, "track": "oval", "seeds": 1}),
    ):
        args = vars(parser.parse_args(argv))
        assert {k: args[k] for k in expected} == expected and args["out"] is None and not args["quiet"]
    assert table2.Config is table2.Table2Config and generalization.Config is generalization.GeneralizationConfig
    assert generalization.GeneralizationConfig().policy == str(table2.SHIPPED_POLICY)


def test_generalization_checks_the_policy_before_writing(tmp_path):
    from alpmbd.validation import InputError

    with pytest.raises(InputError, match="does not exist"):
        generalization.run(generalization.GeneralizationConfig(policy=str(tmp_path / "none")), tmp_path / "g")
    assert not (tmp_path / "g").exists()

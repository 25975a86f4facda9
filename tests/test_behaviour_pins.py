"""Committed results re-run to their recorded numbers: the refactors of the code under them changed nothing.

Each test re-runs a small part of a committed result with today's code and compares it with the
record (its episodes' rewards to float32 rounding: a batch of another size rounds differently in
the last digit). Old run folders and policies load as they are.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from alpmbd import records
from alpmbd.adaptive import checkpoint, policy_io
from alpmbd.experiments import batched_episodes as be
from alpmbd.experiments import train_scheduler as ts
from alpmbd.policies import SHIPPED_POLICY
from alpmbd.tasks.vehicle import seed_sets

ROOT = Path(__file__).resolve().parents[1]


def test_a_committed_sweep_point_re_runs_to_its_recorded_episodes():
    # results/sweeps/val (alpmbd sweep --tracks val): LP-MBD sigma_max 0.3 at T = 5, the first two validation tracks
    recorded = records.read_book(ROOT / "results/sweeps/val/points.jsonl")["lp-sigma0.3-T5"]["episodes"][:2]
    scheduler = be.fixed_scheduler("lp", 5, {"sigma_max": 0.3}, num_samples=100, temperature=0.03)
    result = be.evaluate_episodes(seed_sets.validation_tracks()[:2], scheduler, progress=False)
    for now, then in zip(result["episodes"], recorded, strict=True):
        assert now["track"] == then["track"]
        assert (now["steps"], now["collision_steps"], now["reached_goal"]) == (
            then["steps"],
            then["collision_steps"],
            then["reached_goal"],
        )
        assert now["reward"] == pytest.approx(then["reward"], rel=1e-5)


def test_old_run_folders_and_the_shipped_policies_still_load():
    for name in ("alp-tracks", "alp-s"):
        policy, params, meta = policy_io.load_policy(ROOT / "alpmbd/policies" / name, expect_task="vehicle")
        assert policy_io.policy_task(meta) == "vehicle" and policy.config.obs_dim in (5, 13)
    assert Path(SHIPPED_POLICY).name == "alp-tracks"
    runs = sorted((ROOT / "results/training").glob("*/policy.json"))
    assert len(runs) == 9
    curves = records.read_book(ROOT / "results/training/runs.jsonl")
    assert sorted(curves) == sorted(run.parent.name for run in runs)
    for run in runs:
        policy, params, meta = policy_io.load_policy(run.parent, expect_task="vehicle")
        config = ts.TrainConfig.from_dict(meta["train_config"])
        assert config.task == "vehicle" and config.task_options == () and config.observation in ("paper", "preview")
        assert curves[run.parent.name]["curve"][-1]["iteration"] == meta["iteration"]


def test_the_first_ppo_iteration_of_the_shipped_run_re_runs_to_its_curve():
    # the run that made alpmbd/policies/alp-tracks (8 x 64 steps per iteration, N = 100, H = 50, 2,048
    # generated tracks): its config.json rebuilds the run, and ppo.train reproduces its curve
    from alpmbd.adaptive import ppo

    run = ROOT / "alpmbd/policies/alp-tracks"
    config = ts.TrainConfig.from_dict(checkpoint.load_json(run / "config.json"))
    env, policy = config.build()
    rows = []
    ppo.train(
        env,
        policy,
        config.ppo,
        until=1,
        on_iteration=lambda s, m: rows.append(ts._curve_row(int(s.iteration), 0, 0, m)),
    )
    recorded = ts.read_curve(run / "curve.csv")[:1]
    for now, then in zip(rows, recorded, strict=True):
        assert (now["collisions"], now["episodes"]) == (then["collisions"], then["episodes"])
        for key in ("reward", "task_reward", "T", "sigma_max", "policy_loss", "value_loss", "entropy"):
            assert now[key] == pytest.approx(then[key], rel=1e-4), key

"""The scripts in examples/ run (small sizes) and do what they print."""

from __future__ import annotations

import runpy
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _main(name: str):
    return runpy.run_path(str(EXAMPLES / name))["main"]


def test_own_reward_every_method_removes_most_of_the_cost(capsys):
    # measured at this size: every method from -10 to between -5.2 and -3.8
    results = _main("own_reward.py")(["--samples", "64", "--T", "20"])
    out = capsys.readouterr().out
    assert results["start"] == pytest.approx(-10.0)
    methods = {k: v for k, v in results.items() if k != "start"}
    assert set(methods) >= {"vp", "lp", "mppi", "cem"}
    for name, value in methods.items():
        assert value > results["start"] + 3.0, (name, value)
    assert max(methods.values()) > results["start"] + 5.0
    assert "LP-MBD: reward" in out and "start (stand still): reward -10.000" in out


def test_own_mpc_task_reaches_the_goal_without_collision(capsys):
    results = _main("own_mpc_task.py")(["--samples", "32", "--T", "6", "--steps", "50"])
    out = capsys.readouterr().out
    assert results["reached_goal"] and results["final_distance"] < 0.1 and results["collisions"] == 0
    assert results["return"] > 0.5 * results["still_return"]  # rewards are negative: at least 2x better
    assert results["compiles"] == 1
    assert "ReachTask satisfies MPCTask: True" in out and "reached goal True" in out


def test_own_scheduled_task_trains_a_scheduler_and_drives_with_it(capsys):
    # 6 iterations learn, but how much depends on float rounding: measured on seeds 0-3 +0.16 to +0.22 in
    # augmented reward/step and -0.26 to -1.23 in mean T; on another CPU and compile, seed 0 gained +0.075 and
    # +0.006 in T while seeds 1-2 gained +0.20 and +0.21 (T -0.68, -0.47). So the gain is the mean of two seeds.
    gains = []
    for seed in ("0", "1"):
        results = _main("own_scheduled_task.py")(["--iterations", "6", "--seed", seed])
        out = capsys.readouterr().out
        (r0, _, T0), (r1, _, T1) = results["before"], results["after"]
        gains.append((r1 - r0, T1 - T0))
        assert results["final_distance"] < 0.2
        assert all(2 <= T <= 8 for T in results["T"])
        assert "ParkTask satisfies SchedulableTask: True" in out and "ALP-MBD episode" in out
    reward_gain, T_change = (sum(g[i] for g in gains) / len(gains) for i in (0, 1))
    assert reward_gain > 0.08, gains
    assert T_change < -0.1, gains


def test_own_mujoco_mpc_swings_the_pole_up_on_mujocos_c_engine(capsys, tmp_path):
    # measured at this size (seeds 0-2): first within 18 deg of upright after 1.3-3.8 s; mean cos(theta) over the
    # last sixth 0.982-0.997 (its minimum 0.973-0.987); the pole starts hanging (cos = -1)
    argv = ["--samples", "32", "--steps", "100", "--seed", "0", "--no-render", "--out", str(tmp_path)]
    results = _main("own_mujoco_mpc.py")(argv)
    out = capsys.readouterr().out
    assert results["steps"] == 100 and results["first_upright_s"] is not None and results["first_upright_s"] < 4.5
    assert results["final_upright"] > 0.95 and results["min_final_upright"] > 0.9
    assert abs(results["final_x"]) <= 2.0 + 1e-3  # on the rail
    assert (tmp_path / "swing_up.png").stat().st_size > 10_000 and results["gif"] is None
    assert "MujocoMPCTask satisfies MPCTask: True" in out

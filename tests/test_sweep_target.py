"""The target check of a sweep: ALP against every fixed schedule with as much compute, paired by episode."""

import pytest

from alpmbd.experiments import sweep_target


def _point(name, rewards, mean_T, collision_rate):
    episodes = [{"track_index": i, "seed": 0, "reward": r} for i, r in enumerate(rewards)]
    mean = sum(rewards) / len(rewards)
    summary = {"reward": {"mean": mean}, "mean_T": mean_T, "collision_rate": collision_rate, "mean_ms_per_step": 1.0}
    return {"name": name, "summary": summary, "episodes": episodes}


def test_paired_difference_and_verdicts():
    # tracks differ a lot (-10 .. -50), schedules little: the paired interval is narrow
    base = [-10.0, -20.0, -30.0, -40.0, -50.0]
    cheap = _point("lp-T5", [r - 3.0 for r in base], 5.0, 0.2)  # less compute than ALP: not compared
    dear = _point("lp-T25", [r - 1.0 for r in base], 25.0, 0.0)
    dearer = _point("vp-T50", [r - 0.5 for r in base], 50.0, 0.0)
    alp = _point("alp0", base, 9.0, 0.0)
    check = sweep_target.target_check([cheap, dear, dearer], [alp])
    assert check["best_fixed"]["name"] == "vp-T50" and check["lowest_collision_rate"] == 0.0
    (p,) = check["policies"]
    assert [c["name"] for c in p["compared"]] == ["lp-T25", "vp-T50"]
    diff = p["compared"][0]["difference"]
    assert diff["mean"] == pytest.approx(1.0) and diff["low"] == pytest.approx(1.0) and diff["n"] == 5
    assert p["collides_no_more"] and p["reward_not_below"] and p["reward_above_with_ci"]
    assert p["shortfall"] == pytest.approx(-0.5)
    assert "alp0" in sweep_target.to_markdown(check)


def test_a_policy_below_a_dearer_schedule_or_colliding_more_misses_the_target():
    base = [-10.0, -20.0, -30.0, -40.0]
    fixed = _point("lp-T17", [r + 2.0 for r in base], 17.0, 0.0)
    alp = _point("alp0", [-10.0, -24.0, -30.0, -44.0], 10.0, 0.25)
    (p,) = sweep_target.target_check([fixed], [alp])["policies"]
    assert not p["collides_no_more"] and not p["reward_not_below"] and not p["reward_above_with_ci"]
    assert p["shortfall"] == pytest.approx(4.0)  # fixed - ALP: mean of 2, 6, 2, 6
    assert p["compared"][0]["difference"]["mean"] == pytest.approx(-4.0)

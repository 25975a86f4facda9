"""The target check of a sweep: ALP against every fixed schedule with as much compute, paired by episode."""

import pytest

from alpmbd.evaluation import sweep_target


def _point(name, rewards, mean_T, collision_rate, collisions=None):
    collisions = collisions or [0] * len(rewards)
    episodes = [
        {"track_index": i, "seed": 0, "reward": r, "collision_steps": c}
        for i, (r, c) in enumerate(zip(rewards, collisions, strict=True))
    ]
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
    assert p["target_met"] and p["no_collision_where_fixed_does_not"]
    assert [c["name"] for c in p["all_compared"]] == ["lp-T5", "lp-T25", "vp-T50"]  # the risk: every point
    assert p["all_compared"][0]["worst"]["difference"] == pytest.approx(3.0)
    md = sweep_target.to_markdown(check)
    assert "alp0" in md and "### Risk of alp0 against every fixed schedule" in md
    assert "| lp-T5 (mean T 5.00) | +3.00 [3.00, 3.00] (n=5 episodes) | +3.00 (track 0, seed 0) | +3.00 | 0 | 0 |" in md


def test_a_policy_below_a_dearer_schedule_or_colliding_more_misses_the_target():
    base = [-10.0, -20.0, -30.0, -40.0]
    fixed = _point("lp-T17", [r + 2.0 for r in base], 17.0, 0.0)
    alp = _point("alp0", [-10.0, -24.0, -30.0, -44.0], 10.0, 0.25)
    (p,) = sweep_target.target_check([fixed], [alp])["policies"]
    assert not p["collides_no_more"] and not p["reward_not_below"] and not p["reward_above_with_ci"]
    assert p["shortfall"] == pytest.approx(4.0)  # fixed - ALP: mean of 2, 6, 2, 6
    assert p["compared"][0]["difference"]["mean"] == pytest.approx(-4.0)
    assert p["compared"][0]["worst"]["difference"] == pytest.approx(-6.0) and not p["target_met"]


def test_an_episode_where_only_alp_collides_misses_the_target_whatever_the_mean():
    base = [-10.0, -20.0, -30.0, -40.0]
    fixed = _point("vp-T17", [r - 5.0 for r in base], 17.0, 0.0)
    alp = _point("alp0", [-10.0, -20.0, -33.0, -40.0], 12.0, 0.25, collisions=[0, 0, 1, 0])
    (p,) = sweep_target.target_check([fixed], [alp])["policies"]
    assert p["reward_not_below"] and p["collides_where_fixed_does_not"] == 1
    assert not p["no_collision_where_fixed_does_not"] and not p["target_met"]
    assert p["risk"]["worst"] == -40.0 and p["risk"]["tail_mean"] == -40.0


def test_the_headroom_share_compares_compute_savings_at_the_best_fixed_reward():
    base = [-10.0, -20.0, -30.0, -40.0]
    best = _point("lp-T25", base, 25.0, 0.0)
    cheap = _point("lp-T5", [r - 5.0 for r in base], 5.0, 0.0)
    alp = _point("alp0", [r + 0.5 for r in base], 19.0, 0.0)  # reaches the best's reward with 6 levels fewer
    slow = _point("alp1", [r - 1.0 for r in base], 9.0, 0.0)  # does not reach it: saves nothing there
    orc = _point("oracle", [r + 1.0 for r in base], 13.0, 0.0)  # 12 levels fewer
    orc["scheduler"] = {"kind": "oracle"}
    check = sweep_target.target_check([best, cheap], [alp, slow, orc])
    assert check["headroom"] == {"oracle": "oracle", "oracle_saving_T": 12.0, "share": {"alp0": 0.5, "alp1": 0.0}}
    md = sweep_target.to_markdown(check)
    assert "reaches at least that reward with 12.00 fewer levels per step" in md
    assert "| alp0 | 19.00 | -24.50 | 6.00 | 50% |" in md and "| alp1 | 9.00 | -26.00 | - | 0% |" in md
    assert sweep_target.target_check([best], [alp])["headroom"] is None  # no oracle: nothing to share

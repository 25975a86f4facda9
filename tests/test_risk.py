"""Risk, not only means: the one Student-t interval, the per-track pairing, the worst episode and the tail."""

from __future__ import annotations

import pytest

from alpmbd.evaluation import risk
from alpmbd.experiments import common


def test_the_student_t_interval_on_a_hand_computed_case_with_spread():
    # 1, 2, 3, 4, 6: mean 3.2, sd sqrt(14.8 / 4) = 1.92354, t(0.975, df 4) = 2.77645 (tables: 2.776),
    # half width 2.77645 * 1.92354 / sqrt(5) = 2.38839
    out = common.t_interval([1.0, 2.0, 3.0, 4.0, 6.0])
    assert out["mean"] == pytest.approx(3.2) and out["n"] == 5
    assert out["low"] == pytest.approx(0.81161, abs=1e-5) and out["high"] == pytest.approx(5.58839, abs=1e-5)
    assert common.format_interval(out) == "3.20 [0.81, 5.59]"
    assert common.format_interval(common.t_interval([2.0])) == "2.00"


def test_tail_mean_is_the_mean_of_the_worst_tenth_and_at_least_one_value():
    assert risk.tail_mean(range(20)) == pytest.approx(0.5)  # the 2 worst of 20
    assert risk.tail_mean([5.0, -3.0, 1.0]) == -3.0  # ceil(0.3) = 1 value
    assert risk.tail_mean([None]) is None


def _records(rewards, collisions=None, seeds=1):
    """Episode records: ``rewards[i * seeds + j]`` is track ``i``, seed ``j``."""
    collisions = collisions or [0] * len(rewards)
    return [
        {"track_index": k // seeds, "seed": k % seeds, "reward": r, "collision_steps": c}
        for k, (r, c) in enumerate(zip(rewards, collisions, strict=True))
    ]


def test_compare_pairs_by_episode_and_reports_the_worst_episode_and_the_collisions():
    a = _records([-10.0, -20.0, -600.0, -40.0], collisions=[0, 0, 6, 1])
    b = _records([-11.0, -22.0, -50.0, -41.0], collisions=[0, 0, 0, 1])
    c = risk.compare(a, b)
    assert c["unit"] == "episode" and c["episodes"] == 4
    assert c["difference"]["mean"] == pytest.approx((1.0 + 2.0 - 550.0 + 1.0) / 4) and c["difference"]["n"] == 4
    assert c["worst"] == {"difference": -550.0, "track_index": 2, "seed": 0}
    assert c["tail_mean"] == -550.0  # the worst 10% of 4 episodes: one
    assert c["a_collides_only"] == 1 and c["b_collides_only"] == 0  # both collide on track 3


def test_with_several_seeds_a_tracks_episodes_are_averaged_before_the_interval():
    # 3 tracks x 2 seeds: differences (1, 3), (2, 2), (0, 6) -> track means 2, 2, 3
    a = _records([1.0, 3.0, 2.0, 2.0, 0.0, 6.0], seeds=2)
    b = _records([0.0] * 6, seeds=2)
    c = risk.compare(a, b)
    assert c["unit"] == "track" and c["difference"]["n"] == 3 and c["episodes"] == 6
    assert c["difference"] == common.t_interval([2.0, 2.0, 3.0])
    assert c["worst"]["difference"] == 0.0 and (c["worst"]["track_index"], c["worst"]["seed"]) == (2, 0)


def test_episodes_one_side_lacks_or_could_not_score_are_left_out_of_the_rewards():
    a = _records([-1.0, None, -3.0], collisions=[0, 1, 0])
    b = _records([-2.0, -2.0, -2.0, -9.0], collisions=[0, 0, 0, 1])  # track 3: only b ran it
    c = risk.compare(a, b)
    assert c["episodes"] == 2 and c["difference"]["mean"] == pytest.approx(0.0)
    assert c["a_collides_only"] == 1 and c["b_collides_only"] == 0  # the unscored episode still counts
    own = risk.episode_risk(a)
    assert own == {"worst": -3.0, "worst_episode": {"track_index": 2, "seed": 0}, "tail_mean": -3.0}

"""The shared statistics of the experiments: Student-t quantiles and intervals."""

import math

import numpy as np
import pytest

from alpmbd import InputError
from alpmbd.experiments import common


def _closed_form_quantile(p: float, df: int) -> float:
    """The one-sided ``p`` quantile of Student's t in closed form for ``df`` 1, 2 and 4."""
    if df == 1:
        return math.tan(math.pi * (p - 0.5))
    if df == 2:
        return (2 * p - 1) / math.sqrt(2 * p * (1 - p))
    a = 4 * p * (1 - p)
    return math.sqrt(4 * (math.cos(math.acos(math.sqrt(a)) / 3) / math.sqrt(a) - 1))


@pytest.mark.parametrize("df", [1, 2, 4])
@pytest.mark.parametrize("level", [0.5, 0.9, 0.95, 0.99])
def test_t_quantiles_match_the_closed_forms(df, level):
    expected = _closed_form_quantile(0.5 + level / 2, df)
    assert common.student_t_quantile(level, df) == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("df", [3, 5, 6])
def test_t_coverage_is_the_integral_of_the_density(df):
    t = np.linspace(0.0, 2.5, 200_001)
    scale = math.gamma((df + 1) / 2) / (math.sqrt(df * math.pi) * math.gamma(df / 2))
    density = scale * (1 + t**2 / df) ** (-(df + 1) / 2)
    integral = float(np.sum((density[1:] + density[:-1]) * np.diff(t)))  # twice the trapezoid rule on [0, 2.5]
    assert common.student_t_coverage(2.5, df) == pytest.approx(integral, rel=1e-8)


def test_t_quantiles_fall_towards_the_normal_one_as_df_grows():
    q = [common.student_t_quantile(0.95, df) for df in (1, 2, 3, 5, 10, 30, 1000)]
    assert all(a > b for a, b in zip(q, q[1:], strict=False))
    assert 1.96 < q[-1] < 1.9624  # the normal 1.95996 plus O(1/df)


def test_t_interval_of_three_values_and_the_cases_without_an_interval():
    out = common.t_interval([1.0, None, 2.0, 3.0])
    half = _closed_form_quantile(0.975, 2) * 1.0 / math.sqrt(3)  # sample std of 1, 2, 3 is 1
    assert out["n"] == 3 and out["mean"] == pytest.approx(2.0)
    assert (out["low"], out["high"]) == pytest.approx((2.0 - half, 2.0 + half), rel=1e-9)
    assert common.t_interval([0.5]) == {"mean": 0.5, "low": None, "high": None, "n": 1}
    assert common.t_interval([None]) == {"mean": None, "low": None, "high": None, "n": 0}


def test_bad_levels_and_degrees_of_freedom_are_refused_in_one_sentence():
    with pytest.raises(InputError, match=r"level must be in \(0, 1\), got 1.0"):
        common.student_t_quantile(1.0, 3)
    with pytest.raises(InputError, match="df"):
        common.student_t_quantile(0.95, 0)

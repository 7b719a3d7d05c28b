"""Student's t quantiles and the mean's confidence interval of the reports (tools/stats.py)."""

from __future__ import annotations

import math

import pytest

from ultrafine.tools.stats import mean_ci, t_cdf, t_quantile


@pytest.mark.parametrize(
    ("df", "expected"),
    [(1, 12.7062), (2, 4.3027), (3, 3.1824), (4, 2.7764), (9, 2.2622), (29, 2.0452)],
)
def test_t_quantile_matches_tables(df, expected):
    assert t_quantile(0.975, df) == pytest.approx(expected, abs=1e-4)


def test_t_quantile_symmetric_and_other_levels():
    assert t_quantile(0.025, 5) == pytest.approx(-t_quantile(0.975, 5))
    assert t_quantile(0.995, 3) == pytest.approx(5.8409, abs=1e-4)
    assert t_quantile(0.5, 7) == pytest.approx(0.0, abs=1e-9)
    assert t_cdf(0.0, 3) == pytest.approx(0.5)


def test_mean_ci_known_values():
    mean, half = mean_ci([1.0, 2.0, 3.0])
    assert mean == 2.0
    assert half == pytest.approx(4.302653 / math.sqrt(3), rel=1e-6)  # s = 1
    mean, half = mean_ci([2.0, 4.0])
    assert mean == 3.0 and half == pytest.approx(12.706205 * math.sqrt(2) / math.sqrt(2))
    assert mean_ci([5.0]) == (5.0, None)

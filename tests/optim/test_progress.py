"""SCONE's fitness trend and progress (spot optimizer: Siegel repeated-median regression over a window)."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import siegelslopes

from scone_py.optim.progress import FitnessTracker, repeated_median_regression


def test_repeated_median_regression_recovers_a_line_exactly_and_ignores_outliers():
    x = np.arange(20.0)
    y = 3.0 * x - 5.0
    assert repeated_median_regression(x, y) == pytest.approx((-5.0, 3.0))
    y[[1, 4, 7, 10, 13, 16, 2, 5]] = [500, -400, 250, 0, 999, -999, 77, 3]  # 40% outliers
    assert repeated_median_regression(x, y) == pytest.approx((-5.0, 3.0))


def test_repeated_median_regression_equals_scipys_siegel_estimator():
    rng = np.random.default_rng(3)
    x = np.arange(37.0)
    y = 100 * np.exp(-x / 20) + rng.normal(0, 2, x.size)
    slope, intercept = siegelslopes(y, x, method="hierarchical")  # intercept = median(y - slope x), as in SCONE's xo
    assert repeated_median_regression(x, y) == pytest.approx((intercept, slope), rel=1e-12)


def test_progress_is_the_relative_improvement_per_generation_at_the_window_centre():
    t = FitnessTracker(window=10)
    for g in range(25):
        t.add(100.0 - g)  # improves by 1 per generation
    # window: generations 15..24; trend at generation 25 - 0.5 * 10 = 20 is 80; progress = 1 / 80
    assert t.progress() == pytest.approx(1 / 80)
    assert t.predicted(24, 10) == pytest.approx(100.0 - 34)
    worse = FitnessTracker(window=5)
    for g in range(5):
        worse.add(10.0 + g)
    assert worse.progress() < 0
    assert FitnessTracker(window=5).progress() == 0.0  # fewer than two samples

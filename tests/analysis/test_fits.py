"""Sweep fits: polynomials with known optima, slopes and target crossings (seeds 001/003: quadratic vertex; 004:
cubic minimum and the x where a feature's fit reaches its normative value)."""
from __future__ import annotations

import numpy as np
import pytest

from scone_py.analysis.fits import crossings, fit, minimum_in_range


def test_quadratic_vertex_is_the_optimum():
    x = np.array([0, 1, 2, 3, 4, 5, 6, 7.0])
    y = 0.3 * (x - 4.09) ** 2 + 3.1  # seed 001's optimum stiffness, 4.09 N m/deg
    f = fit(x, y, 2)
    assert f["optimum"] == pytest.approx(4.09) and f["r2"] == pytest.approx(1.0)
    assert f["coefficients"] == pytest.approx([0.3, -0.3 * 2 * 4.09, 0.3 * 4.09 ** 2 + 3.1])


def test_a_downward_parabola_has_its_optimum_at_the_better_end():
    x = np.array([1, 2, 3, 4.0])
    assert fit(x, -(x - 2.2) ** 2, 2)["optimum"] == 4.0  # the lower of f(1) = -1.44 and f(4) = -3.24


def test_cubic_minimum_inside_the_range():
    # y = (x - 1)(x - 3)(x - 6) = x^3 - 10 x^2 + 27 x - 18; y' = 3x^2 - 20x + 27 = 0 at x = (20 +- sqrt(76)) / 6
    x = np.linspace(0.9, 8.7, 9)
    y = (x - 1) * (x - 3) * (x - 6)
    f = fit(x, y, 3)
    local_min = (20 + np.sqrt(76)) / 6  # 4.786, where y'' = 6x - 20 > 0
    assert f["optimum"] == pytest.approx(local_min, rel=1e-9)
    assert minimum_in_range(np.array([1, -10, 27, -18.0]), 0.0, 8.7) == pytest.approx(0.0)  # y(0) = -18 is least


def test_target_crossings_and_linear_slope():
    x = np.array([0, 1, 2, 3.0])
    f = fit(x, 2 * x + 1, 1, target=4.0)
    assert f["slope"] == pytest.approx(2.0) and f["reaches_target_at"] == pytest.approx([1.5])
    assert crossings(np.array([1, 0, -4.0]), 0.0, -3, 3) == pytest.approx([-2.0, 2.0])
    assert crossings(np.array([1, 0, -4.0]), 0.0, 0, 1) == []


def test_r_squared_of_a_noisy_fit_and_too_few_points():
    x = np.array([0, 1, 2, 3, 4.0])
    y = np.array([1.0, 0.2, 0.1, 0.3, 1.2])
    c = np.polyfit(x, y, 2)
    ss_res = np.sum((y - np.polyval(c, x)) ** 2)
    assert fit(x, y, 2)["r2"] == pytest.approx(1 - ss_res / np.sum((y - y.mean()) ** 2))
    assert "error" in fit(np.array([1, 2.0]), np.array([1, 2.0]), 2)
    assert fit(np.array([1, 2, 3, np.nan]), np.array([1, 4, 9, 3.0]), 2)["n"] == 3  # NaNs left out

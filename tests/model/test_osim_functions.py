"""OpenSim's transform-axis functions (scone_py.model.osim_functions): SIMM's spline as OpenSim 4.6 evaluates it,
and the quartic that couples an imported joint to its coordinate."""
from __future__ import annotations

import numpy as np
import pytest

from scone_py.model.osim_functions import Polynomial, SimmSpline, quartic_fit
from tests.conftest import opensim_or_skip

#: Human0914.osim's knee_r translation2 (SCONE 1.x Tutorials), knee angle [rad] -> m
KNEE_X = [-2.0944, -1.22173, -0.523599, -0.349066, -0.174533, 0.159149, 2.0944]
KNEE_Y = [-0.4226, -0.4082, -0.399, -0.3976, -0.3966, -0.395264, -0.396]


@pytest.mark.parametrize("n", [2, 3, 4, 5, 7, 12, 17])
def test_the_spline_is_opensim_46s_simmspline_to_the_last_bits(n):
    """Random knots, values at 301 points from 1 below the first knot to 1 above the last: the same as OpenSim
    4.6's SimmSpline::calcValue within 1e-12 (two knots a line, three with natural ends, four and more with SIMM's
    end conditions; linear beyond the knots)."""
    osim = opensim_or_skip()
    rng = np.random.default_rng(n)
    x, y = np.sort(rng.uniform(-2.0, 2.0, n)), rng.normal(size=n)
    reference = osim.SimmSpline()
    for a, b in zip(x, y):
        reference.addPoint(float(a), float(b))
    ours = SimmSpline.through(x, y)
    at = osim.Vector(1, 0.0)
    for q in np.linspace(x[0] - 1.0, x[-1] + 1.0, 301):
        at.set(0, float(q))
        assert float(ours.value(q)) == pytest.approx(reference.calcValue(at), abs=1e-12)


def test_the_spline_passes_through_its_knots_and_continues_along_its_end_slopes():
    spline = SimmSpline.through(KNEE_X, KNEE_Y)
    np.testing.assert_allclose(spline.value(np.array(KNEE_X)), KNEE_Y, atol=1e-15)
    h = 1e-7  # C1 at an inner knot: the slopes from the left and from the right agree
    left = (spline.value(KNEE_X[3]) - spline.value(KNEE_X[3] - h)) / h
    right = (spline.value(KNEE_X[3] + h) - spline.value(KNEE_X[3])) / h
    assert left == pytest.approx(right, rel=1e-4)
    end = spline.value(KNEE_X[-1] + 1.0) - spline.value(KNEE_X[-1])
    assert end == pytest.approx(spline.value(KNEE_X[-1] + 2.0) - spline.value(KNEE_X[-1] + 1.0), abs=1e-15)


def test_bad_knots_are_refused():
    with pytest.raises(ValueError, match="increasing"):
        SimmSpline.through([0.0, 0.0, 1.0], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="at least two"):
        SimmSpline.through([0.0], [1.0])


def test_the_quartic_fit_of_the_knee_translation_over_the_knee_range():
    """Human0914's knee translation over its knee range -120..10 deg: the quartic stays within 0.2 mm of the
    spline (the coupling's approximation, reported at import), and a polynomial of degree 4 or less is fitted
    exactly."""
    coef, err = quartic_fit(SimmSpline.through(KNEE_X, KNEE_Y), -2.0943951, 0.17453293)
    assert 0 < err < 2e-4
    q = np.linspace(-2.0943951, 0.17453293, 50)
    assert np.abs(np.polynomial.polynomial.polyval(q, coef) - SimmSpline.through(KNEE_X, KNEE_Y).value(q)).max() <= err
    cubic = Polynomial((0.5, -1.0, 2.0, 3.0))  # highest power first, as OpenSim's
    coef, err = quartic_fit(cubic, -1.0, 1.0)
    np.testing.assert_allclose(coef, [3.0, 2.0, -1.0, 0.5, 0.0], atol=1e-12)
    assert err < 1e-12
    assert Polynomial((1.0, 0.0)).is_identity() and not Polynomial((2.0, 0.0)).is_identity()


def test_a_multiplier_function_scales_the_values_exactly():
    """OpenSim's MultiplierFunction is scale x its function; scaling a spline's values scales its coefficients."""
    spline = SimmSpline.through(KNEE_X, KNEE_Y)
    q = np.linspace(-3.0, 3.0, 61)
    np.testing.assert_allclose(spline.scaled(1.14724).value(q), 1.14724 * spline.value(q), rtol=1e-14)
    assert Polynomial((1.0, 0.0)).scaled(1.0).is_identity() and not Polynomial((1.0, 0.0)).scaled(1.1).is_identity()

"""Hunt-Crossley contact (Simbody's law) and coordinate limit forces (OpenSim's law), against formulas written out
in the tests (reference/model.md 2.3; Simbody HuntCrossleyForce.cpp; opensim-core CoordinateLimitForce.cpp)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from scone_py.model import contact as hc
from scone_py.model import limits as lim

PRM = hc.derived_table([5e6, 1.0, 0.9, 0.6, 0.6, 0.15])[0]
R = 0.03


def force(p, v, w=(0, 0, 0)):
    out = np.zeros(7)
    hc.sphere_force(*p, *v, *w, R, PRM, out)
    return out


@pytest.mark.parametrize("depth", [1e-4, 0.005, 0.0167, 0.03])
@pytest.mark.parametrize("vy", [0.0, -0.3, 0.2, 0.8])
def test_normal_force_is_hunt_crossley(depth, vy):
    out = force((0.1, R - depth, 0.0), (0.0, vy, 0.0))
    # F = (4/3) sqrt(R) k 2^(-3/2) x^1.5 (1 + 1.5 c x'), x' = -vy, clipped at zero (model.md 2.3)
    f = 4 / 3 * math.sqrt(R) * 5e6 * 2 ** -1.5 * depth ** 1.5 * (1 + 1.5 * 1.0 * -vy)
    assert out[1] == pytest.approx(max(f, 0.0), rel=1e-9, abs=1e-12)
    assert out[6] == pytest.approx(depth)
    assert out[4] == pytest.approx(-depth / 2)  # applied halfway into the penetration


def test_static_penetration_matches_the_reference_numbers():
    # model.md: one sphere carrying 735 N sinks 14.8 mm with k = 5e6
    x = (735 / (4 / 3 * math.sqrt(R) * 5e6 * 2 ** -1.5)) ** (2 / 3)
    assert x == pytest.approx(0.0148, abs=1e-4)
    assert force((0, R - x, 0), (0, 0, 0))[1] == pytest.approx(735, rel=1e-9)


@pytest.mark.parametrize("vx", [0.01, 0.15, 0.5, -2.0])
def test_friction_law(vx):
    depth, vy = 0.01, -0.1
    out = force((0, R - depth, 0), (vx, vy, 0))
    f = 4 / 3 * math.sqrt(R) * 5e6 * 2 ** -1.5 * depth ** 1.5 * (1 + 1.5 * -vy)
    s = abs(vx)
    r = s / 0.15
    mu = min(r, 1) * (0.6 + 2 * (0.9 - 0.6) / (1 + r * r)) + 0.6 * s
    assert out[0] == pytest.approx(-math.copysign(f * mu, vx), rel=1e-9)
    assert out[2] == 0.0


def test_contact_point_velocity_includes_rotation():
    # a sphere spinning about z at w with no centre velocity slips at the contact point: v = w x r
    depth, w = 0.01, 2.0
    out = force((0, R - depth, 0), (0, 0, 0), (0, 0, w))
    r_y = -depth / 2 - (R - depth)  # contact point relative to the centre
    slip_x = -w * r_y
    f = 4 / 3 * math.sqrt(R) * 5e6 * 2 ** -1.5 * depth ** 1.5
    r = abs(slip_x) / 0.15
    mu = min(r, 1) * (0.6 + 2 * 0.3 / (1 + r * r)) + 0.6 * abs(slip_x)
    assert out[0] == pytest.approx(-math.copysign(f * mu, slip_x), rel=1e-9)


def test_no_force_above_ground():
    assert not force((0, R + 1e-6, 0), (1, -1, 0)).any()


KNEE = np.array([-5.0, 2.0, -120.0, 2.0, 0.5, 0.01])


def test_limit_force_inside_and_beyond_the_limits():
    assert lim.limit_torque(math.radians(-60), 0.0, KNEE, True) == 0.0
    assert lim.limit_torque(math.radians(-60), 3.0, KNEE, True) == 0.0  # no damping inside the range
    # beyond the transition: -K (q - q_up), K = 2 N m/deg
    assert lim.limit_torque(math.radians(5.0), 0.0, KNEE, True) == pytest.approx(-2.0 * 10.0)
    assert lim.limit_torque(math.radians(-130.0), 0.0, KNEE, True) == pytest.approx(2.0 * 10.0)
    # damping 0.5 N m/(deg/s) = 0.5 * 180/pi N m s/rad beyond the transition
    assert lim.limit_torque(math.radians(0.0), 1.0, KNEE, True) == pytest.approx(-10.0 - 0.5 * 180 / math.pi)


def test_limit_force_transition_is_simbodys_smooth_step():
    q = -5.0 + 0.004  # 40 % into the 0.01 deg transition
    t = 0.4
    step = 10 * t ** 3 - 15 * t ** 4 + 6 * t ** 5
    expected = -(2.0 * step) * 0.004  # K_up(q) = step * 2 N m/deg, times 0.004 deg
    assert lim.limit_torque(math.radians(q), 0.0, KNEE, True) == pytest.approx(expected, rel=1e-9)
    qdot = 0.7
    expected_d = expected - 0.5 * 180 / math.pi * step * qdot
    assert lim.limit_torque(math.radians(q), qdot, KNEE, True) == pytest.approx(expected_d, rel=1e-9)

"""Muscle model: m2012fast curves (reference/model.md 2.4), the equilibrium solve, activation dynamics."""
from __future__ import annotations

import math

import numpy as np
import pytest

from scone_py.model import muscles as mus

SOLEUS = np.array([[3549, 0.044, 0.248, 0.4939, 10, 0.01]])


def test_curves_at_hand_computed_points():
    assert mus.tendon_force_norm(0.03) == pytest.approx(260.972 * 0.03 ** 2 + 7.9706 * 0.03)
    assert mus.tendon_force_norm(-0.01) == 0.0
    # tendon reaches Fmax near 4.85 % strain
    eps = (-7.9706 + math.sqrt(7.9706 ** 2 + 4 * 260.972)) / (2 * 260.972)
    assert eps == pytest.approx(0.0485, abs=5e-4) and mus.tendon_force_norm(eps) == pytest.approx(1.0)
    assert mus.active_force_length(1.0) == 1.0
    assert mus.active_force_length(0.7) == pytest.approx(1.5 * (-0.3) ** 3 - 2.75 * 0.09 + 1)
    assert mus.active_force_length(0.46) == 0.0 and mus.active_force_length(1.81) == 0.0
    assert mus.passive_force_length(1.5) == pytest.approx(1.08027 * 0.125 + 1.27368 * 0.25)
    assert mus.passive_force_length(0.9) == 0.0
    assert mus.force_velocity(0.0) == 1.0
    assert mus.force_velocity(-0.5) == pytest.approx(0.227 * 0.5 / 0.727)
    assert mus.force_velocity(1.0) == pytest.approx(1.71 / 1.11)
    assert mus.force_velocity(-1.0) == 0.0


@pytest.mark.parametrize("A,c", [(0.5, 0.2), (0.5, 0.8), (1.0, 1.0), (0.0, 0.05), (0.3, -0.05), (0.2, -0.3),
                                 (0.01, 2.0), (1.0, 1e-9)])
def test_fiber_velocity_solves_the_damped_equilibrium(A, c):
    v = mus.solve_fiber_velocity(A, c, 0.1)
    assert A * mus.force_velocity(v) + 0.1 * v == pytest.approx(c, abs=1e-12)


def test_equilibrium_balances_tendon_and_fibre_force():
    L = np.array([SOLEUS[0, 1] * math.cos(SOLEUS[0, 3]) + SOLEUS[0, 2] * 1.02])
    P = mus.derived_table(SOLEUS)
    lm = np.empty(1)
    mus.equilibrate(L, np.array([1.0]), P, lm)
    out = np.zeros((1, mus.N_OUT))
    ft = mus.fiber_state(L[0], lm[0], P[0], out, 0)
    ln, cos_a = out[0, mus.OUT_NORM_LENGTH], out[0, mus.OUT_COS_PENNATION]
    fm = (mus.active_force_length(ln) + mus.passive_force_length(ln)) * cos_a
    assert ft == pytest.approx(fm, rel=1e-9)
    # fixed-width pennation: l_m sin(alpha) = l_opt sin(alpha_opt)
    assert lm[0] * math.sqrt(1 - cos_a ** 2) == pytest.approx(0.044 * math.sin(0.4939))


def test_step_gives_zero_fibre_velocity_at_equilibrium_and_activation_rise():
    P = mus.derived_table(SOLEUS)
    L = np.array([0.044 * math.cos(0.4939) + 0.248 * 1.02])
    a = np.array([0.5])
    lm = np.empty(1)
    mus.equilibrate(L, a, P, lm)
    out = np.zeros((1, mus.N_OUT))
    lm0 = lm.copy()
    mus.muscle_step(L, np.array([1.0]), a, lm, P, 0.001, True, np.array([0.01, 0.04]), out)
    assert abs(out[0, mus.OUT_FIBER_VELOCITY]) < 1e-9 and lm[0] == pytest.approx(lm0[0], abs=1e-12)
    # OpenSim first-order dynamics: tau = 0.01 (0.5 + 1.5 * 0.5) = 0.0125 s; da = (1 - 0.5) / 0.0125 * 0.001
    assert a[0] == pytest.approx(0.5 + 0.5 / 0.0125 * 0.001)
    a = np.array([0.5])
    mus.muscle_step(L, np.array([0.0]), a, lm, P, 0.001, True, np.array([0.01, 0.04]), out)
    # falling, with the excitation clamped at the minimum activation 0.01: tau = 0.04 / 1.25
    assert a[0] == pytest.approx(0.5 + (0.01 - 0.5) / (0.04 / 1.25) * 0.001)
    a = np.array([0.5])
    mus.muscle_step(L, np.array([1.0]), a, lm, P, 0.001, False, np.array([100.0, 25.0]), out)
    # Hyfydy: da/dt = (u - a)(c1 u + c2), c1 = 75, c2 = 25
    assert a[0] == pytest.approx(0.5 + 0.001 * 0.5 * (75 + 25))


def test_isometric_force_at_optimal_length_is_fmax_cos_alpha():
    # choose L so that the equilibrium fibre is at l_opt with full activation: F_T = Fmax cos(alpha_opt)
    cos_a = math.cos(0.4939)
    eps = (-7.9706 + math.sqrt(7.9706 ** 2 + 4 * 260.972 * cos_a)) / (2 * 260.972)
    L = 0.044 * cos_a + 0.248 * (1 + eps)
    f = mus.isometric_tendon_force(np.array([L]), np.array([1.0]), SOLEUS)
    assert f[0] == pytest.approx(3549 * cos_a, rel=1e-6)


def test_tabulated_curves_interpolate_the_bezier_curves():
    from scone_py.model.millard import MillardCurves

    mc = MillardCurves()
    tabs, hdrs = mc.tables()
    for i, curve in enumerate((mc.active, mc.passive, mc.tendon, mc.velocity)):
        xs = np.linspace(curve.x_start - 0.1, curve.x_end + 0.1, 777)
        exact = curve.evaluate(xs)[0]
        table = np.array([mus.table_curve(tabs[i], hdrs[i], x)[0] for x in xs])
        assert np.abs(table - exact).max() < 1e-9


def test_millard_fiber_velocity_solves_the_damped_equilibrium():
    from scone_py.model.millard import MillardCurves

    tabs, hdrs = MillardCurves().tables()
    for A, c in [(0.5, 0.2), (0.5, 0.8), (1.0, 1.0), (0.0, 0.05), (0.3, -0.05), (0.2, -0.3), (0.01, 2.0)]:
        v = mus.solve_fiber_velocity_table(A, c, 0.1, tabs[3], hdrs[3])
        fv = mus.table_curve(tabs[3], hdrs[3], v)[0]
        assert A * fv + 0.1 * v == pytest.approx(c, abs=1e-10)


OPENSIM4 = np.array([0.01, 0.04])
OPENSIM33 = np.array([0.01, 0.04, 1.0])


@pytest.mark.parametrize("a,u", [(1.0, 0.01), (0.5, 0.01), (0.2, 0.01), (0.2, 1.0), (0.5, 0.5), (0.05, 0.3)])
def test_opensim4_activation_is_opensim_46s_first_order_model(a, u):
    """OpenSim 4.6's MuscleFirstOrderActivationDynamicModel (the Millard muscle's), called here: tau_act (0.5 +
    1.5 a) rising and tau_deact / (0.5 + 1.5 a) falling; one explicit step of dt gives a + dt da/dt (excitations
    from the minimum activation up: scone-py clamps them there, OpenSim's model takes them as given)."""
    osim = pytest.importorskip("opensim")
    dt = 1e-4
    reference = osim.MuscleFirstOrderActivationDynamicModel(0.01, 0.04, 0.01, "m").calcDerivative(a, u)
    assert (mus.activation_step(a, u, 0.01, dt, True, OPENSIM4) - a) / dt == pytest.approx(reference, rel=1e-9)


def test_opensim33_activation_follows_its_source():
    """OpenSim 3.3's MuscleFirstOrderActivationDynamicModel::calcDerivative (opensim-core before 4.0, the Millard
    muscle's activation model, with the '[FIXIT] -- should be quotient' note): a_hat = (a - amin) / (1 - amin),
    tau = tau_act (0.5 + 1.5 a_hat) if u > a_hat else tau_deact (0.5 + 1.5 a_hat), da/dt = (u - a_hat) / tau.
    Hand-computed at amin = 0.01: a = 1, u = 0 gives a_hat = 1, tau = 0.08 s, -12.5 /s (OpenSim 4 at u = 0.01:
    -49.5 /s)."""
    dt = 1e-4
    rate = (mus.activation_step(1.0, 0.0, 0.01, dt, True, OPENSIM33) - 1.0) / dt
    assert rate == pytest.approx(-12.5, rel=1e-9)
    assert (mus.activation_step(1.0, 0.0, 0.01, dt, True, OPENSIM4) - 1.0) / dt == pytest.approx(-49.5, rel=1e-9)
    a_hat = (0.2 - 0.01) / 0.99
    rising = (mus.activation_step(0.2, 1.0, 0.01, dt, True, OPENSIM33) - 0.2) / dt
    assert rising == pytest.approx((1.0 - a_hat) / (0.01 * (0.5 + 1.5 * a_hat)), rel=1e-9)
    # its fixed point is a_hat = u, i.e. a = amin + u (1 - amin), and the excitation is clamped to [0, 1] only
    a_fixed = 0.01 + 0.3 * 0.99
    assert mus.activation_step(a_fixed, 0.3, 0.01, dt, True, OPENSIM33) == pytest.approx(a_fixed, abs=1e-15)
    assert mus.activation_step(0.5, 1.7, 0.01, dt, True, OPENSIM33) == mus.activation_step(0.5, 1.0, 0.01, dt,
                                                                                          True, OPENSIM33)

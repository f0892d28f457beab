"""Integration of the Hunt-Crossley friction law (``friction_integration``, a scone-py extension; docs/fidelity.md).

Below the transition velocity Simbody's friction is a stiff damper c = F_t / slip (about f (2 mu_s - mu_d) / v_t0 at
zero slip: 8400 N s/m for 700 N on the contact parameters below). Integrated explicitly on a 1.25 kg foot at a
0.5 ms step, c dt / m = 3.4 > 2 and the slip velocity flips sign and grows every step. ``implicit`` is backward
Euler of that damper with the foot's other accelerations predicted from the last step, so it is stable and, under a
steady tangential load G, settles at the explicit law's own steady slip (F_t(slip) = G) at any step; the per-sphere
damper of ``semi_implicit`` settles at a slip (1 + c dt / m) times too fast, which let SCONE's OpenSim gait slide
and fall."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from scone_py.model import contact as hc
from scone_py.plant.kernels import contact_forces

# stiffness [N/m^2 in Simbody's units], dissipation [s/m], static, dynamic, viscous friction, transition velocity [m/s]
PARAMS = [5e7, 1.0, 0.8, 0.6, 0.5, 0.1]
RADIUS = 0.03
MASS = 1.25  # kg, the foot body's subtree mass
DT = 0.0005  # s
NORMAL = 700.0  # N
LOAD = 150.0  # N, the steady tangential force on the foot from the rest of the body


def row(scheme: str, dt: float = DT) -> np.ndarray:
    """A plant contact row (plant.sphere_table's layout) with the given friction integration."""
    return np.concatenate([hc.derived_table([PARAMS])[0], [RADIUS, dt / MASS, 0.0,
                                                          hc.FRICTION_SCHEMES.index(scheme)]])


def steady_slip() -> float:
    """The slip at which the explicit law's friction balances LOAD."""
    return brentq(lambda v: hc.friction_magnitude(NORMAL, v, row("explicit")) - LOAD, 1e-9, 0.1)


def simulate(scheme: str, spheres: int = 1, steps: int = 400, dt: float = DT) -> np.ndarray:
    """The slip velocity [m/s] of a foot of MASS with ``spheres`` contact spheres, each loaded with NORMAL /
    spheres, pushed by LOAD, integrated by explicit Euler of its velocity with the kernel's friction (as MuJoCo's
    step integrates it)."""
    prm = np.stack([row(scheme, dt)] * spheres)
    idx = np.array([[i, 1, 0, 0] for i in range(spheres)], dtype=np.int64)
    cout = np.zeros((1, spheres, hc.N_OUT))
    v, out = 0.0, []
    for _ in range(steps):
        cout[0, :, 1] = NORMAL / spheres  # normal force [N]
        cout[0, :, 6] = 0.005  # depth [m]: touching
        cout[0, :, hc.OUT_SLIP_X] = v
        if scheme == "explicit":
            cout[0, :, 0] = -np.sign(v) * hc.friction_magnitude(NORMAL / spheres, abs(v), prm[0])
        else:
            hc.implicit_friction(0, idx, prm, cout, 1, scheme == "exponential")
            # the step state, as contact_forces keeps it when an integration step follows
            cout[0, :, hc.OUT_LAST_FX] = cout[0, :, 0]
            cout[0, :, hc.OUT_LAST_UX] = v
            cout[0, :, hc.OUT_VALID] = 1.0
        v += dt * (LOAD + cout[0, :, 0].sum()) / MASS
        out.append(v)
    return np.array(out)


def test_the_explicit_law_is_unstable_at_half_a_millisecond_on_a_foot():
    c0 = NORMAL * (2 * PARAMS[2] - PARAMS[3]) / PARAMS[5] + NORMAL * PARAMS[4]
    assert c0 * DT / MASS > 2  # the explicit Euler stability limit of a damper
    v = simulate("explicit", steps=400)
    assert np.ptp(v[-20:]) > 5 * steady_slip() and (v[-20:] < 0).any()  # a limit cycle, sliding both ways


@pytest.mark.parametrize("scheme", ["implicit", "exponential"])
@pytest.mark.parametrize("spheres", [1, 2])
def test_implicit_friction_settles_at_the_explicit_laws_steady_slip(scheme, spheres):
    v = simulate(scheme, spheres)
    assert v[-1] == pytest.approx(steady_slip(), rel=1e-6)
    assert np.all(np.diff(v[-50:]) >= -1e-15)  # monotone, no chatter


def test_the_explicit_law_at_a_stable_step_settles_there_too():
    """The reference: at 0.1 ms (c dt / m = 0.7) the explicit law is stable and reaches the same slip."""
    assert simulate("explicit", steps=2000, dt=0.0001)[-1] == pytest.approx(steady_slip(), rel=1e-6)


def test_the_per_sphere_damper_slips_too_fast_by_one_plus_c_dt_over_m():
    """semi_implicit divides the explicit force at the current slip by 1 + c dt / m (c the secant F_t / slip):
    its steady slip solves F_t(v) / (1 + F_t(v) / v dt / m) = LOAD."""
    prm = row("semi_implicit")
    out = np.zeros(9)

    def normal(depth):
        hc.sphere_force(0.0, RADIUS - depth, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, RADIUS, prm, out)
        return out[1] - NORMAL

    depth = brentq(normal, 1e-6, RADIUS)  # the penetration that carries NORMAL at rest
    v = 0.0
    for _ in range(2000):
        hc.sphere_force(0.0, RADIUS - depth, 0.0, v, 0.0, 0.0, 0.0, 0.0, 0.0, RADIUS, prm, out)
        v += DT * (LOAD + out[0]) / MASS
    expected = brentq(lambda s: hc.friction_magnitude(NORMAL, s, prm)
                      / (1 + hc.friction_magnitude(NORMAL, s, prm) / s * DT / MASS) - LOAD, 1e-9, 0.5)
    assert v == pytest.approx(expected, rel=1e-3)
    assert v > 3 * steady_slip()


def test_contact_forces_keep_the_step_state_only_when_a_step_follows():
    """A sensor update (stepping False) computes the force the next step applies without changing the state."""
    prm = np.stack([row("implicit")])
    idx = np.array([[0, 1, 0, 1]], dtype=np.int64)
    site_xpos = np.array([[[0.0, RADIUS - 0.005, 0.0]]])
    sensordata = np.array([[0.02, 0.0, 0.0]])  # linear velocity 2 cm/s; angular velocity 0 (sensor 1..3 unused)
    sensordata = np.concatenate([sensordata, np.zeros((1, 3))], axis=1)
    idx[0, 3] = 3
    cout, tmp = np.zeros((1, 1, hc.N_OUT)), np.zeros(hc.N_OUT)
    contact_forces(0, site_xpos, sensordata, idx, prm, cout, tmp, False)
    assert cout[0, 0, hc.OUT_VALID] == 0.0 and cout[0, 0, 0] < 0.0  # friction against the slip, no state yet
    sensor_force = cout[0, 0, 0]
    contact_forces(0, site_xpos, sensordata, idx, prm, cout, tmp, True)
    assert cout[0, 0, 0] == sensor_force  # the step applies what the sensors showed
    assert cout[0, 0, hc.OUT_VALID] == 1.0 and cout[0, 0, hc.OUT_LAST_FX] == sensor_force
    assert cout[0, 0, hc.OUT_LAST_UX] == pytest.approx(0.02)


def _rising_sphere(clamped: bool) -> np.ndarray:
    """A sphere 2 mm into the ground, leaving it at 1 m/s (faster than 1 / (1.5 c) = 0.67 m/s, so the Hunt-Crossley
    force fH (1 + 1.5 c v) is negative) while it slips at 0.5 m/s along x, explicit friction."""
    prm = np.concatenate([row("explicit"), [0.0, 1.0 if clamped else 0.0]])
    assert prm.shape[0] == hc.FRICTION_CLAMPED + 1
    out = np.zeros(hc.N_OUT)
    depth = 0.002
    assert hc.sphere_force(0.0, RADIUS - depth, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0, 0.0, RADIUS, prm, out)
    return out


def test_simbodys_friction_of_a_sphere_leaving_the_ground_fast_pushes_its_slip_on():
    """Simbody's HuntCrossleyForce (OpenSim's; scone-py's default, friction_normal_force = hunt_crossley) applies no
    normal force where f = fH (1 + 1.5 c v) < 0, but its friction is mu f all the same: along the slip, a negative
    damper. Here f = fH (1 - 1.5) = -fH / 2 and the slip is past the transition velocity, so the friction is
    (mu_d + 2 (mu_s - mu_d) / (1 + r^2)) fH / 2 along +x."""
    out = _rising_sphere(clamped=False)
    prm = row("explicit")
    k = prm[hc.EFFECTIVE_STIFFNESS]
    f_hertz = (4.0 / 3.0) * k * 0.002 * np.sqrt(RADIUS * k * 0.002)
    r = 0.5 / PARAMS[5]
    mu = PARAMS[3] + 2.0 * (PARAMS[2] - PARAMS[3]) / (1.0 + r * r) + PARAMS[4] * 0.5
    assert out[1] == 0.0  # no normal force
    assert out[0] == pytest.approx(mu * f_hertz / 2, rel=1e-12) and out[0] > 0.0  # along the slip (+x)


def test_the_clamped_normal_force_gives_no_friction_without_a_normal_force():
    out = _rising_sphere(clamped=True)
    assert out[1] == 0.0 and out[0] == 0.0 and out[2] == 0.0

"""Device laws against the seeds' equations, with the table values typed in here from the seeds.

Angles in degrees and velocities in degrees per second (docs/devices.md gives the reading of seed 000's units);
moments in N m, positive in the coordinate's positive (dorsiflexion) direction.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from scone_py.analysis.device_curve import device_curve
from scone_py.devices import laws

ANGLES = np.arange(-30.0, 30.5, 2.5)  # deg
VELOCITIES = np.array([-200, -120, -30, -5.0001, -5, -4, -1, 0, 1, 4, 5, 5.0001, 30, 120, 200.0])  # deg/s
DEG = math.pi / 180


def kernel_moment(law, prm, angle_deg, velocity_deg):
    p = np.zeros(laws.N_PARAMS)
    p[:len(prm)] = prm
    return laws.joint_moment(law, angle_deg * DEG, velocity_deg * DEG, p)


# -- seed 001/003/004: linear AFO as OpenSim's CoordinateLimitForce ------------------------------------------------
def coordinate_limit_force(q, qd, upper, k_up, lower, k_low, damping, transition):
    """OpenSim's CoordinateLimitForce in degrees (stiffness N m/deg, damping N m/(deg/s)), Simbody's smooth step."""
    def step(x):
        x = min(max(x, 0.0), 1.0)
        return x ** 3 * (10 - 15 * x + 6 * x * x)
    up = step((q - upper) / transition)
    low = 1 - step((q - (lower - transition)) / transition)
    return -k_up * up * (q - upper) + k_low * low * (lower - q) - damping * (up + low) * qd


@pytest.mark.parametrize("stiffness", [0.0, 1.0, 4.09, 7.0])
def test_linear_afo_is_a_coordinate_limit_force_with_the_neutral_range_of_seed_001(stiffness):
    prm = (2.0, stiffness, -4.5, stiffness, 0.001, 0.01)  # upper, k_up, lower, k_low, damping, transition
    for a in ANGLES:
        for w in VELOCITIES:
            expected = coordinate_limit_force(a, w, *prm)
            assert kernel_moment(laws.LINEAR, prm, a, w) == pytest.approx(expected, rel=1e-9, abs=1e-9)
    # no moment inside the neutral range, -k (theta - limit) well outside it
    assert kernel_moment(laws.LINEAR, prm, -1.0, 30.0) == 0.0
    assert kernel_moment(laws.LINEAR, prm, 12.0, 0.0) == pytest.approx(-stiffness * 10.0)
    assert kernel_moment(laws.LINEAR, prm, -14.5, 0.0) == pytest.approx(stiffness * 10.0)


# -- seed 000: viscoelastic polypropylene AFO ------------------------------------------------------------------
TABLE_1 = {  # size: (a, b, c, d) for velocity < -5 deg/s, then for velocity > 5 deg/s
    "L": ((-0.0313, -0.3672, -2.2084, 0.2719), (-0.0024, -0.3071, 0.3599, 0.4143)),
    "M": ((0.0104, -0.2420, -2.0689, -0.1117), (-0.0122, -0.1485, 0.2180, 0.6583)),
    "S": ((-0.0095, -0.2348, -2.4086, 0.0227), (-0.0150, -0.1359, -1.193, -0.3672)),
}


def eq1(theta, w, a, b, c, d):
    return (-a * math.log(abs(w)) - b) * theta + c * abs(w) ** d


@pytest.mark.parametrize("size", ["S", "M", "L"])
def test_viscoelastic_afo_follows_eq_1_beyond_5_deg_per_s_and_is_continuous_inside(size):
    from scone_py.scenario.blocks.device_presets import VISCOELASTIC

    neg, pos = TABLE_1[size]
    prm = VISCOELASTIC[size] + (5.0, 0.0)
    for a in ANGLES:
        for w in VELOCITIES:
            m = kernel_moment(laws.VISCOELASTIC, prm, a, w)
            if w <= -5:
                assert m == pytest.approx(-eq1(a, w, *neg), rel=1e-12, abs=1e-12)
            elif w >= 5:
                assert m == pytest.approx(-eq1(a, w, *pos), rel=1e-12, abs=1e-12)
        # continuous at the band edges and a pure spring at rest: no moment at the neutral angle
        for edge in (-5.0, 5.0):
            inside = kernel_moment(laws.VISCOELASTIC, prm, a, edge * (1 - 1e-9))
            assert inside == pytest.approx(kernel_moment(laws.VISCOELASTIC, prm, a, edge), abs=1e-7)
    assert kernel_moment(laws.VISCOELASTIC, prm, 0.0, 0.0) == 0.0
    k_rest = 0.5 * ((-neg[0] * math.log(5) - neg[1]) + (-pos[0] * math.log(5) - pos[1]))
    assert kernel_moment(laws.VISCOELASTIC, prm, 10.0, 0.0) == pytest.approx(-10.0 * k_rest)


def test_viscoelastic_afo_size_none_applies_no_moment_anywhere():
    """size = none, the control condition of seed 000's re-optimisations: zero moment at every angle and velocity,
    inside the blend band and beyond it."""
    from scone_py.scenario.blocks.device_presets import VISCOELASTIC

    prm = VISCOELASTIC["none"] + (5.0, 0.0)
    for a in [*ANGLES, -35.0, 35.0]:
        for w in [*VELOCITIES, -300.0, 300.0]:
            assert kernel_moment(laws.VISCOELASTIC, prm, a, w) == 0.0


def test_viscoelastic_afo_torques_have_the_size_of_a_dynamometer_test():
    """Read in degrees, the large AFO resists 35 deg of deformation at 30 deg/s with about 11-13 N m (a few N m
    per 10 deg, as polypropylene AFOs measure); read in radians, the same deformation gives below 1 N m."""
    neg, pos = TABLE_1["L"]
    degrees = abs(eq1(35.0, 30.0, *pos))
    radians = abs(eq1(35 * DEG, 30 * DEG, *pos))
    assert 5.0 < degrees < 30.0 and radians < 1.0


# -- seed 002: exponential AFO ----------------------------------------------------------------------------------
TABLE_2 = {"AFO1": (2.465, 0.079, -14.045), "AFO2": (3.429, 0.094, -5.626), "AFO3": (7.351, 0.089, 6.617),
           "AFO4": (0.267, 0.119, -18.183), "AFO5": (5.566, 0.113, 11.237), "AFO6": (3.953, 0.089, 10.910)}
TABLE_3 = {"GAS_L0_10": (-1.853, 0.1081), "GAS_L0_30": (-17.13, 0.06018), "GAS_L0_50": (-79.79, 0.03721)}


@pytest.mark.parametrize("preset", list(TABLE_2) + list(TABLE_3))
def test_exponential_afo_is_eq_2_2_with_the_appendix_c_presets(preset):
    from scone_py.scenario.blocks.device_presets import EXPONENTIAL

    if preset in TABLE_2:
        c1, c2, c3 = TABLE_2[preset]
    else:  # Table 3's a_T counts plantarflexion positive: the compensating moment dorsiflexes
        c1, c2, c3 = -TABLE_3[preset][0], TABLE_3[preset][1], 0.0
    assert EXPONENTIAL[preset] == pytest.approx((c1, c2, c3))
    for a in ANGLES:
        for w in (-100.0, 0.0, 100.0):
            assert kernel_moment(laws.EXPONENTIAL, (c1, c2, c3), a, w) == pytest.approx(c1 * math.exp(c2 * (a - c3)),
                                                                                        rel=1e-12)
    assert kernel_moment(laws.EXPONENTIAL, (c1, c2, c3), 10.0, 0.0) > 0  # dorsiflexing


def test_the_plant_applies_the_same_moments_as_the_laws(write_scenario):
    """device-curve (the plant's force kernel on the compiled device table) against the laws computed here."""
    f = write_scenario("LinearAfo { stiffness = 4 lower_limit = -4.5 upper_limit = 2 }\n"
                       "ViscoelasticAfo { name = pp side = right size = S }\n"
                       "ExponentialAfo { name = neg side = left c1 = 2.465 c2 = 0.079 c3 = -14.045 }")
    angles, vels = [-20.0, -4.0, 0.0, 3.0, 15.0], [-60.0, -2.0, 0.0, 7.0, 90.0]
    pts = device_curve(f, angles, vels)
    assert {p.device for p in pts} == {"afo_l", "afo_r", "pp_r", "neg_l"}
    for p in pts:
        if p.device.startswith("afo"):
            expected = coordinate_limit_force(p.angle, p.velocity, 2.0, 4.0, -4.5, 4.0, 0.001, 0.01)
        elif p.device == "neg_l":
            expected = 2.465 * math.exp(0.079 * (p.angle + 14.045))
        elif abs(p.velocity) >= 5:
            expected = -eq1(p.angle, p.velocity, *TABLE_1["S"][p.velocity > 0])
        else:
            continue
        assert p.moment == pytest.approx(expected, rel=1e-9, abs=1e-9), p


# -- seed 002: point-to-point force ----------------------------------------------------------------------------
def _attachment_distance(pm, qpos, side="r"):
    import mujoco

    d = mujoco.MjData(pm.mj)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(pm.mj, d)
    a = d.site_xpos[mujoco.mj_name2id(pm.mj, mujoco.mjtObj.mjOBJ_SITE, f"soleus_{side}-P1")]
    b = d.site_xpos[mujoco.mj_name2id(pm.mj, mujoco.mjtObj.mjOBJ_SITE, f"soleus_{side}-P2")]
    return float(np.linalg.norm(b - a))


@pytest.mark.parametrize("length", ["distance", "fiber_length"])
def test_point_to_point_moment_is_force_times_minus_dd_dtheta(write_scenario, length):
    import mujoco

    from scone_py.devices.compile import compile_devices
    from scone_py.plant.compile import compile_model
    from scone_py.plant.plant import Plant
    from scone_py.scenario.load import load_scenario

    a, b = (0.01, 5.0) if length == "distance" else (0.2703, 139.9)  # Table 2 AFO1 for the fibre length
    f = write_scenario(f"PointToPointAfo {{ side = right a = {a} b = {b} length = {length} }}")
    block = load_scenario(f).model
    pm, init = compile_model(block)
    plant = Plant(pm, nsim=1, devices=compile_devices([block], pm))
    bare = Plant(pm, nsim=1)
    ankle = pm.joint_index("ankle_angle_r")
    adr = pm.mj.jnt_qposadr[ankle]
    soleus = pm.muscles.index("soleus_r")
    h = 1e-6
    for angle in (-20.0, 0.0, 15.0):
        q = init.qpos.copy()
        q[adr] = angle * DEG
        plant.set_state(qpos=q[None], qvel=np.zeros((1, pm.mj.nv)))
        plant.update_sensors()
        out = plant.device_out[0, 0]
        d = _attachment_distance(pm, q)
        length_used = d if length == "distance" else plant.fiber_length[0, soleus]
        force = a * math.exp(b * length_used)
        assert out[laws.OUT_FORCE] == pytest.approx(force, rel=1e-12)
        qp, qm = q.copy(), q.copy()
        qp[adr] += h
        qm[adr] -= h
        dd_dtheta = (_attachment_distance(pm, qp) - _attachment_distance(pm, qm)) / (2 * h)
        assert out[laws.OUT_MOMENT] == pytest.approx(force * -dd_dtheta, rel=1e-6)
        # the force reaches the ankle through MuJoCo: the generalised force of the device's share of xfrc_applied
        # (with the device minus without it) on the ankle dof
        bare.set_state(qpos=q[None], qvel=np.zeros((1, pm.mj.nv)))
        bare.update_sensors()
        data = mujoco.MjData(pm.mj)
        data.qpos[:] = q
        mujoco.mj_forward(pm.mj, data)
        qfrc = np.zeros(pm.mj.nv)
        for body in range(pm.mj.nbody):
            frc = plant.xfrc_applied[0, body] - bare.xfrc_applied[0, body]
            mujoco.mj_applyFT(pm.mj, data, frc[:3].copy(), frc[3:].copy(), data.xipos[body].copy(), body, qfrc)
        assert qfrc[pm.mj.jnt_dofadr[ankle]] == pytest.approx(out[laws.OUT_MOMENT], rel=1e-6, abs=1e-9)
    # a positive force is tension (OpenSim): across the soleus it plantarflexes
    assert out[laws.OUT_MOMENT] < 0


def test_the_thesis_force_on_the_attachment_distance_would_be_absurd():
    """Seed 002 Appendix C: F = a exp(b d) with d the soleus attachment distance (about 0.29 m) is ~1e20 N."""
    from scone_py.scenario.blocks.device_presets import POINT_TO_POINT

    a, b = POINT_TO_POINT["thesis"]
    assert (a, b) == (6.131e-5, 197.3)
    assert a * math.exp(b * 0.29) > 1e19
    assert a * math.exp(b * 0.06) < 100  # on a soleus fibre length of a few cm: newtons


# -- Hyfydy's joint_motor, per coordinate (the 3D model's lumbar joint) --------------------------------------------
def test_joint_motor_adds_its_input_to_the_pd_torque_and_clamps_it():
    # tau = input + k (target - q) - d qd, clamped to +-max_torque (Hyfydy manual, joint_motor), SI units
    p = np.zeros(laws.N_PARAMS)
    p[:5] = (12.0, 100.0, 20.0, 0.1, 1000.0)  # input [N m], stiffness, damping, target [rad], max torque
    assert laws.joint_moment(laws.MOTOR, 0.05, 0.5, p) == pytest.approx(12.0 + 100.0 * 0.05 - 20.0 * 0.5)
    p[0] = 5000.0
    assert laws.joint_moment(laws.MOTOR, 0.0, 0.0, p) == 1000.0
    p[0] = -5000.0
    assert laws.joint_moment(laws.MOTOR, 0.0, 0.0, p) == -1000.0

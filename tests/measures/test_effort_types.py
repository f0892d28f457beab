"""EffortMeasure types beyond Wang2012/Uchida2016: Umberger 2003 and 2010, Bhargava 2004 (scone-py extensions,
../shared/reference/metabolics.md 6.2, 6.3, 6.5), muscle stress, volume-weighted activation, mechanical work (SCONE's
EffortMeasure.cpp), each against a value computed here from the published formula."""
from __future__ import annotations

import math

import numpy as np
import pytest

from scone_py.measures.base import Inputs
from scone_py.measures.metabolics import NO_TERMS, EffortRT, bhargava2004_power, umberger_power
from scone_py.model import muscles as mus
from scone_py.scenario.load import load_scenario
from tests.conftest import scenario_text

S = 1.5  # aerobic factor


def umberger(version, u, a, lnorm, f_iso, v, f_ce, lopt, vmax, mass, r):
    A = u if u > a else (u + a) / 2
    h = 128 * (1 - r) + 25
    am = (h if lnorm <= 1 else 0.4 * h + 0.6 * h * f_iso) * A ** 0.6 * S
    a_st, a_ft = 100 / (vmax / 2.5), 153 / vmax
    a_l = 4 * a_st if version == 2003 else 0.3 * a_st
    vb = v / lopt
    sh = -(a_st * vb * r + a_ft * vb * (1 - r)) * A ** 2 * S if vb < 0 else a_l * vb * A * S
    if lnorm > 1:
        sh *= f_iso
    w = -f_ce * v / mass
    if version == 2010 and v >= 0:
        w = 0.0  # 2010: positive (shortening) work only
    if am + sh + w < 0:
        sh -= am + sh + w
    return (max(am + sh, 1.0) + w) * mass


def bhargava(u, a, lnorm, f_iso, v, f_ce, fmax, mass, r):
    x = math.pi * u / 2
    act = mass * (40 * r * math.sin(x) + 133 * (1 - r) * (1 - math.cos(x)))
    g = 0.5 if lnorm < 0.5 else lnorm if lnorm < 1 else (-2 * lnorm + 3 if lnorm < 1.5 else 0.0)
    main = mass * g * (74 * r * math.sin(x) + 111 * (1 - r) * (1 - math.cos(x)))
    alpha = 0.16 * a * f_iso * fmax + 0.18 * f_ce if v < 0 else 0.157 * f_ce
    sh = -alpha * v
    w = -f_ce * v
    if act + main + sh + w < 0:
        sh -= act + main + sh + w
    return max(act + main + sh, mass) + w


# muscle states: shortening, lengthening, isometric, low and high excitation, long and short fibres
STATES = [  # u, a, l_norm, f_iso, v [m/s], F_CE [N]
    (0.05, 0.1, 0.9, 0.95, -0.3, 300.0),
    (0.9, 0.6, 1.2, 0.7, -0.05, 2500.0),
    (0.3, 0.3, 1.0, 1.0, 0.0, 900.0),
    (0.6, 0.8, 1.3, 0.5, 0.4, 1800.0),
    (0.01, 0.01, 0.7, 0.6, 0.02, 5.0),
    (1.0, 1.0, 0.95, 0.99, -0.9, 4000.0),
]


def arrays():
    cols = np.array(STATES).T[:, None, :]  # each (1 simulation, n muscles)
    return [np.ascontiguousarray(c) for c in cols]


@pytest.mark.parametrize("version", [2003, 2010])
def test_umberger_models(version):
    u, a, ln, fl, v, f = arrays()
    n = u.shape[1]
    lopt, vmax, mass = np.full((1, n), 0.08), np.full((1, n), 10.0), np.full((1, n), 0.7)
    r = np.linspace(0.3, 0.8, n)
    got = umberger_power(u, a, ln, fl, v, f, lopt, vmax, mass, r, 1.2 * 75, version, NO_TERMS)[0]
    expected = 1.2 * 75 + sum(umberger(version, *STATES[i], 0.08, 10.0, 0.7, r[i]) for i in range(n))
    assert got == pytest.approx(expected, rel=1e-12)


def test_umberger_2010_drops_negative_work_and_most_lengthening_heat():
    """A lengthening muscle (v > 0): 2003 books its negative work and 4 alpha_ST of lengthening heat, 2010 neither
    the work nor more than 0.3 alpha_ST of heat."""
    state = STATES[3]
    e2003, e2010 = (umberger(v, *state, 0.08, 10.0, 0.7, 0.5) for v in (2003, 2010))
    u, a, ln, fl, v, f = (np.array([[x]]) for x in state)
    one = (np.array([[0.08]]), np.array([[10.0]]), np.array([[0.7]]), np.array([0.5]), 0.0)
    assert umberger_power(u, a, ln, fl, v, f, *one, 2003, NO_TERMS)[0] == pytest.approx(e2003)
    assert umberger_power(u, a, ln, fl, v, f, *one, 2010, NO_TERMS)[0] == pytest.approx(e2010)
    assert e2003 != e2010


def test_bhargava2004():
    u, a, ln, fl, v, f = arrays()
    n = u.shape[1]
    fmax, mass = np.full((1, n), 4500.0), np.full((1, n), 1.1)
    r = np.linspace(0.3, 0.8, n)
    got = bhargava2004_power(u, a, ln, fl, v, f, fmax, mass, r, 1.2 * 75, NO_TERMS)[0]
    expected = 1.2 * 75 + sum(bhargava(*STATES[i], 4500.0, 1.1, r[i]) for i in range(n))
    assert got == pytest.approx(expected, rel=1e-12)


def effort(tiny, text, params, muscles, inputs0):
    comp = load_scenario(tiny(scenario_text(measure=text))).optimizer.children[0].children[1]
    return EffortRT(comp, 1, inputs0, params, muscles, 70.0)


def one_step_inputs(force=(1000.0, 500.0), activation=(0.2, 0.6), moment=None, vel=None):
    out = np.zeros((1, 2, mus.N_OUT))
    out[0, :, mus.OUT_TENDON_FORCE] = force
    return Inputs(0.1, np.zeros((1, 3)), np.zeros((1, 2)), np.zeros((1, 2, 3)), np.zeros((1, 3)),
                     np.zeros((1, 3)) if vel is None else np.array([vel]), np.zeros((1, 3)), np.zeros((1, 3)),
                     np.zeros((1, 2)), np.array([activation]), out,
                     muscle_moment=None if moment is None else np.array([moment]))


PARAMS = np.array([[[2000.0, 0.1, 0.2, 0.0, 10.0, 0.01], [1000.0, 0.05, 0.2, 0.0, 10.0, 0.01]]])


def test_muscle_stress_and_volume_weighted_activation(tiny):
    x = one_step_inputs()
    pcsa = PARAMS[0, :, mus.FMAX] / 0.25e6  # SCONE: PCSA = Fmax / specific tension
    sq = effort(tiny, "EffortMeasure { measure_type = SquaredMuscleStress }", PARAMS, ["a", "b"], x)
    assert sq.effort(x)[0] == pytest.approx((1000 / pcsa[0]) ** 2 + (500 / pcsa[1]) ** 2)
    cu = effort(tiny, "EffortMeasure { measure_type = CubedMuscleStress }", PARAMS, ["a", "b"], x)
    assert cu.effort(x)[0] == pytest.approx((1000 / pcsa[0]) ** 3 + (500 / pcsa[1]) ** 3)
    vol = pcsa * PARAMS[0, :, mus.LOPT]
    w = effort(tiny, "EffortMeasure { measure_type = SquaredMuscleActivation use_muscle_volume_weighting = 1 }",
               PARAMS, ["a", "b"], x)
    assert w.effort(x)[0] == pytest.approx((vol[0] * 0.2 ** 2 + vol[1] * 0.6 ** 2) / vol.sum())


@pytest.mark.parametrize("spelling", ["MechnicalWork", "MechanicalWork"])
def test_mechanical_work_is_muscle_moment_times_velocity(tiny, spelling):
    x = one_step_inputs(moment=(0.0, 40.0, -10.0), vel=(1.0, 2.0, 3.0))
    e = effort(tiny, f"EffortMeasure {{ measure_type = {spelling} order = 2 }}", PARAMS, ["a", "b"], x)
    assert e.effort(x)[0] == pytest.approx((40 * 2) ** 2 + (10 * 3) ** 2)


def test_plant_muscle_moment_equals_mujoco_actuator_force():
    """The muscles' generalised force from the tendon Jacobians equals MuJoCo's own qfrc_actuator for the same
    tendon forces."""
    import mujoco

    from scone_py.model.mjcf import load_mjcf
    from scone_py.plant.plant import Plant
    from tests.conftest import REPO

    pm = load_mjcf(REPO / "scenarios" / "models" / "H0918v3.xml")
    plant = Plant(pm, nsim=2)
    rng = np.random.default_rng(3)
    q = np.tile(pm.mj.qpos0, (2, 1))
    q[:, 3:] += rng.uniform(-0.4, 0.4, (2, pm.mj.nq - 3))
    plant.set_state(qpos=q, qvel=np.zeros((2, pm.mj.nv)), activation=np.full((2, plant.n_muscles), 0.3))
    plant.update_sensors()
    got = plant.muscle_moment()
    for s in range(2):
        d = mujoco.MjData(pm.mj)
        d.qpos[:] = q[s]
        d.ctrl[:plant.n_muscles] = plant.tendon_force[s]
        mujoco.mj_forward(pm.mj, d)
        assert np.abs(plant.tendon_force[s]).max() > 10
        assert got[s] == pytest.approx(d.qfrc_actuator, rel=1e-9, abs=1e-9)


def test_volume_weighting_and_average_per_muscle_exclude_each_other(tiny):
    from scone_py.core.errors import SconeError

    with pytest.raises(SconeError, match="cannot use both"):
        effort(tiny, "EffortMeasure { measure_type = MuscleActivation use_muscle_volume_weighting = 1 "
                     "use_average_per_muscle = 1 }", PARAMS, ["a", "b"], one_step_inputs())


@pytest.mark.parametrize("kind", ["MechnicalWork", "Umberger2003", "Umberger2010", "Bhargava2004",
                                  "SquaredMuscleStress", "MotorTorque"])
def test_effort_types_run_in_a_scenario(tmp_path, kind):
    import scone_py
    from tests.devices.conftest import PAR, scenario_with_measure

    f = scenario_with_measure(tmp_path, f"CompositeMeasure {{ EffortMeasure {{ name = E measure_type = {kind} }} }}",
                              duration=0.2)
    ev = scone_py.evaluate(f, par=PAR)
    raw = ev.measures["CompositeMeasure"]["children"]["E"]["raw"]
    assert ev.error is None
    if kind == "MotorTorque":
        assert raw == 0.0  # the models have no motors
        return
    # the time average of the same quantity computed from the recorded 100 Hz channels (the measure samples every
    # 5 ms control step): metabolic_power (this EffortMeasure's model), sum |muscle moment x velocity| over the
    # coordinates, sum (F / PCSA)^2 = (0.25e6 force_norm)^2; measured 0.1-0.8 % apart
    ch = ev.channels
    t = ch["time"]
    m = t >= 0.005  # the measure's first sample is at t = dt
    if kind == "MechnicalWork":
        dofs = [k[:-len(".muscle_moment")] for k in ch if k.endswith(".muscle_moment")]
        y = sum(np.abs(ch[d + ".muscle_moment"] * ch[d + "_u"]) for d in dofs)
    elif kind == "SquaredMuscleStress":
        muscles = [k[:-len(".force_norm")] for k in ch if k.endswith(".force_norm")]
        y = sum((0.25e6 * ch[x + ".force_norm"]) ** 2 for x in muscles)
    else:
        y = ch["metabolic_power"]
    expected = np.trapezoid(y[m], t[m]) / (t[m][-1] - t[m][0])
    assert raw == pytest.approx(expected, rel=0.02)


@pytest.mark.parametrize("kind", ["Wang2012", "Uchida2016", "Umberger2003", "Umberger2010", "Bhargava2004"])
def test_each_muscles_metabolic_power_is_its_term_of_the_sum(tiny, kind):
    """muscle_power (the .sto's <muscle>.metabolic_power) in one kernel call: each muscle's value is bit for bit
    what the kernel gives for that muscle alone, and with the basal rate they sum to the effort."""
    out = np.zeros((1, 2, mus.N_OUT))
    out[0, :, mus.OUT_TENDON_FORCE] = (1000.0, 500.0)
    out[0, :, mus.OUT_ACTIVE_FORCE] = (800.0, 450.0)
    out[0, :, mus.OUT_FIBER_VELOCITY] = (-0.3, 0.2)  # one shortening, one lengthening [m/s]
    out[0, :, mus.OUT_NORM_LENGTH] = (0.9, 1.2)
    out[0, :, mus.OUT_FL] = (0.95, 0.7)
    x = Inputs(0.1, np.zeros((1, 3)), np.zeros((1, 2)), np.zeros((1, 2, 3)), np.zeros((1, 3)), np.zeros((1, 3)),
               np.zeros((1, 3)), np.zeros((1, 3)), np.array([[0.5, 0.1]]), np.array([[0.4, 0.2]]), out)
    e = effort(tiny, f"EffortMeasure {{ measure_type = {kind} }}", PARAMS, ["a", "b"], x)
    power = e.muscle_power(x)
    alone = [e._metabolic(x, slice(j, j + 1), 0.0)[0] for j in range(2)]
    assert power.shape == (1, 2) and power[0].tolist() == alone
    assert alone[0] > 0 and alone[0] != alone[1]  # the shortening muscle costs; the lengthening one may not
    assert power.sum() + e.basal == pytest.approx(e.effort(x)[0], rel=1e-12)

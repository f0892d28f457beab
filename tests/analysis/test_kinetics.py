"""Inverse dynamics, Whittle phases, joint work, muscle energetics and features of a recording.

The inverse-dynamics acceptance (issue 10): the moments recomputed from the recorded positions, velocities,
accelerations and ground reaction forces match what muscles, devices and limit forces applied, within 2 % of their
peak (RMS over the strides, 20 ms around each contact event left out).
"""
from __future__ import annotations

import numpy as np
import pytest

import scone_py
from scone_py.analysis.gait import legs_of, strides
from scone_py.analysis.inverse_dynamics import applied_moments, contact_events, joint_moments, model_info
from scone_py.analysis.kinetics import (
    cost_of_transport,
    induced_accelerations,
    joint_summary,
    muscle_summary,
    with_inverse_dynamics,
)
from scone_py.analysis.phases import PHASES, phase_integrals, stride_phases
from scone_py.core.errors import SconeError
from tests.conftest import REPO

GAIT = REPO / "scenarios" / "gait" / "H0918v3_RS2.scone"
GAIT_PAR = REPO / "scenarios" / "gait" / "init" / "H0918v3_RS2.par"
STUDIES = REPO / "scenarios" / "studies"


@pytest.fixture(scope="module")
def gait():
    """The shipped RS2 gait, 12 s (10 analysed strides per leg after the first two)."""
    ev = scone_py.evaluate(GAIT, par=GAIT_PAR, overrides=["CmaOptimizer.SimulationObjective.max_duration=12"])
    info = model_info(GAIT)
    return ev, info, with_inverse_dynamics(info, ev.channels)


def id_errors(info, channels, whole=False):
    """Per joint coordinate: RMS of (inverse dynamics - applied) over the strides (all of them; ``whole``: the whole
    recording) away from contact events, and the applied moment's peak; plus the largest root residual."""
    tau, applied = joint_moments(info, channels), applied_moments(channels)
    t = np.asarray(channels["time"])
    keep = np.full(t.size, whole)
    for leg in ("leg0_l", "leg1_r") if not whole else ():
        for a, b in strides(channels, leg, drop=0):
            keep[a:b + 1] = True
    for e in contact_events(channels):
        keep &= np.abs(t - e) > 0.02
    assert keep.sum() > 100
    errors = {d: (float(np.sqrt(np.mean((tau[d] - m)[keep] ** 2))), float(np.abs(m).max()))
              for d, m in applied.items()}
    residual = max(float(np.abs(tau[d]).max()) for d in tau if d not in applied)
    return errors, residual


def test_inverse_dynamics_recovers_the_applied_joint_moments_of_the_gait(gait):
    ev, info, _ = gait
    errors, residual = id_errors(info, ev.channels)
    assert set(errors) == {f"{j}_{s}" for j in ("hip_flexion", "knee_angle", "ankle_angle") for s in "rl"}
    for dof, (rms, peak) in errors.items():
        assert peak > 20.0, dof  # a real moment to compare against
        assert rms < 0.02 * peak, (dof, rms, peak)
    # the pelvis has no actuator: its residual is what the recorded forces leave unexplained
    assert residual < 1e-6 * 74.5 * 9.81


P2P = "CmaOptimizer.SimulationObjective.ModelMuJoCo.PointToPointAfo"


@pytest.mark.parametrize("scenario, par, overrides", [
    ("afo_stiffness_pf_weakness/previous/pf_weakness_afo_v1.scone",
     "afo_stiffness_pf_weakness/previous/pf_weakness_afo_v1.par", []),
    # the thesis preset pulls with well under 1 N; a constant 50 N tension (b = 0) makes it count
    ("equinus_negative_stiffness_afo/afo_point_to_point.scone", "equinus_negative_stiffness_afo/init/unimpaired.par",
     [f"{P2P}.a=50", f"{P2P}.b=0"]),
])
def test_inverse_dynamics_includes_the_devices_and_limit_forces(scenario, par, overrides):
    """With an ankle spring (linear AFO, knee limit forces) and with a point-to-point AFO acting between two points
    of the shank and foot, the device moment channels account for what the devices applied."""
    sc = STUDIES / scenario
    ev = scone_py.evaluate(sc, par=STUDIES / par,
                           overrides=["CmaOptimizer.SimulationObjective.max_duration=3", *overrides])
    ch = ev.channels
    assert np.abs(ch["ankle_angle_r.device_moment"]).max() > 1.0
    errors, residual = id_errors(model_info(sc, overrides), ch, whole=True)
    for dof, (rms, peak) in errors.items():
        assert rms < 0.02 * peak, (dof, rms, peak)
    assert residual < 1e-3


def test_phases_follow_the_contralateral_events_of_a_synthetic_gait():
    """Stance 60 %, the other leg half a stride later: opposite toe off at 10 %, opposite initial contact at 50 %,
    toe off at 60 %; heel rise halfway through single support (30 %)."""
    t = np.round(np.arange(0, 12.0001, 0.01), 10)
    ch = {"time": t, "com_x": 1.2 * t}
    for leg, shift in (("leg0_l", 0.0), ("leg1_r", 0.5)):
        ch[f"{leg}.grf_norm_y"] = np.where(np.round((t + shift) % 1.0, 6) < 0.595, 1.0, 0.0)  # 0.00-0.59 loaded
    rows = [b for _, b in stride_phases(ch, "leg1_r") if b is not None]
    assert len(rows) >= 8
    for b in rows:
        pct = [round(100 * (t[k] - t[b[0]]) / (t[b[-1]] - t[b[0]])) for k in b]
        assert pct == [0, 10, 30, 50, 60, 100]
    # a single leg has no contralateral events: no phases
    single = {k: v for k, v in ch.items() if not k.startswith("leg0_l")}
    assert all(b is None for _, b in stride_phases(single, "leg1_r"))


def test_phase_integrals_of_a_known_signal():
    """y = sin(2 pi t) over one second in phases of 0.1, 0.2, 0.2, 0.1, 0.4 s: positive part over [0, 0.5] is
    1/pi, negative part over [0.5, 1] is -1/pi."""
    t = np.linspace(0, 1, 1001)
    y = np.sin(2 * np.pi * t)
    bounds = [0, 100, 300, 500, 600, 1000]
    w = phase_integrals(t, y, bounds)
    assert sum(v[0] for v in w.values()) == pytest.approx(1 / np.pi, rel=1e-5)
    assert sum(v[1] for v in w.values()) == pytest.approx(-1 / np.pi, rel=1e-5)
    assert w["loading_response"][0] == pytest.approx((1 - np.cos(0.2 * np.pi)) / (2 * np.pi), rel=1e-4)
    assert w["swing"] == (0.0, pytest.approx((np.cos(2 * np.pi) - np.cos(1.2 * np.pi)) / -(2 * np.pi), rel=1e-4))


def test_joint_work_per_phase_sums_to_the_integral_of_joint_power(gait):
    ev, info, ch = gait
    t = ch["time"]
    joints = joint_summary(info, ch)
    for dof, j in joints.items():
        power = ch[f"{dof}.id_power"]
        leg = "leg1_r" if dof.endswith("_r") else "leg0_l"
        per_stride = []
        for (a, b), bounds in stride_phases(ch, leg):
            assert bounds is not None  # every stride of the gait has all Whittle events
            w = phase_integrals(t, power, bounds)
            total = sum(p + n for p, n in w.values())
            assert total == pytest.approx(np.trapezoid(power[a:b + 1], t[a:b + 1]), abs=1e-9)
            per_stride.append(total)
        assert j["net_work_per_stride"] == pytest.approx(np.median(per_stride))
        assert set(j["work_per_phase"]) == set(PHASES)
    # the ankle of this gait does net positive work per stride (push-off), the knee absorbs (measured 2026-12-13:
    # ankle +11.5 J, knee -29 J, hip +21 J)
    assert joints["ankle_angle_r"]["net_work_per_stride"] > 0 > joints["knee_angle_r"]["net_work_per_stride"]


def test_muscle_metabolic_power_adds_up_to_the_effort_measure(gait):
    """Per-muscle channels plus the basal rate give the total channel; over the whole simulation the total per kg
    and metre is the scenario's Wang2012 cost-of-transport term (the measure integrates at the 200 Hz control rate,
    the recording at 100 Hz)."""
    ev, info, ch = gait
    muscles = [k for k in ch if k.endswith(".metabolic_power")]
    assert len(muscles) == 18
    basal = 1.51 * info.mass  # Wang2012
    total = sum(np.asarray(ch[k]) for k in muscles) + basal
    np.testing.assert_allclose(total, ch["metabolic_power"], rtol=1e-12)
    cot = np.trapezoid(ch["metabolic_power"], ch["time"]) / (info.mass * ev.distance)
    effort = ev.measures["CompositeMeasure"]["children"]["Effort"]["raw"]
    assert cot == pytest.approx(effort, rel=5e-3)
    m = muscle_summary(info, ch)
    assert set(m) == set(info.muscles)
    for name, s in m.items():
        assert sum(s["energy_per_phase"].values()) == pytest.approx(s["energy_per_stride"], rel=0.15), name
        assert 0 < s["net_excitation"] < 1.2  # seconds of full excitation per ~1.1 s stride
    assert cost_of_transport(info, ch) == pytest.approx(effort, rel=0.05)


def test_net_cost_of_transport_is_the_gross_one_less_the_basal_rate(gait):
    """Over the analysed strides (the first two of each leg dropped) the gross and net (muscles only) costs of
    transport differ by Wang2012's basal rate, 1.51 W/kg (SCONE's EffortMeasure), times the time per distance."""
    ev, info, ch = gait
    spans = [s for leg in legs_of(ch) for s in strides(ch, leg)]
    a, b = min(s[0] for s in spans), max(s[1] for s in spans)
    t, x = np.asarray(ch["time"]), np.asarray(ch["com_x"])
    gross, net = cost_of_transport(info, ch), cost_of_transport(info, ch, net=True)
    assert gross - net == pytest.approx(1.51 * (t[b] - t[a]) / (x[b] - x[a]), rel=1e-9)
    assert 0.5 * gross < net < gross


def test_each_muscles_share_of_the_cost_of_transport_adds_up_to_the_net_cost(gait):
    """muscle_summary's per-muscle cost of transport (seed 001's Figure 3.6: each muscle's metabolic energy over the
    analysed strides per kg and metre) sums to the net cost of transport, every share positive."""
    _, info, ch = gait
    shares = {m: s["cost_of_transport"] for m, s in muscle_summary(info, ch).items()}
    assert len(shares) == 18 and all(v > 0 for v in shares.values())
    assert sum(shares.values()) == pytest.approx(cost_of_transport(info, ch, net=True), rel=1e-12)


def test_induced_acceleration_of_the_soleus_plantarflexes_the_ankle(gait):
    ev, info, ch = gait
    ia = induced_accelerations(info, ch, ["soleus_r"])["soleus_r"]
    ankle = np.asarray(ia["ankle_angle_r"])
    force = np.mean([np.interp(np.linspace(t0, t1, 101), ch["time"], ch["soleus_r.force"])
                     for t0, t1 in [(ch["time"][a], ch["time"][b]) for a, b in strides(ch, "leg1_r")]], axis=0)
    loaded = force > 0.3 * force.max()
    assert loaded.any() and (ankle[loaded] < 0).all()  # plantarflexion is negative ankle_angle
    with pytest.raises(SconeError, match="no muscle"):
        induced_accelerations(info, ch, ["no_such_muscle"])


def test_induced_acceleration_of_an_orthosis_follows_its_moment(tmp_path):
    """The right ankle's M orthosis (seed 000's ViscoelasticAfo): its induced ankle acceleration M(q)^-1 T, T its
    recorded moment on ankle_angle_r alone, has the sign of the stride-mean moment wherever that is clearly
    non-zero (the ankle's diagonal entry of M^-1 is positive). The device's coordinate is found from its
    device_moment channel (before 2026-12-21 the channel name's own underscore hid it: 'afo_r' was refused)."""
    from tests.devices.conftest import PAR, scenario_with

    f = scenario_with(tmp_path, "ViscoelasticAfo { name = afo side = right size = M }", duration=6.0)
    ev = scone_py.evaluate(f, par=PAR)
    ia = induced_accelerations(model_info(f), ev.channels, ["afo_r"])["afo_r"]
    ankle = np.asarray(ia["ankle_angle_r"])
    t = ev.channels["time"]
    m = np.mean([np.interp(np.linspace(t[a], t[b], 101), t, ev.channels["afo_r.moment"])
                 for a, b in strides(ev.channels, "leg1_r")], axis=0)
    clear = np.abs(m) > 0.2 * np.abs(m).max()
    assert clear.sum() > 10 and np.all(np.sign(ankle[clear]) == np.sign(m[clear]))


def test_inverse_dynamics_recovers_the_applied_knee_moment_of_a_spline_knee_gait():
    """Seed 002's thesis model (Human0914: each knee's tibia translates along quartic fits of splines of the knee
    angle, joints coupled to it): SCONE 1.x's gait for 4 s; the inverse dynamics' moment about each knee coordinate
    (the coupled slides' share projected onto it) recovers the applied one, whose recorded muscle moment includes
    that share too, within 0.5 % RMS of its peak away from contact events (the hinge's own part alone, as recorded
    before 2026-12-25, is 6.2-6.7 N m RMS off, 7 % of the peak)."""
    study = STUDIES / "equinus_negative_stiffness_afo"
    scenario = study / "unimpaired_f0914.scone"
    ev = scone_py.evaluate(scenario, par=study / "init" / "f0914_gait10.par",
                           overrides=["CmaOptimizer.SimulationObjective.max_duration=4"])
    info = model_info(scenario)
    tau, applied = joint_moments(info, ev.channels), applied_moments(ev.channels)
    t = np.asarray(ev.channels["time"])
    keep = t > 0.5
    for e in contact_events(ev.channels):
        keep &= np.abs(t - e) > 0.02
    for dof in ("knee_angle_r", "knee_angle_l"):
        rms = float(np.sqrt(np.mean((tau[dof] - applied[dof])[keep] ** 2)))
        peak = float(np.abs(applied[dof]).max())
        assert peak > 20.0 and rms < 0.005 * peak, (dof, rms, peak)

"""HeightMeasure (SCONE's HeightMeasure.cpp) on scripted centre-of-mass trajectories, and the centre-of-mass
velocity it reads."""
from __future__ import annotations

import numpy as np
import pytest

from scone_py.measures.base import Inputs
from scone_py.measures.gait import HeightRT, JumpRT
from scone_py.model import muscles as mus
from scone_py.scenario.load import load_scenario
from tests.conftest import scenario_text


def x(t, y, vy):
    return Inputs(t, np.array([[0.0, y, 0.0]]), np.zeros((1, 2)), np.zeros((1, 2, 3)), np.zeros((1, 3)),
                     np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 2)), np.zeros((1, 2)),
                     np.zeros((1, 2, mus.N_OUT)), com_velocity=np.array([[0.0, vy, 0.0]]))


def height(tiny, keys=""):
    comp = load_scenario(tiny(scenario_text(measure=f"HeightMeasure {{ {keys} }}"))).optimizer.children[0].children[1]
    return HeightRT(comp, 1, x(0.0, 1.0, 0.0))


def run(m, samples):
    running = np.array([True])
    for t, y, vy in samples:
        if m.update(x(t, y, vy), running)[0]:
            return t
    return None


def test_a_jump_scores_the_height_gained_at_its_peak(tiny):
    m = height(tiny)
    # counter-movement down to 0.95 m, push-off up to 1.2 m, and the first falling sample at 1.19 m ends it
    ended = run(m, [(0.01, 1.0, 0.0), (0.1, 0.97, -0.2), (0.2, 0.95, -0.1), (0.3, 1.05, 0.6), (0.4, 1.2, 0.2),
                    (0.5, 1.19, -0.1), (0.6, 1.0, -1.0)])
    assert ended == 0.5
    # lo = max(initial - max_admitted_counter_height (0), lowest 0.95) = 1.0; hi = the latest sample (peak)
    assert m.raw(np.array([0.5]), 2.0)[0] == pytest.approx(100 * (1.19 - 1.0))


def test_counter_movement_allowance_and_the_highest_sample(tiny):
    m = height(tiny, "terminate_on_peak = 0 max_admitted_counter_height = 0.03")
    assert run(m, [(0.01, 1.0, 0.0), (0.1, 0.95, -0.2), (0.3, 1.05, 0.6), (0.4, 1.2, 0.2), (0.5, 1.1, -0.5)]) is None
    # lo = max(1.0 - 0.03, 0.95) = 0.97; hi = highest 1.2
    assert m.raw(np.array([0.5]), 2.0)[0] == pytest.approx(100 * (1.2 - 0.97))


def test_no_movement_scores_as_a_fall_and_a_fall_terminates(tiny):
    m = height(tiny)
    assert run(m, [(0.01, 1.0, 0.0), (0.1, 1.0, 0.0), (0.2, 1.0, 0.01)]) is None
    assert m.raw(np.array([0.2]), 2.0)[0] == pytest.approx(100 * (0.5 - 1) * 1.0)
    m = height(tiny)
    assert run(m, [(0.01, 1.0, 0.0), (0.1, 0.6, -1.0), (0.2, 0.45, -1.0)]) == 0.2  # below 0.5 x the first sample


def test_require_downward_movement_ends_an_early_rise(tiny):
    m = height(tiny, "require_downward_movement = 1")
    assert run(m, [(0.01, 1.0, 0.0), (0.1, 1.01, 0.2)]) == 0.1


def test_centre_of_mass_velocity_matches_its_change():
    import tempfile
    from pathlib import Path

    import scone_py
    from scone_py.scenario.init import par_point
    from scone_py.simulation.batch import BatchSimulation
    from tests.devices.conftest import PAR, scenario_with

    f = scenario_with(Path(tempfile.mkdtemp()), "", duration=0.2)
    sc = scone_py.load(f)
    point = par_point(sc.params, PAR)
    sim = BatchSimulation(f, [point])
    sim.run(0.1)
    pl = sim.plant
    v = sim.com_velocity()[0]
    c0 = sim.subtree_com[0, sim.root_body].copy()
    pl.step(1)
    c1 = sim.subtree_com[0, sim.root_body].copy()
    v1 = sim.com_velocity()[0]
    # semi-implicit Euler moves the coordinates with the new velocities; the centre of mass of rotating segments
    # moves with them to first order: (c1 - c0) / dt equals the velocity after the step within 0.2 %
    assert (c1 - c0) / pl.dt == pytest.approx(v1, rel=2e-3, abs=5e-4)
    assert np.abs(v[0]) > 0.5  # it walks forward


@pytest.mark.parametrize("body", ["", "pelvis"])
def test_height_measure_runs_in_a_scenario(tmp_path, body):
    """The first 0.3 s of the shipped gait raise the centre of mass by about 2.5 cm: the measure, on the model's
    centre of mass or on the pelvis, scores that rise (highest minus the higher of the initial and lowest height)."""
    import scone_py
    from tests.devices.conftest import PAR, scenario_with_measure

    key = f"target_body = {body}" if body else ""
    f = scenario_with_measure(tmp_path, f"CompositeMeasure {{ HeightMeasure {{ name = H minimize = 0 "
                                        f"terminate_on_peak = 0 {key} }} }}")
    ev = scone_py.evaluate(f, par=PAR)
    raw = ev.measures["CompositeMeasure"]["children"]["H"]["raw"]
    assert ev.error is None
    if not body:
        y = ev.channels["com_y"]  # recorded at 100 Hz; the measure samples every 5 ms control step
        assert raw == pytest.approx(100 * (y.max() - max(y[0], y[1:].min())), abs=0.1)
    else:  # the pelvis's centre of mass: pelvis_ty plus its COM offset turned by pelvis_tilt (planar model)
        mj = scone_py.api.plant_model(f)
        com_x, com_y = mj.body("pelvis").ipos[:2]
        tilt = ev.channels["pelvis_tilt"]
        y = ev.channels["pelvis_ty"] + mj.body("pelvis").pos[1] + np.sin(tilt) * com_x + np.cos(tilt) * com_y
        # 100 Hz channels against 5 ms samples: measured 4.68 against 4.60 cm
        assert raw == pytest.approx(100 * (y.max() - max(y[0], y[1:].min())), abs=0.15)


def jx(t, y, vy, load):
    out = x(t, y, vy)
    out.leg_load = np.array([[load, load]])
    return out


def jump(tiny, keys=""):
    comp = load_scenario(tiny(scenario_text(measure=f"JumpMeasure {{ {keys} }}"))).optimizer.children[0].children[1]
    assert comp.values["minimize"] is False  # SCONE: jumps are maximised by default
    return JumpRT(comp, 1, jx(0.0, 1.0, 0.0, 0.5))


def run_jump(m, samples):
    running = np.array([True])
    for t, y, vy, load in samples:
        if m.update(jx(t, y, vy, load), running)[0]:
            return t
    return None


# prepare (crouch), push off after prepare_time, leave the ground at 1.1 m, peak at 1.3 m
JUMP = [(0.1, 0.95, -0.3, 0.6), (0.2, 0.9, 0.0, 0.8), (0.25, 0.95, 1.5, 1.5), (0.3, 1.1, 2.0, 0.0),
        (0.4, 1.25, 0.8, 0.0), (0.45, 1.3, 0.1, 0.0), (0.5, 1.29, -0.3, 0.0), (0.7, 1.0, -2.0, 0.0),
        (0.8, 0.95, -1, 1.0)]


def test_high_jump_scores_the_peak_in_cm(tiny):
    m = jump(tiny)
    assert run_jump(m, JUMP) == 0.5  # terminate_on_peak: the first falling sample in flight
    # highest point 1.3 m; no early rise (the COM was at 0.9 m when the takeoff began)
    assert m.raw(np.array([0.5]), 2.0)[0] == pytest.approx(100 * 1.3)


def test_the_jump_result_is_one_number_per_simulation_with_its_result_offset(tiny):
    """JumpMeasure's offset is a point on the body (a vector); the measure's own result_offset is a separate key
    (SCONE's Measure::result_offset): the weighted result is 130 + 2 for the one simulation, not a vector (SCONE's
    Tutorial 2c failed here when the point overwrote the result offset)."""
    m = jump(tiny, "offset = [0.1 0.2 0] result_offset = 2")
    run_jump(m, JUMP)
    w = m.weighted(np.array([0.5]), 2.0)
    assert np.shape(w) == (1,) and w[0] == pytest.approx(100 * 1.3 + 2)


def test_high_jump_through_landing_and_recovery(tiny):
    m = jump(tiny, "terminate_on_peak = 0 recover_time = 0.1")
    assert run_jump(m, JUMP + [(0.85, 0.95, 0.0, 1.0), (0.95, 0.95, 0.0, 1.0)]) == 0.95  # 0.1 s after landing
    assert m.state[0] == JumpRT.RECOVER
    assert m.raw(np.array([0.95]), 2.0)[0] == pytest.approx(130.0)


def test_an_early_rise_is_penalised_and_preparing_projects_to_1_s(tiny):
    m = jump(tiny, "prepare_time = 0.3")
    # the COM rises to 1.05 m before the takeoff may start: penalty 100 x (1.05 - 1.0)
    run_jump(m, [(0.1, 1.02, 0.2, 0.5), (0.3, 1.05, 0.5, 0.5), (0.35, 1.2, 1.0, 0.0), (0.4, 1.22, -0.1, 0.0)])
    assert m.raw(np.array([0.4]), 2.0)[0] == pytest.approx(100 * 1.22 - 100 * 0.05)
    m = jump(tiny)
    run_jump(m, [(0.1, 0.98, -0.1, 0.5)])  # still preparing: 100 (y0 + (y - y0) / t)
    assert m.raw(np.array([0.1]), 2.0)[0] == pytest.approx(100 * (1.0 + (0.98 - 1.0) / 0.1))


def lx(t, px, y, vx, vy, load, foot_x=0.0):
    out = jx(t, y, vy, load)
    out.com[0, 0], out.com_velocity[0, 0] = px, vx
    out.foot_com[0, 0, 0] = foot_x
    return out


def long_jump(tiny, keys, samples):
    comp = load_scenario(tiny(scenario_text(measure=f"JumpMeasure {{ jump_type = 2 {keys} }}"))
                         ).optimizer.children[0].children[1]
    m = JumpRT(comp, 1, lx(0.0, 0.0, 1.0, 0.0, 0.0, 0.5))
    running = np.array([True])
    for sample in samples:
        if m.update(lx(*sample), running)[0]:
            return m, sample[0]
    return m, None


# (t, com x, com y, vx, vy, load, foot x): crouch, push off at 0.25 s, fly from 0.3 s, land at 0.8 s, recover
LONG = [(0.1, 0.0, 0.95, 0.0, -0.3, 0.6), (0.25, 0.1, 0.95, 1.5, 1.5, 1.5), (0.3, 0.3, 1.1, 2.0, 1.0, 0.0),
        (0.5, 0.7, 1.15, 2.0, -0.5, 0.0), (0.8, 1.2, 0.95, 1.5, -1.0, 1.0, 1.25),
        (0.9, 1.4, 0.95, 1.2, 0.0, 1.0, 1.3), (1.0, 1.5, 0.95, 1.0, 0.0, 1.0, 1.35)]


def test_long_jump_scores_the_landing_distance_with_the_recovery_bonus(tiny):
    """SCONE's GetLongJumpResult after landing: 10 + (50 + 50 (t - landing) / recover_time) x (the least of the
    COM's ballistic landing x and the foot's rearmost x while recovering - early-jump penalty)."""
    m, ended = long_jump(tiny, "terminate_on_peak = 0 recover_time = 1", LONG)
    assert ended is None and m.state[0] == JumpRT.RECOVER
    # ballistic landing from (1.5, 0.95) at (1.0, 0): t = sqrt(2 * 0.95 / 9.81) = 0.440 s -> x = 1.940 m; the foot's
    # rearmost x while recovering (samples after the landing sample) is 1.3 m
    t_fall = np.sqrt(2 * 0.95 / 9.81)
    assert JumpRT.landing_distance(np.array([[1.5, 0.95, 0]]), np.array([[1.0, 0.0, 0]]))[0] == \
        pytest.approx(1.5 + t_fall)
    bonus = 50 + 50 * (1.0 - 0.8) / 1.0
    assert m.raw(np.array([1.0]), 2.0)[0] == pytest.approx(10 + bonus * 1.3)
    # without the recovery, the COM's landing point counts: the jump ends at the peak (vy < 0 in flight)
    m, ended = long_jump(tiny, "", LONG)
    assert ended == 0.5
    land = 0.7 + (np.sqrt(0.25 + 2 * 9.81 * 1.15) - 0.5) / 9.81 * 2.0  # falling at 0.5 m/s from 1.15 m
    assert m.raw(np.array([0.5]), 2.0)[0] == pytest.approx(10 + (50 + 50 * 0.5 / 1.0) * land)


def test_long_jump_before_the_flight(tiny):
    """Still preparing: the COM's vertical velocity at the end; taking off: its rise rate since prepare_time minus
    the early-rise penalty (rise above the initial height before the takeoff / prepare_time)."""
    m, _ = long_jump(tiny, "", LONG[:1])
    assert m.raw(np.array([0.1]), 2.0)[0] == pytest.approx(-0.3)
    m, _ = long_jump(tiny, "prepare_time = 0.2", [(0.1, 0.0, 1.02, 0.0, 0.2, 0.6), (0.2, 0.0, 1.04, 0.0, 0.3, 0.8),
                                                 (0.3, 0.1, 1.1, 1.0, 0.5, 1.0)])
    assert m.state[0] == JumpRT.TAKEOFF
    assert m.raw(np.array([0.3]), 2.0)[0] == pytest.approx((1.1 - 1.04) / (0.3 - 0.2) - 0.04 / 0.2)

"""BodyPointReflex and BodyOrientationReflex (SCONE Tutorial 3a's vestibular reflexes; SCONE's
``scone/controllers/BodyPointReflex.cpp``, ``BodyOrientationReflex.cpp`` and the sensors of ``model/Sensors.cpp``):
their outputs against the same formula evaluated from MuJoCo's state (the body point) and from the coordinates
(the orientation: a planar femur's angle is pelvis tilt plus hip flexion)."""
from __future__ import annotations

import numpy as np
import pytest

import scone_py
from scone_py.core.errors import SconeError
from scone_py.scenario.init import par_point
from scone_py.simulation.batch import BatchSimulation
from tests.conftest import REPO, SCONE

PAR = REPO / "scenarios" / "gait" / "init" / "H0918v3_RS2.par"
POINT = ("BodyPointReflex { target = tib_ant source = torso KP = 0.7 P0 = 0.3 KV = 0.2 V0 = 0.9 C0 = 0.05 "
         "offset = [ 0 0.5 0 ] direction = [ 1 0 0 ] }")
ORIENTATION = ("BodyOrientationReflex { target = soleus source = femur KP = 0.8 P0 = 0.1 KV = 0.1 C0 = 0.02 "
               "allow_neg_V = 0 }")


def walking_with(tmp_path, reflexes: str, name: str = "body.scone"):
    """The RS2 gait with an always-active ReflexController (both sides, no delay) holding ``reflexes``."""
    from tests.devices.conftest import scenario_with

    controller = (f"CompositeController {{\n<< {REPO / 'scenarios/controllers/H0918v3_RS2.scone'} >>\n"
                  f"ReflexController {{ name = Vestibular {reflexes} }}\n}}")
    return scenario_with(tmp_path, "", duration=0.6, name=name, controller=controller)


def reflex_outputs(f, steps=60):
    """Per control step: the simulation and its reflex outputs (sim._reflex_out) after control()."""
    sim = BatchSimulation(f, [par_point(scone_py.load(f).params, PAR)], copies=False)
    names = sim.controller.reflex_names
    for _ in range(steps):
        sim.step()
        yield sim, names


def test_a_body_point_reflex_feeds_back_the_points_position_and_velocity_along_its_direction(tmp_path):
    f = walking_with(tmp_path, POINT)
    assert not [n for n in scone_py.load(f).params.names() if "torso" in n]  # fixed gains: no parameters
    for sim, names in reflex_outputs(f):
        sim.control()
        out = sim._reflex_out[0]
        p, v, _ = sim.body_point("torso", np.array([0.0, 0.5, 0.0]))
        expected = 0.05 + 0.7 * (0.3 - p[0, 0]) + 0.2 * (0.9 - v[0, 0])
        for side in "rl":
            assert out[names.index(f"tib_ant_{side}-torso")] == pytest.approx(expected, abs=1e-12)


def test_a_body_orientation_reflex_feeds_back_the_bodys_angle_and_angular_velocity(tmp_path):
    f = walking_with(tmp_path, ORIENTATION)
    seen_clamped = False
    for sim, names in reflex_outputs(f):
        sim.control()
        out = sim._reflex_out[0]
        q, qd = sim.plant.qpos[0, sim.qpos_adr], sim.plant.qvel[0, sim.dof_adr]
        for side in "rl":
            j = sim.dofs.index
            angle = q[j("pelvis_tilt")] + q[j(f"hip_flexion_{side}")]
            rate = qd[j("pelvis_tilt")] + qd[j(f"hip_flexion_{side}")]
            term_v = max(0.0, 0.1 * (0.0 - rate))  # allow_neg_V = 0
            seen_clamped |= term_v == 0.0
            expected = 0.02 + 0.8 * (0.1 - angle) + term_v
            assert out[names.index(f"soleus_{side}-femur_{side}")] == pytest.approx(expected, abs=1e-9)
    assert seen_clamped


def test_a_delayed_body_point_reflex_reads_the_sensor_one_delay_back(tmp_path):
    """A 20 ms delay (4 control steps) reads the point's position 4 steps back."""
    f = walking_with(tmp_path, "BodyPointReflex { target = tib_ant source = torso KP = 1 delay = 0.02 "
                               "direction = [ 0 1 0 ] }")
    history = []
    for sim, names in reflex_outputs(f, 30):
        sim.control()
        p, _, _ = sim.body_point("torso", np.zeros(3))
        history.append(p[0, 1])
        if len(history) > 5:
            assert sim._reflex_out[0][names.index("tib_ant_r-torso")] == pytest.approx(-history[-5], abs=1e-12)


def test_acceleration_feedback_is_refused_not_approximated(tmp_path):
    f = walking_with(tmp_path, "BodyPointReflex { target = tib_ant source = torso KA = 1 direction = [ 1 0 0 ] }")
    with pytest.raises(SconeError, match="KA .* not runnable"):
        scone_py.evaluate(f, par=PAR)


def test_an_unknown_source_body_is_a_located_error(tmp_path):
    f = walking_with(tmp_path, POINT.replace("source = torso", "source = torsso"))
    with pytest.raises(SconeError) as e:
        scone_py.load(f)
    assert "no body 'torsso'" in str(e.value) and "torso" in (e.value.hint or "") and e.value.loc.line > 0


def test_tutorial_3a_names_its_parameters_as_scone_does(scone_files):
    sc = scone_py.load(SCONE / "scenarios" / "Tutorials3" / "Tutorial 3a - Balance - Hyfydy.scone")
    names = sc.params.names()
    assert "Balance.iliopsoas-torso.KP" in names and "Balance.soleus-torso.KV" in names
    assert len(names) == 36  # 9 length reflexes (KL, L0 shared: 18) and 9 vestibular ones (KP, KV: 18)


def test_a_left_orientation_sensor_is_mirrored_about_x_and_y_not_z():
    """SCONE's BodyEulerOriSensor / BodyAngularVelocitySensor (``Sensors.cpp``, ``Side.h``): the sensor's side is
    the body's, or the reflex's for a body without one; on the left the x and y angles change sign and the angular
    velocity's axis has x and y negated; the z angle (a planar model's) is never mirrored."""
    from scone_py.controllers.compile import orientation_sensor

    left_femur = orientation_sensor("femur_l", 0, (1.0, 0.0, 0.0), "r")  # a right reflex reading femur_o
    assert left_femur.scale == -1.0 and left_femur.axis == (-1.0, 0.0, 0.0)
    right_femur = orientation_sensor("femur_r", 0, (1.0, 0.0, 0.0), "l")  # a left reflex reading femur_o
    assert right_femur.scale == 1.0 and right_femur.axis == (1.0, 0.0, 0.0)
    assert orientation_sensor("torso", 1, (0.0, 1.0, 0.0), None).scale == 1.0  # no side anywhere
    torso_left = orientation_sensor("torso", 1, (0.0, 1.0, 0.0), "l")  # an unsided body takes the reflex's side
    assert torso_left.scale == -1.0 and torso_left.axis == (0.0, -1.0, 0.0)
    planar = orientation_sensor("femur_l", 2, (0.0, 0.0, 1.0), "l")
    assert planar.scale == 1.0 and planar.axis == (0.0, 0.0, 1.0)

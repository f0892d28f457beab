"""Hyfydy's compliant joints (``joint_force_pnld``: F = -k_p p - k_v v on the displacement of a joint's anchors) as
the importer's optional slide springs (ModelHyfydy ``joint_compliance``; hyfydy-doc user manual, "Joint Forces")."""
from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from scone_py.core.errors import SconeError
from scone_py.model.hfd import COMPLIANCE_JOINT, hfd_import
from tests.conftest import write

G = 9.81


def _model(xml: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(xml)


def test_each_joint_gets_springs_of_the_models_joint_stiffness_critically_damped_for_its_child(scone_files):
    """H0914v3: model_options joint_stiffness = 1e6 N/m, joint_damping the default 1 (damping_mode critical_mass):
    two slides per planar joint (the welded back joint too), k = 1e6, c = 2 sqrt(k m_child)."""
    path = scone_files / "Examples3/models/H0914v3.hfd"
    xml, notes = hfd_import(path, joint_compliance=True)
    m = _model(xml)
    masses = {"femur_r": 9.3014, "tibia_r": 3.7075, "calcn_r": 1.25, "torso": 34.2366}
    joints = {"femur_r": "hip_r", "tibia_r": "knee_r", "calcn_r": "ankle_r", "torso": "back"}
    for body, joint in joints.items():
        for axis, unit in (("x", [1, 0, 0]), ("y", [0, 1, 0])):
            j = m.joint(COMPLIANCE_JOINT.format(joint=joint, axis=axis))
            assert j.type[0] == mujoco.mjtJoint.mjJNT_SLIDE and m.body(j.bodyid[0]).name == body
            assert j.axis.tolist() == unit
            assert m.jnt_stiffness[j.id] == 1e6
            assert m.dof_damping[m.jnt_dofadr[j.id]] == pytest.approx(2 * math.sqrt(1e6 * masses[body]))
        # the slides come first in the body: they move the joint's anchor, then the hinge turns about it
        assert m.body_jntadr[m.body(body).id] == m.joint(COMPLIANCE_JOINT.format(joint=joint, axis="x")).id
    assert m.njnt == 9 + 2 * 7 and any("compliant" in n for n in notes)
    # by default the joints are rigid, and the notes say that the model's joint stiffness is not applied
    xml, notes = hfd_import(path)
    assert _model(xml).njnt == 9
    assert any("not applied" in n and "joint_compliance" in n for n in notes)


def test_the_3d_model_gets_three_slides_per_joint(scone_files):
    xml, _ = hfd_import(scone_files / "Examples3/models/H1922v2n.hfd", omnidirectional_root=True,
                        joint_compliance=True)
    m = _model(xml)
    names = [m.joint(i).name for i in range(m.njnt)]
    for axis in "xyz":
        assert COMPLIANCE_JOINT.format(joint="knee_r", axis=axis) in names
        assert COMPLIANCE_JOINT.format(joint="lumbar_joint", axis=axis) in names


def test_a_hanging_leg_stretches_each_joint_by_the_weight_below_it_over_k(scone_files):
    """The pelvis fixed in the air and every hinge welded (their joints taken out of the MJCF): at rest each joint's
    spring carries the weight of the bodies below it, so its anchor moves down by m_below g / k (k = 1e6 N/m):
    hip 0.140 mm, knee 0.049 mm, ankle 0.012 mm, and not at all sideways."""
    xml, _ = hfd_import(scone_files / "Examples3/models/H0914v3.hfd", joint_compliance=True)
    xml = "\n".join(line for line in xml.split("\n") if "<joint name=" not in line or "_compliance_" in line)
    m = _model(xml)
    assert all(m.jnt_type[i] == mujoco.mjtJoint.mjJNT_SLIDE for i in range(m.njnt))
    d = mujoco.MjData(m)
    for _ in range(4000):  # 2 s at 0.5 ms: many times the springs' critically damped settling time
        mujoco.mj_step(m, d)
    below = {"hip_r": 9.3014 + 3.7075 + 1.25, "knee_r": 3.7075 + 1.25, "ankle_r": 1.25}
    for joint, mass in below.items():
        y = d.qpos[m.jnt_qposadr[m.joint(COMPLIANCE_JOINT.format(joint=joint, axis="y")).id]]
        x = d.qpos[m.jnt_qposadr[m.joint(COMPLIANCE_JOINT.format(joint=joint, axis="x")).id]]
        assert y == pytest.approx(-mass * G / 1e6, rel=1e-6)
        assert abs(x) < 1e-12


def test_evaluate_warns_that_the_joint_stiffness_is_not_applied(scone_files):
    """A Hyfydy scenario's run lists the importer's notes as warnings at its model_file: by default the rigid
    joints (the model's joint_stiffness left unapplied); with joint_compliance, that the joints are compliant."""
    from scone_py.plant.compile import compile_model
    from scone_py.scenario.load import load_scenario

    scenario = scone_files / "Tutorials3/Tutorial 4a - Gait - Hyfydy.scone"
    for ov, text in (([], "not applied"),
                     (["CmaOptimizer.SimulationObjective.ModelHyfydy.joint_compliance=1"], "are compliant")):
        _, init = compile_model(load_scenario(scenario, overrides=ov).model)
        notes = [w for w in init.warnings if w.category == "import-note"]
        assert len(notes) == 1 and text in notes[0].message and notes[0].message.startswith("H0918v3.hfd: ")
        assert notes[0].loc is not None and notes[0].loc.line == 10  # model_file = models/H0918v3.hfd


def test_an_unknown_damping_mode_is_a_located_error(tmp_path):
    src = (tmp_path / "m.hfd")
    write(src, "model {\n\tmodel_options { joint_stiffness = 1e6 damping_mode = something }\n"
               "\tbody { name = ground mass = 0 inertia { x = 0 y = 0 z = 0 } }\n}\n")
    with pytest.raises(SconeError) as e:
        hfd_import(src, joint_compliance=True)
    assert "damping_mode" in str(e.value) and e.value.loc is not None and e.value.loc.line == 2


def test_the_tutorial_hyfydy_gait_walks_its_20_s_on_compliant_joints(scone_files):
    """SCONE's Tutorial 4a gait (H0918GaitRS2Hfd4.par) on its unedited scenario: with rigid joints (the default) it
    falls at 1.84 s; with Hyfydy's joint compliance it walks the full 20 s (docs/fidelity.md, 'Compliant joints')."""
    from scone_py.core.parfile import read_par
    from scone_py.scenario.init import values_from_par
    from scone_py.scenario.load import load_scenario
    from scone_py.simulation.batch import BatchSimulation

    scenario = scone_files / "Tutorials3/Tutorial 4a - Gait - Hyfydy.scone"
    par = read_par(scone_files / "Tutorials3/init/H0918GaitRS2Hfd4.par")
    ends = []
    for ov in ([], ["CmaOptimizer.SimulationObjective.ModelHyfydy.joint_compliance=1"]):
        sc = load_scenario(scenario, overrides=ov)
        b = BatchSimulation(scenario, [dict(zip(sc.params.names(), values_from_par(sc.params, par).values))],
                            overrides=ov)
        b.run()
        ends.append(float(b.end_time[0]) if b.end_time[0] > 0 else b.time)
    assert ends[0] == pytest.approx(1.84, abs=0.011)
    assert ends[1] == pytest.approx(20.0)
    assert np.isfinite(ends).all()

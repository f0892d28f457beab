"""OpenSim .osim import against scone-py's own MJCF models (built from the same OpenSim model), in OpenSim 3's file
format (SCONE's shared files) and OpenSim 4's (as OpenSim 4.6 writes the same model), and its located errors."""
from __future__ import annotations

import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

from scone_py.cli import main
from scone_py.core.errors import SconeError
from scone_py.model.mjcf import load_mjcf
from scone_py.model.osim import osim_to_mjcf
from tests.conftest import REPO, opensim_or_skip, write

MODELS = REPO / "scenarios" / "models"


def assert_same_model(imported, own):
    a, b = imported.mj, own.mj
    assert [a.joint(i).name for i in range(a.njnt)] == [b.joint(i).name for i in range(b.njnt)]
    assert imported.muscles == own.muscles
    assert a.nbody == b.nbody
    for i in range(1, b.nbody):  # body frames, masses, COMs, inertias
        j = mujoco.mj_name2id(a, mujoco.mjtObj.mjOBJ_BODY, b.body(i).name)
        for field in ("body_pos", "body_quat", "body_mass", "body_ipos", "body_inertia"):
            np.testing.assert_allclose(getattr(a, field)[j], getattr(b, field)[i], atol=1e-12, err_msg=field)
    for field in ("jnt_pos", "jnt_axis", "jnt_range", "jnt_type"):  # joint frames and ranges
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), atol=1e-9, err_msg=field)
    np.testing.assert_array_equal(imported.muscle_params, own.muscle_params)
    assert [(s.name, s.radius, s.params.tolist()) for s in imported.spheres] == \
        [(s.name, s.radius, s.params.tolist()) for s in own.spheres]
    assert [(x.name, x.coordinate, x.params.tolist()) for x in imported.limit_forces] == \
        [(x.name, x.coordinate, x.params.tolist()) for x in own.limit_forces]
    # the same MTU lengths at random poses
    da, db = mujoco.MjData(a), mujoco.MjData(b)
    rng = np.random.default_rng(5)
    for _ in range(100):
        for i in range(2, b.njnt):
            da.qpos[a.jnt_qposadr[i]] = db.qpos[b.jnt_qposadr[i]] = rng.uniform(*b.jnt_range[i])
        mujoco.mj_fwdPosition(a, da)
        mujoco.mj_fwdPosition(b, db)
        assert np.abs(da.actuator_length - db.actuator_length).max() < 1e-12


@pytest.mark.parametrize("name", ["H0918v3", "H0914v3"])
def test_osim_import_equals_the_own_model(scone_files, name):
    """Field by field. Where the import differs on purpose: the .osim's muscles are OpenSim's
    Millard2012EquilibriumMuscle, so the import runs Millard's curves with the file's curve properties
    (ActiveForceLengthCurve minimum_value 0 instead of OpenSim's default 0.1), where scone-py's own MJCF models use
    the fast m2012 family; and the .osim's coordinate defaults (pelvis_ty 1 m) become the default pose."""
    src = scone_files / f"Tutorials3/models/{name}.osim"
    xml, notes = osim_to_mjcf(src)
    imported = load_mjcf(src, xml=xml)
    assert notes == []
    assert_same_model(imported, load_mjcf(MODELS / f"{name}.xml"))
    assert (imported.muscle_curves, load_mjcf(MODELS / f"{name}.xml").muscle_curves) == ("millard2012", "m2012fast")
    assert all(c.active.y_start == 0.0 for c in imported.millard)  # minimum_value 0 from the file
    key = mujoco.mj_name2id(imported.mj, mujoco.mjtObj.mjOBJ_KEY, "default")
    assert imported.mj.key_qpos[key].tolist() == [0.0, 1.0] + [0.0] * 7  # pelvis_tx, pelvis_ty, pelvis_tilt, ...
    # both copies of each model in SCONE's folders are the same file
    assert osim_to_mjcf(scone_files / f"Examples3/models/{name}.osim")[0] == xml


def test_the_opensim4_format_imports_the_same(scone_files, tmp_path):
    """The same model written by OpenSim 4.6 itself (PhysicalOffsetFrames, sockets, six-number inertias)."""
    opensim = opensim_or_skip()
    out = tmp_path / "H0918v3_40.osim"
    opensim.Model(str(scone_files / "Tutorials3/models/H0918v3.osim")).printToXML(str(out))
    assert int(re.search(r'Version="(\d+)"', out.read_text()).group(1)) >= 40000
    xml, _ = osim_to_mjcf(out)
    assert_same_model(load_mjcf(out, xml=xml), load_mjcf(MODELS / "H0918v3.xml"))


def test_scone_opensim_scenarios_build_and_run(scone_files):
    """SCONE's OpenSim 3 tutorial runs unedited on the imported model (1 s)."""
    import scone_py

    scenario = scone_files / "Tutorials3" / "Tutorial 4a - Gait - OpenSim.scone"
    ev = scone_py.evaluate(scenario, overrides=["CmaOptimizer.SimulationObjective.max_duration=1"])
    assert ev.error is None and np.isfinite(ev.fitness) and ev.sim_time == pytest.approx(1.0)


def test_convert_writes_an_mjcf_that_plain_mujoco_loads(scone_files, tmp_path, capsys):
    out = tmp_path / "H0914v3.xml"
    assert main(["convert", str(scone_files / "Tutorials3/models/H0914v3.osim"), "-o", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    m = mujoco.MjModel.from_xml_path(str(out))  # plain MuJoCo, no scone-py
    assert m.nu == 14 and m.njnt == 9
    converted = load_mjcf(out)
    src = scone_files / "Tutorials3/models/H0914v3.osim"
    assert_same_model(converted, load_mjcf(src, xml=osim_to_mjcf(src)[0]))


def edited(scone_files, tmp_path, old: str, new: str, count: int = 1):
    text = (scone_files / "Tutorials3/models/H0918v3.osim").read_text()
    assert old in text
    out = tmp_path / "edited.osim"
    out.write_text(text.replace(old, new, count))
    return out, text[:text.index(old)].count("\n") + 1


@pytest.mark.parametrize("old, new, message", [
    ('<PathPoint name="bifemlh_r-P2">', '<ConditionalPathPoint name="bifemlh_r-P2">', "ConditionalPathPoint"),
    ("<coefficients> 1 0</coefficients>", "<coefficients> 2 0</coefficients>",
     "pelvis_tilt moves the joint only through a function"),
    ("<coefficients> 1 0</coefficients>", "<coefficients> 1 0 0</coefficients>", "slope and intercept"),
    ('<PinJoint name="knee_r">', '<BallJoint name="knee_r">', "BallJoint knee_r is not supported"),
])
def test_features_the_importer_cannot_represent_are_located_errors(scone_files, tmp_path, old, new, message):
    path, line = edited(scone_files, tmp_path, old, new)
    if new.startswith("<ConditionalPathPoint"):  # close the element under its new name
        text = path.read_text()
        start = text.index(new)
        end = text.index("</PathPoint>", start)
        path.write_text(text[:end] + "</ConditionalPathPoint>" + text[end + len("</PathPoint>"):])
    if new.startswith("<BallJoint"):
        text = path.read_text()
        start = text.index(new)
        end = text.index("</PinJoint>", start)
        path.write_text(text[:end] + "</BallJoint>" + text[end + len("</PinJoint>"):])
    with pytest.raises(SconeError, match=message) as e:
        osim_to_mjcf(path)
    assert e.value.loc is not None and e.value.loc.file == str(path) and e.value.loc.line >= line - 1


def test_a_wrap_object_is_a_located_error(scone_files, tmp_path):
    old = "<PathWrapSet>\n\t\t\t\t\t\t\t<objects />"
    text = (scone_files / "Tutorials3/models/H0918v3.osim").read_text()
    assert old in text
    path = tmp_path / "wrap.osim"
    path.write_text(text.replace(old, "<PathWrapSet>\n<objects><PathWrap name=\"w\"><wrap_object>knee_cyl"
                                      "</wrap_object></PathWrap></objects>", 1))
    with pytest.raises(SconeError, match="wraps over knee_cyl") as e:
        osim_to_mjcf(path)
    assert e.value.loc.line == text[:text.index(old)].count("\n") + 2


def test_every_model_in_scones_folders_imports(scone_files):
    """All of SCONE's shared .hfd and .osim models load onto the plant, the 3D H1922v2n.hfd too (its MTU lengths
    are positive; tests/model/test_hfd_import_3d.py checks its geometry)."""
    from scone_py.model.hfd import hfd_to_mjcf

    models = sorted(scone_files.rglob("*.hfd")) + sorted(scone_files.rglob("*.osim"))
    assert len(models) >= 8 and any(p.name == "H1922v2n.hfd" for p in models)
    for path in models:
        xml = hfd_to_mjcf(path) if path.suffix == ".hfd" else osim_to_mjcf(path)[0]
        pm = load_mjcf(path, xml=xml)
        d = mujoco.MjData(pm.mj)
        mujoco.mj_forward(pm.mj, d)
        assert len(pm.muscles) in (14, 18, 22) and (d.ten_length > 0).all(), path.name


def test_a_constant_translation_axis_moves_the_child_as_opensim_46_does(scone_files, tmp_path):
    """The pelvis joint's third translation axis (z, no coordinate) set to the constant 0.05 m (it is 0 in
    H0918v3.osim): every body's origin lies where OpenSim 4.6 puts it in the default pose, 5 cm out of the plane."""
    osim = opensim_or_skip()
    text = (scone_files / "Tutorials3/models/H0918v3.osim").read_text()
    start = text.index('<TransformAxis name="translation3">')
    value = text.index("<value>0</value>", start)
    path = tmp_path / "shifted.osim"
    path.write_text(text[:value] + "<value>0.05</value>" + text[value + len("<value>0</value>"):])
    xml, _ = osim_to_mjcf(path)
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "default")
    d.qpos[:] = m.key_qpos[key]
    mujoco.mj_kinematics(m, d)
    model = osim.Model(str(path))
    state = model.initSystem()
    model.realizePosition(state)
    for name in ("pelvis", "femur_r", "tibia_l", "calcn_r", "torso"):
        p = model.getBodySet().get(name).getPositionInGround(state)
        ours = d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)]
        np.testing.assert_allclose(ours, [p.get(0), p.get(1), p.get(2)], atol=1e-9)
    assert d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "pelvis")][2] == pytest.approx(0.05)


def _bodies_match_opensim(osim, path, xml, pose: dict) -> None:
    """Every body's origin and orientation in OpenSim 4.6 and in the imported MJCF agree (1e-9) with the
    coordinates at ``pose`` (the rest at the model's defaults)."""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    d.qpos[:] = m.key_qpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "default")]
    for name, value in pose.items():
        d.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)]] = value
    mujoco.mj_kinematics(m, d)
    model = osim.Model(str(path))
    state = model.initSystem()
    for name, value in pose.items():
        model.getCoordinateSet().get(name).setValue(state, value, False)
    model.realizePosition(state)
    for b in range(model.getBodySet().getSize()):
        body = model.getBodySet().get(b)
        k = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body.getName())
        p = body.getPositionInGround(state)
        np.testing.assert_allclose(d.xpos[k], [p.get(i) for i in range(3)], atol=1e-9, err_msg=body.getName())
        r = body.getTransformInGround(state).R()
        rot = np.array([[r.get(i, j) for j in range(3)] for i in range(3)])
        np.testing.assert_allclose(d.xmat[k].reshape(3, 3), rot, atol=1e-9, err_msg=body.getName())


def _pelvis_axes(text: str) -> tuple[int, list[tuple[int, int]]]:
    """Where ground_pelvis's rotation1..3 TransformAxis contents start and end in an .osim text."""
    joint = text.index('<CustomJoint name="ground_pelvis">')
    spans = []
    for name in ("rotation1", "rotation2", "rotation3"):
        start = text.index(f'<TransformAxis name="{name}">', joint) + len(f'<TransformAxis name="{name}">')
        spans.append((start, text.index("</TransformAxis>", start)))
    return joint, spans


@pytest.mark.parametrize("variant", ["x after the tilt", "y after the tilt", "x before the tilt"])
def test_a_constant_rotation_axis_turns_the_child_as_opensim_46_does(scone_files, tmp_path, variant):
    """A constant rotation of 0.1 rad in the pelvis joint (H0918v3.osim has its rotation2 / rotation3 axes, x and y,
    at 0): after pelvis_tilt (rotation2 or rotation3 set to 0.1) or before it (pelvis_tilt moved to rotation2 and
    rotation1 a constant about x, so the tilt's axis turns with it): every body's origin and orientation lie where
    OpenSim 4.6 puts them, in the default pose and with the pelvis, hip and knee moved."""
    osim = opensim_or_skip()
    text = (scone_files / "Tutorials3/models/H0918v3.osim").read_text()
    _, spans = _pelvis_axes(text)
    parts = [text[a:b] for a, b in spans]
    if variant == "x before the tilt":
        parts[0], parts[1] = parts[1], parts[0]  # rotation1: the constant about x, rotation2: pelvis_tilt about z
        k = 0
    else:
        k = 1 if variant.startswith("x") else 2
    assert "<coordinates></coordinates>" in parts[k]
    parts[k] = parts[k].replace("<value>0</value>", "<value>0.1</value>", 1)
    out = text[:spans[0][0]] + parts[0] + text[spans[0][1]:spans[1][0]] + parts[1] + text[spans[1][1]:spans[2][0]] \
        + parts[2] + text[spans[2][1]:]
    path = tmp_path / "turned.osim"
    path.write_text(out)
    xml, _ = osim_to_mjcf(path)
    _bodies_match_opensim(osim, path, xml, {})
    _bodies_match_opensim(osim, path, xml, {"pelvis_tilt": 0.3, "hip_flexion_r": 0.4, "knee_angle_r": -0.6})


#: knee_r of H0918v3.osim as an OpenSim 3 knee: the knee angle about z, and translations along x and y that are SIMM
#: splines of it (Human0914.osim's, SCONE 1.x Tutorials; y less 0.4 m, the PinJoint's offset already placing the
#: tibia)
SPLINE_KNEE = """<SpatialTransform>
<TransformAxis name="rotation1"><coordinates>knee_angle_r</coordinates><axis>0 0 1</axis><function><LinearFunction>
<coefficients>1 0</coefficients></LinearFunction></function></TransformAxis>
<TransformAxis name="rotation2"><coordinates></coordinates><axis>0 1 0</axis><function><Constant><value>0</value>
</Constant></function></TransformAxis>
<TransformAxis name="rotation3"><coordinates></coordinates><axis>1 0 0</axis><function><Constant><value>0</value>
</Constant></function></TransformAxis>
<TransformAxis name="translation1"><coordinates>knee_angle_r</coordinates><axis>1 0 0</axis><function><SimmSpline>
<x>-2.0944 -1.74533 -1.39626 -1.0472 -0.698132 -0.349066 -0.174533 0.197344 0.337395 0.490178 1.52146 2.0944</x>
<y>-0.0032 0.00179 0.00411 0.0041 0.00212 -0.001 -0.0031 -0.005227 -0.005435 -0.005574 -0.005435 -0.00525</y>
</SimmSpline></function></TransformAxis>
<TransformAxis name="translation2"><coordinates>knee_angle_r</coordinates><axis>0 1 0</axis><function><SimmSpline>
<x>-2.0944 -1.22173 -0.523599 -0.349066 -0.174533 0.159149 2.0944</x>
<y>-0.0226 -0.0082 0.001 0.0024 0.0034 0.004736 0.004</y></SimmSpline></function></TransformAxis>
<TransformAxis name="translation3"><coordinates></coordinates><axis>0 0 1</axis><function><Constant><value>0</value>
</Constant></function></TransformAxis>
</SpatialTransform>
"""


def spline_knee_model(scone_files, tmp_path) -> Path:
    """H0918v3.osim with knee_r a CustomJoint whose translations are SIMM splines of the knee angle."""
    text = (scone_files / "Tutorials3/models/H0918v3.osim").read_text()
    start = text.index('<PinJoint name="knee_r">')
    end = text.index("</PinJoint>", start) + len("</PinJoint>")
    knee = text[start:end].replace('<PinJoint name="knee_r">', '<CustomJoint name="knee_r">')
    knee = knee.replace("</PinJoint>", SPLINE_KNEE + "</CustomJoint>")
    return write(tmp_path / "models" / "H0918v3_spline_knee.osim", text[:start] + knee + text[end:])


def _spline(text: str, axis: str):
    from scone_py.model.osim_functions import SimmSpline

    part = text[text.index(f'name="{axis}"'):]
    numbers = [[float(v) for v in part[part.index(f"<{k}>") + 3:part.index(f"</{k}>")].split()] for k in "xy"]
    return SimmSpline.through(*numbers)


def _bodies_follow_the_knee_as_in_opensim(osim, path, xml, opensim_coordinates=("knee_angle_r",)) -> list:
    """At knee angles from -109 to 9 deg (the coupled joints started on their quartic, couple_joints; in OpenSim
    ``opensim_coordinates`` all set to the angle) every body's origin lies within 0.3 mm of OpenSim 4.6's. Returns
    the bodies' positions (MuJoCo's xpos) at each angle."""
    from scone_py.model.mjcf import couple_joints

    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    model = osim.Model(str(path))
    state = model.initSystem()
    knee = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "knee_angle_r")]
    positions = []
    for angle in (-1.9, -1.2, -0.6, 0.0, 0.15):
        qpos = m.key_qpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "default")].copy()
        qpos[knee] = angle
        couple_joints(m, qpos)
        d.qpos[:] = qpos
        mujoco.mj_kinematics(m, d)
        for name in opensim_coordinates:
            model.getCoordinateSet().get(name).setValue(state, angle, False)
        model.realizePosition(state)
        for b in range(model.getBodySet().getSize()):
            body = model.getBodySet().get(b)
            p = body.getPositionInGround(state)
            k = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body.getName())
            np.testing.assert_allclose(d.xpos[k], [p.get(i) for i in range(3)], atol=3e-4,
                                       err_msg=f"{body.getName()} at knee {angle}")
        positions.append(d.xpos.copy())
    return positions


def test_a_spline_knee_moves_the_tibia_as_opensim_46_does(scone_files, tmp_path):
    """H0918v3 with an OpenSim 3 knee (translations SIMM splines of the knee angle): imported as two slides coupled
    to the knee angle (a note says so, with the fit's largest difference), started on the splines by
    couple_joints, every body's origin lies within 0.3 mm of OpenSim 4.6's at knee angles from -110 to 9 deg (the
    quartic's difference from the spline: 0.30 mm at most over the knee's range)."""

    osim = opensim_or_skip()
    path = spline_knee_model(scone_files, tmp_path)
    xml, notes = osim_to_mjcf(path)
    assert any("knee_r_translation1, knee_r_translation2" in n and "largest difference" in n for n in notes)
    assert mujoco.MjModel.from_xml_string(xml).neq == 2
    m = mujoco.MjModel.from_xml_string(xml)
    tibia = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "tibia_r")
    femur = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "femur_r")
    for xpos in _bodies_follow_the_knee_as_in_opensim(osim, path, xml):
        assert np.linalg.norm(xpos[tibia] - xpos[femur]) > 0.39  # the tibia did move with the spline


def test_the_coupling_holds_under_a_muscles_load(scone_files, tmp_path):
    """1800 N along the tibia on the knee's y slide (the knee extensors' pull in stance), 0.2 s: the slide stays
    within 0.05 mm of the quartic (MuJoCo's default impedance gives 4.9 mm here; COUPLING_IMPEDANCE)."""
    from scone_py.model.mjcf import couple_joints

    xml, _ = osim_to_mjcf(spline_knee_model(scone_files, tmp_path))
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    qpos = m.key_qpos[0].copy()
    couple_joints(m, qpos)
    d.qpos[:] = qpos
    d.qfrc_applied[m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "knee_r_translation2")]] = -1800.0
    for _ in range(400):
        mujoco.mj_step(m, d)
    mujoco.mj_forward(m, d)
    assert d.ne == 2 and np.abs(d.efc_pos[:d.ne]).max() < 5e-5


def test_a_gait_on_the_spline_knee_keeps_the_tibia_on_its_splines(scone_files, tmp_path):
    """SCONE's Tutorial 4a (OpenSim) on the spline-knee model, its Hyfydy parameters, 1 s: the scenario builds and
    simulates (the slides are extra coordinates, not initial-state parameters), and the recorded knee translations
    stay within 0.3 mm of the splines of the recorded knee angle (fit and constraint together) from t = 0 on."""
    import scone_py
    from scone_py.core.storage import read_sto  # noqa: F401  (the recorded channels are .sto columns)

    spline_knee_model(scone_files, tmp_path)
    scenario = scone_files / "Tutorials3" / "Tutorial 4a - Gait - OpenSim.scone"
    model_file = tmp_path / "models" / "H0918v3_spline_knee.osim"
    ev = scone_py.evaluate(scenario, scone_files / "Tutorials3" / "init" / "H0918GaitRS2Hfd4.par",
                           overrides=[f"CmaOptimizer.SimulationObjective.ModelOpenSim3.model_file={model_file}",
                                      "CmaOptimizer.SimulationObjective.max_duration=1"])
    ch = ev.channels
    assert ch["time"][-1] == pytest.approx(1.0, abs=0.011)
    q = ch["knee_angle_r"]
    assert q.min() < -0.6  # the knee flexed in swing
    for axis in ("translation1", "translation2"):
        off = ch[f"knee_r_{axis}"] - _spline(SPLINE_KNEE, axis).value(q)
        assert np.abs(off).max() < 3e-4, axis
        assert abs(off[0]) < 3e-4


#: Human0914.osim's (SCONE 1.x) knee-dependent vasti points on H0918v3's vasti_r, and its conditional psoas point on
#: iliopsoas_r: P2 of the vasti active only in deep flexion, P3 on the tibia moving with the knee angle
VASTI_P2 = """<ConditionalPathPoint name="vas_int_r-P2"><location> 0.038 -0.34 0.007</location><body>femur_r</body>
<range> -2.61799 -1.42</range><coordinate>knee_angle_r</coordinate></ConditionalPathPoint>"""
VASTI_P3 = """<MovingPathPoint name="vas_int_r-P3"><location> 0.0234582 0.0275151 0.0018</location><body>tibia_r</body>
<x_location><SimmSpline><x> -2.0944 -1.99997 -1.5708 -1.45752 -1.39626 -1.0472 -0.698132 -0.526391 -0.349066 -0.174533
0 0.00017453 0.00034907 0.0279253 0.0872665 0.174533 2.0944</x><y> 0.0082733 0.0106866 0.0202042 0.022353 0.0234583
0.0292715 0.0349465 0.037871 0.0412569 0.0465287 0.0554632 0.0554735 0.0554837 0.0571717 0.061272 0.0684368
0.0648818</y></SimmSpline></x_location><x_coordinate>knee_angle_r</x_coordinate>
<y_location><SimmSpline><x> -2.0944 -1.99997 -1.5708 -1.45752 -1.39626 -1.0472 -0.698132 -0.526391 -0.349066 -0.174533
0 0.00017453 0.00034907 0.0279253 0.0872665 0.174533 2.0944</x><y> 0.025599 0.0259487 0.0273124 0.0274796 0.0275151
0.0271363 0.0265737 0.0263073 0.0261187 0.0260129 0.0252923 0.0252911 0.0252898 0.0250526 0.0242191 0.0218288
-0.0685706</y></SimmSpline></y_location><y_coordinate>knee_angle_r</y_coordinate>
<z_location><Constant><value>0.0018</value></Constant></z_location><z_coordinate>knee_angle_r</z_coordinate>
</MovingPathPoint>"""
PSOAS_P3 = """<ConditionalPathPoint name="psoas_r-P3"><location> -0.0288 -0.0805 0.0816</location><body>pelvis</body>
<range> -1.5708 0.785398</range><coordinate>hip_flexion_r</coordinate></ConditionalPathPoint>"""


def _replace_point(text: str, name: str, new: str) -> str:
    start = text.index(f'<PathPoint name="{name}">')
    end = text.index("</PathPoint>", start) + len("</PathPoint>")
    return text[:start] + new + text[end:]


def path_point_model(scone_files, tmp_path, spline_knee: bool) -> Path:
    """H0918v3.osim (or its spline-knee version) with the conditional and moving points above."""
    source = spline_knee_model(scone_files, tmp_path) if spline_knee else scone_files / "Tutorials3/models/H0918v3.osim"
    text = _replace_point(source.read_text(), "vas_int_r-P2", VASTI_P2)
    text = _replace_point(text, "vas_int_r-P3", VASTI_P3)
    start = text.index('<PathPoint name="psoas_r-P4">')
    text = text[:start] + PSOAS_P3 + text[start:]
    return write(tmp_path / "models" / f"H0918v3_points{'_spline_knee' if spline_knee else ''}.osim", text)


def _lengths_and_moment_arms_against_opensim(osim, path, n=40, seed=3):
    """MTU length and moment arm (about the right hip, knee and ankle: Plant.muscle_moment of a unit tendon force,
    the total derivative, with a coupled joint's share through its quartic) differences from OpenSim 4.6 [m] at n
    random poses, per muscle."""
    from scone_py.model import muscles as mus
    from scone_py.model.mjcf import couple_joints
    from scone_py.plant.plant import Plant

    xml, _ = osim_to_mjcf(path)
    pm = load_mjcf(path, xml=xml)
    m = pm.mj
    model = osim.Model(str(path))
    state = model.initSystem()
    coords = model.getCoordinateSet()
    rng = np.random.default_rng(seed)
    q = np.tile(m.key_qpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "default")], (n, 1))
    poses = []
    for i in range(n):
        pose = {}
        for c in range(coords.getSize()):
            name = coords.get(c).getName()
            if not name.startswith("pelvis"):  # hip -86..57 deg covers the psoas point's limit (45 deg)
                pose[name] = rng.uniform(max(coords.get(c).getRangeMin(), -1.5), min(coords.get(c).getRangeMax(), 1.0))
                q[i, m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)]] = pose[name]
        poses.append(pose)
    couple_joints(m, q)
    pl = Plant(pm, nsim=n)
    pl.set_state(qpos=q, qvel=np.zeros((n, m.nv)), activation=np.full((n, pl.n_muscles), 0.5))
    pl.update_sensors()
    out = pl.muscle_out.reshape(n, pl.n_muscles, mus.N_OUT)
    dofs = {c: m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, c)]
            for c in ("hip_flexion_r", "knee_angle_r", "ankle_angle_r")}
    arms = {}
    for k, name in enumerate(pm.muscles):
        saved = out[:, :, mus.OUT_TENDON_FORCE].copy()
        out[:, :, mus.OUT_TENDON_FORCE] = 0.0
        out[:, k, mus.OUT_TENDON_FORCE] = 1.0  # 1 N: the generalised force is the moment arm (-dL/dq)
        unit = pl.muscle_moment()  # about a coordinate: with the share of the joints that follow it
        out[:, :, mus.OUT_TENDON_FORCE] = saved
        arms[name] = {c: unit[:, d] for c, d in dofs.items()}
    length_diff, arm_diff = {}, {}
    muscles = model.getMuscles()
    for i, pose in enumerate(poses):
        for name, value in pose.items():
            coords.get(name).setValue(state, value, False)
        model.realizePosition(state)
        for k, name in enumerate(pm.muscles):
            d = abs(pl.mtu_length[i, k] - muscles.get(name).getLength(state))
            length_diff[name] = max(length_diff.get(name, 0.0), d)
            for c in dofs:
                ref = muscles.get(name).computeMomentArm(state, coords.get(c))
                arm_diff[(name, c)] = max(arm_diff.get((name, c), 0.0), abs(arms[name][c][i] - ref))
    return length_diff, arm_diff


def test_conditional_and_moving_path_points_give_opensim_46s_lengths_and_moment_arms(scone_files, tmp_path):
    """H0918v3 with Human0914's conditional vasti and psoas points and its moving patellar point on the tibia (the
    knee a hinge): at 40 random poses every MTU length equals OpenSim 4.6's within 1e-9 m and every moment arm about
    the right hip, knee and ankle within 1e-6 m (OpenSim computes them numerically); the vasti's knee moment arm
    does depend on the moving point (its location's rate adds 12-16 mm to it at knee angles -69..0 deg)."""
    osim = opensim_or_skip()
    path = path_point_model(scone_files, tmp_path, False)
    assert any(n.startswith("2 conditional and 1 moving path points") for n in osim_to_mjcf(path)[1])
    lengths, arms = _lengths_and_moment_arms_against_opensim(osim, path)
    assert max(lengths.values()) < 1e-9, max(lengths.items(), key=lambda x: x[1])
    assert max(arms.values()) < 1e-6, max(arms.items(), key=lambda x: x[1])


@pytest.mark.parametrize("version", ["OpenSim 3", "OpenSim 4"])
def test_the_spline_knee_model_with_its_path_points_against_opensim_46(scone_files, tmp_path, version):
    """The same points on the spline-knee model: lengths within 0.35 mm of OpenSim 4.6's, moment arms about the
    hip and ankle within 0.05 mm, about the knee within 1.8 mm (1.65 mm measured; the quartic's slope differs from
    the spline's by up to 2.6 mm/rad over the knee's range): the coupled knee's approximation (docs/models.md). The
    same in the OpenSim 4 format, as OpenSim 4.6 writes the model (sockets name the coordinates and the moving
    point's body, which has no default location)."""
    osim = opensim_or_skip()
    path = path_point_model(scone_files, tmp_path, True)
    if version == "OpenSim 4":
        model = osim.Model(str(path))
        model.initSystem()
        path = tmp_path / "models" / "v4.osim"
        model.printToXML(str(path))
        assert 'Version="4' in path.read_text()[:200] and "socket_x_coordinate" in path.read_text()
    lengths, arms = _lengths_and_moment_arms_against_opensim(osim, path)
    assert max(lengths.values()) < 3.5e-4
    assert max(v for (_, c), v in arms.items() if c != "knee_angle_r") < 5e-5
    assert max(v for (_, c), v in arms.items() if c == "knee_angle_r") < 1.8e-3


def test_a_moving_point_with_two_coordinates_is_a_located_error(scone_files, tmp_path):
    text = (scone_files / "Tutorials3/models/H0918v3.osim").read_text()
    bad = VASTI_P3.replace("<y_coordinate>knee_angle_r</y_coordinate>", "<y_coordinate>ankle_angle_r</y_coordinate>")
    path = write(tmp_path / "two.osim", _replace_point(text, "vas_int_r-P3", bad))
    with pytest.raises(SconeError, match="follow different coordinates") as e:
        osim_to_mjcf(path)
    assert e.value.loc is not None and e.value.loc.line > 1


def test_induced_accelerations_refuse_a_model_with_coupled_joints(scone_files, tmp_path):
    """analyze --induced takes a muscle's force from MuJoCo's tendon and solves M(q) without constraints: on the
    spline-knee model it says so instead of giving wrong numbers."""
    from scone_py.analysis.inverse_dynamics import ModelInfo
    from scone_py.analysis.kinetics import induced_accelerations

    xml, _ = osim_to_mjcf(spline_knee_model(scone_files, tmp_path))
    m = mujoco.MjModel.from_xml_string(xml)
    with pytest.raises(SconeError, match="couples joints by constraints"):
        induced_accelerations(ModelInfo(m, {}, 75.0, None, ("vasti_r",)), {"time": np.zeros(2)}, ["vasti_r"])


def test_induced_accelerations_refuse_a_model_with_moving_path_points(scone_files, tmp_path):
    from scone_py.analysis.inverse_dynamics import ModelInfo
    from scone_py.analysis.kinetics import induced_accelerations

    xml, _ = osim_to_mjcf(path_point_model(scone_files, tmp_path, False))
    m = mujoco.MjModel.from_xml_string(xml)
    assert m.neq == 0
    with pytest.raises(SconeError, match="moving path points"):
        induced_accelerations(ModelInfo(m, {}, 75.0, None, ("vasti_r",)), {"time": np.zeros(2)}, ["vasti_r"])


def test_the_converted_spline_knee_model_names_the_same_coordinates_as_its_osim(scone_files, tmp_path):
    """A scenario's states (and so its initial-state parameters) come from the model's coordinates: the MJCF that
    `scone-py convert` writes of the spline-knee model names the same ones as the .osim, without the coupled
    slides (in the MJCF's joint order)."""
    from scone_py.scenario.model_names import read_model_names

    path = spline_knee_model(scone_files, tmp_path)
    out = tmp_path / "converted.xml"
    assert main(["convert", str(path), "-o", str(out)]) == 0
    from_osim, from_mjcf = read_model_names(path), read_model_names(out)
    assert "knee_r_translation1" not in from_mjcf.dofs and len(from_osim.dofs) == 9
    assert sorted(from_mjcf.state_names()) == sorted(from_osim.state_names())  # (the MJCF's joints: slides first)


def test_inverse_dynamics_of_the_spline_knee_gives_opensim_46s_coordinate_forces(scone_files, tmp_path):
    """analyze's inverse dynamics on the spline-knee model (no forces but gravity): at 10 random poses, speeds and
    accelerations of the coordinates (the coupled slides following the quartic), every coordinate's generalised
    force equals OpenSim 4.6's InverseDynamicsSolver within 0.1 % of the largest (0.073 % measured, on the pelvis
    residuals; the quartic's slope differs from the spline's by up to 2.6 mm/rad). The knee's includes the
    translations' share through the coupling: without it the knee's differ by up to 0.48 %."""
    from scone_py.analysis.inverse_dynamics import ModelInfo, joint_moments

    osim = opensim_or_skip()
    path = spline_knee_model(scone_files, tmp_path)
    xml, _ = osim_to_mjcf(path)
    m = mujoco.MjModel.from_xml_string(xml)
    model = osim.Model(str(path))
    for i in range(model.getForceSet().getSize()):
        model.getForceSet().get(i).set_appliesForce(False)
    state = model.initSystem()
    coords = model.getCoordinateSet()
    names = [coords.get(i).getName() for i in range(coords.getSize())]
    rng = np.random.default_rng(5)
    P = np.polynomial.polynomial
    couplings = {m.joint(int(m.eq_obj1id[e])).name: (m.joint(int(m.eq_obj2id[e])).name, m.eq_data[e, :5])
                 for e in range(m.neq)}
    for _ in range(10):
        q = {c: rng.uniform(-0.8, 0.3) for c in names}
        q["pelvis_ty"] = 0.95
        u = {c: rng.uniform(-2.0, 2.0) for c in names}
        a = {c: rng.uniform(-10.0, 10.0) for c in names}
        channels = {"time": np.zeros(1)}
        for c in names:
            channels[c], channels[f"{c}_u"], channels[f"{c}_acc"] = [np.array([v[c]]) for v in (q, u, a)]
        for slide, (coord, coef) in couplings.items():  # y = p(x): y' = p' x', y'' = p'' x'^2 + p' x''
            x, dx, ddx = q[coord], u[coord], a[coord]
            d1, d2 = P.polyder(coef), P.polyder(coef, 2)
            channels[slide] = np.array([P.polyval(x, coef)])
            channels[f"{slide}_u"] = np.array([P.polyval(x, d1) * dx])
            channels[f"{slide}_acc"] = np.array([P.polyval(x, d2) * dx * dx + P.polyval(x, d1) * ddx])
        ours = joint_moments(ModelInfo(m, {}, 75.0), channels)
        for c in names:
            coords.get(c).setValue(state, q[c], False)
            coords.get(c).setSpeedValue(state, u[c])
        index = {}  # each coordinate's place in the state's speeds (the multibody's order)
        for c in names:
            for other in names:
                coords.get(other).setSpeedValue(state, 1.0 if other == c else 0.0)
            index[c] = int(np.argmax([abs(state.getU().get(k)) for k in range(state.getNU())]))
        for c in names:
            coords.get(c).setSpeedValue(state, u[c])
        model.realizeVelocity(state)
        udot = osim.Vector(state.getNU(), 0.0)
        for c in names:
            udot.set(index[c], a[c])
        reference = osim.InverseDynamicsSolver(model).solve(state, udot)
        scale = max(abs(reference.get(int(index[c]))) for c in names)
        for c in names:
            assert ours[c][0] == pytest.approx(reference.get(int(index[c])), abs=1e-3 * scale), c


def test_a_gait_on_path_points_records_opensim_46s_muscle_lengths(scone_files, tmp_path):
    """SCONE's Tutorial 4a (OpenSim) on H0918v3 with the conditional and moving points, 0.5 s through the plant's
    compiled step and recording: at 10 recorded samples the vasti's and iliopsoas's recorded MTU lengths equal OpenSim
    4.6's at the recorded pose within 1e-9 m (the kernel's lengths in the callback, not only from Python: the
    vasti's moving point moves with the knee; in a walk's range both conditional points stay in their states, whose
    switching test_conditional_and_moving_path_points_give_opensim_46s_lengths_and_moment_arms covers)."""
    import scone_py

    osim = opensim_or_skip()
    path = path_point_model(scone_files, tmp_path, False)
    scenario = scone_files / "Tutorials3" / "Tutorial 4a - Gait - OpenSim.scone"
    ev = scone_py.evaluate(scenario, scone_files / "Tutorials3" / "init" / "H0918GaitRS2Hfd4.par",
                           overrides=[f"CmaOptimizer.SimulationObjective.ModelOpenSim3.model_file={path}",
                                      "CmaOptimizer.SimulationObjective.max_duration=0.5"])
    ch = ev.channels
    model = osim.Model(str(path))
    state = model.initSystem()
    coords = model.getCoordinateSet()
    for k in np.linspace(0, ch["time"].size - 1, 10).astype(int):
        for i in range(coords.getSize()):
            coords.get(i).setValue(state, float(ch[coords.get(i).getName()][k]), False)
        model.realizePosition(state)
        for muscle in ("vasti_r", "iliopsoas_r"):
            ref = model.getMuscles().get(muscle).getLength(state)
            assert ch[f"{muscle}.mtu_length"][k] == pytest.approx(ref, abs=1e-9), (muscle, ch["time"][k])


def test_a_scaled_models_multiplier_functions_against_opensim_46(scone_files, tmp_path):
    """OpenSim's scale tool writes a scaled model's knee translations and moving points as MultiplierFunctions
    (scale x the spline; gait10dof18musc's subject01 has 1.14724): with the spline knee's translations and the
    moving point's x location so wrapped, lengths stay within 0.4 mm of OpenSim 4.6's, moment arms about the hip and
    ankle within 0.05 mm and about the knee within 2.2 mm (1.97 mm measured: the quartic's slope error, scaled)."""
    osim = opensim_or_skip()
    path = path_point_model(scone_files, tmp_path, True)
    text = path.read_text()

    def wrap(t: str, start: int, scale: str) -> str:
        a = t.index("<SimmSpline>", start)
        b = t.index("</SimmSpline>", a) + len("</SimmSpline>")
        return t[:a] + f"<MultiplierFunction><function>{t[a:b]}</function><scale>{scale}</scale></MultiplierFunction>" \
            + t[b:]

    for axis in ("translation1", "translation2"):
        text = wrap(text, text.index(f'<TransformAxis name="{axis}"><coordinates>knee_angle_r'), "1.14724")
    text = wrap(text, text.index("<x_location>"), "1.1")
    scaled = write(tmp_path / "models" / "scaled.osim", text)
    assert text.count("<MultiplierFunction>") == 3
    lengths, arms = _lengths_and_moment_arms_against_opensim(osim, scaled)
    assert max(lengths.values()) < 4e-4
    assert max(v for (_, c), v in arms.items() if c != "knee_angle_r") < 5e-5
    assert max(v for (_, c), v in arms.items() if c == "knee_angle_r") < 2.2e-3


@pytest.mark.parametrize("coordinate, value", [("ankle_angle_l", "0.15"), ("pelvis_tilt", "-0.05")])
def test_a_locked_coordinate_is_held_at_its_default_as_opensim_46_holds_it(scone_files, tmp_path, coordinate,
                                                                           value):
    """H0918v3 with a coordinate locked at a non-zero default (the left ankle's PinJoint, the pelvis's CustomJoint
    rotation): the import has no joint for it (and no state: ModelNames), says so, and at a moved pose of the
    other coordinates every body lies and turns as in OpenSim 4.6 (1e-9), and every MTU length equals OpenSim's."""
    from scone_py.scenario.model_names import read_model_names

    osim = opensim_or_skip()
    text = (scone_files / "Tutorials3/models/H0918v3.osim").read_text()
    start = text.index(f'<Coordinate name="{coordinate}">')
    end = text.index("</Coordinate>", start)
    block = re.sub(r"<default_value>[^<]*</default_value>", f"<default_value>{value}</default_value>",
                   text[start:end])
    block = re.sub(r"<locked>[^<]*</locked>", "<locked>true</locked>", block)
    path = write(tmp_path / "locked.osim", text[:start] + block + text[end:])
    xml, notes = osim_to_mjcf(path)
    assert any(f"{coordinate} = {value}" in n for n in notes)
    m = mujoco.MjModel.from_xml_string(xml)
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, coordinate) < 0
    assert coordinate not in read_model_names(path).dofs
    pose = {"hip_flexion_r": 0.4, "knee_angle_r": -0.7, "ankle_angle_r": 0.2, "hip_flexion_l": -0.3,
            "knee_angle_l": -0.2}
    if coordinate != "ankle_angle_l":
        pose["ankle_angle_l"] = -0.25
    _bodies_match_opensim(osim, path, xml, pose)
    pm = load_mjcf(path, xml=xml)
    d = mujoco.MjData(pm.mj)
    d.qpos[:] = pm.mj.key_qpos[0]
    for name, v in pose.items():
        d.qpos[pm.mj.jnt_qposadr[mujoco.mj_name2id(pm.mj, mujoco.mjtObj.mjOBJ_JOINT, name)]] = v
    mujoco.mj_forward(pm.mj, d)
    model = osim.Model(str(path))
    state = model.initSystem()
    for name, v in pose.items():
        model.getCoordinateSet().get(name).setValue(state, v, False)
    model.realizePosition(state)
    for k, muscle in enumerate(pm.muscles):
        assert d.actuator_length[k] == pytest.approx(model.getMuscles().get(muscle).getLength(state), abs=1e-9)


def test_a_mirrored_axis_is_the_coordinate_about_the_reversed_axis(scone_files, tmp_path):
    """A transform axis of -q + b (OpenSim's mirrored left-side axes: Rajagopal's left hip is LinearFunction -1 0):
    here the pelvis tilt's rotation1 as -q + 0.05; the import has the coordinate's own hinge about the reversed
    axis and the constant turn, and every body lies and turns as in OpenSim 4.6 at a moved pose (1e-9)."""
    osim = opensim_or_skip()
    text = (scone_files / "Tutorials3/models/H0918v3.osim").read_text()
    old = "<coefficients> 1 0</coefficients>"  # the pelvis joint's first axis: pelvis_tilt
    path = write(tmp_path / "mirrored.osim", text.replace(old, "<coefficients> -1 0.05</coefficients>", 1))
    xml, _ = osim_to_mjcf(path)
    assert mujoco.mj_name2id(mujoco.MjModel.from_xml_string(xml), mujoco.mjtObj.mjOBJ_JOINT, "pelvis_tilt") >= 0
    _bodies_match_opensim(osim, path, xml, {"pelvis_tilt": 0.2, "hip_flexion_r": 0.4, "knee_angle_l": -0.6})


def test_a_coordinate_coupler_makes_the_knee_translation_follow_the_knee_angle(scone_files, tmp_path):
    """The spline knee's translations as functions of a second coordinate, knee_beta_r, that a
    CoordinateCouplerConstraint makes equal to knee_angle_r (as Rajagopal's and Leg6Dof9Musc's patellae are): the
    import couples the translations to knee_angle_r, knee_beta_r is no state, and every body lies within 0.3 mm of
    OpenSim 4.6's (the coupler satisfied by OpenSim's assembly) at knee angles from -109 to 9 deg."""
    from scone_py.scenario.model_names import read_model_names

    osim = opensim_or_skip()
    text = spline_knee_model(scone_files, tmp_path).read_text()
    start = text.index('<CustomJoint name="knee_r">')
    coordinate = text.index("</Coordinate>", start) + len("</Coordinate>")
    beta = ('<Coordinate name="knee_beta_r"><motion_type>rotational</motion_type><default_value>0</default_value>'
            "<range>-2.0943951 0.17453293</range><clamped>false</clamped><locked>false</locked></Coordinate>")
    text = text[:coordinate] + beta + text[coordinate:]
    knee = text[start:text.index("</CustomJoint>", start)]
    moved = knee.replace("<coordinates>knee_angle_r</coordinates><axis>1 0 0</axis>",
                         "<coordinates>knee_beta_r</coordinates><axis>1 0 0</axis>")
    moved = moved.replace("<coordinates>knee_angle_r</coordinates><axis>0 1 0</axis>",
                          "<coordinates>knee_beta_r</coordinates><axis>0 1 0</axis>")
    assert moved.count("knee_beta_r") == 3
    text = text.replace(knee, moved)
    coupler = ('<CoordinateCouplerConstraint name="knee_beta_r_coupler"><isDisabled>false</isDisabled>'
               "<coupled_coordinates_function><LinearFunction><coefficients> 1 0</coefficients></LinearFunction>"
               "</coupled_coordinates_function><independent_coordinate_names>knee_angle_r"
               "</independent_coordinate_names><dependent_coordinate_name>knee_beta_r</dependent_coordinate_name>"
               "<scale_factor>1</scale_factor></CoordinateCouplerConstraint>")
    cs = text.index("<ConstraintSet>")  # H0918v3's, empty
    text = text[:cs] + f"<ConstraintSet><objects>{coupler}</objects>" + text[text.index("</ConstraintSet>", cs):]
    path = write(tmp_path / "models" / "coupled.osim", text)
    xml, notes = osim_to_mjcf(path)
    assert any("knee_beta_r of knee_angle_r" in n for n in notes)
    assert "knee_beta_r" not in read_model_names(path).dofs
    _bodies_follow_the_knee_as_in_opensim(osim, path, xml, ("knee_angle_r", "knee_beta_r"))


@pytest.mark.parametrize("disabled", ["false", "true"])
def test_another_constraint_is_a_located_error_unless_disabled(scone_files, tmp_path, disabled):
    """Constraints used to be ignored without a word: an enforced one the importer does not read (a WeldConstraint)
    is now a located error; a disabled one is left out with a note."""
    text = (scone_files / "Tutorials3/models/H0918v3.osim").read_text()
    cs = text.index("<ConstraintSet>")
    weld = f'<WeldConstraint name="glue"><isDisabled>{disabled}</isDisabled></WeldConstraint>'
    path = write(tmp_path / "weld.osim",
                 text[:cs] + f"<ConstraintSet><objects>{weld}</objects>" + text[text.index("</ConstraintSet>", cs):])
    if disabled == "false":
        with pytest.raises(SconeError, match="WeldConstraint glue is not supported") as e:
            osim_to_mjcf(path)
        assert e.value.loc.line == text[:cs].count("\n") + 1
    else:
        assert any("WeldConstraint glue is not enforced" in n for n in osim_to_mjcf(path)[1])

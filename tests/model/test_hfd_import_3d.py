"""Hyfydy .hfd import of a 3D model (SCONE's H1922v2n: 19 coordinates, 22 muscles) onto scone-py's plant.

The conventions tested here are the importer's (docs/models.md, "3D models"): a 6-DOF root (slides x, y, z, hinges
about z, x, y), one hinge per rotation with a dof, nested about z, x, y, and an inverted dof source (``-hip_rx_l``)
as the hinge's axis turned round, so that equal coordinates on both sides give mirror-image poses."""
from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from scone_py.core.errors import SconeError
from scone_py.dsl.parser import load_file
from scone_py.model.hfd import hfd_import, hfd_to_mjcf
from scone_py.model.mjcf import load_mjcf
from tests.conftest import write

COORDINATES = ["pelvis_tx", "pelvis_ty", "pelvis_tz", "pelvis_tilt", "pelvis_list", "pelvis_rotation",
               "hip_flexion_r", "hip_adduction_r", "hip_rotation_r", "knee_angle_r", "ankle_angle_r",
               "hip_flexion_l", "hip_adduction_l", "hip_rotation_l", "knee_angle_l", "ankle_angle_l",
               "lumbar_extension", "lumbar_bending", "lumbar_rotation"]


@pytest.fixture(scope="module")
def h1922():
    from tests.conftest import SCENARIOS

    path = SCENARIOS / "Examples3/models/H1922v2n.hfd"
    if not path.is_file():
        pytest.skip(f"SCONE's 3D model not found at {path} (set SCONE_PY_SHARED to the shared folder)")
    text, notes = hfd_import(path)
    return path, load_mjcf("H1922v2n", xml=text), notes


def _vec(node):
    return np.array([float(node.get(k).value) if node.get(k) is not None else 0.0 for k in "xyz"])


def _hfd_kinematics(path):
    """Each body's joint (parent, pos_in_parent, pos_in_child, rotations with their coordinate and sign) and each
    muscle's path points, read from the .hfd with the parser alone."""
    model = load_file(path).get("model")
    dofs = {}
    for d in model.select("dof"):
        src = d.get("source").value
        dofs[src.lstrip("-")] = (d.get("name").value, -1.0 if src.startswith("-") else 1.0)
    joints = {}
    for b in model.select("body"):
        j = b.get("joint")
        if j is not None:
            joints[b.get("name").value] = (j.get("parent").value, _vec(j.get("pos_in_parent")),
                                           _vec(j.get("pos_in_child")), j.get("name").value)
    paths = {}
    for m in model.select("point_path_muscle"):
        paths[m.get("name").value] = [(pt.get("body").value, _vec(pt.get("pos"))) for pt in m.get("path").children]
    return dofs, joints, paths


def _rotation(q, dofs, owner):
    """Intrinsic z-x-y rotation of a joint (or the root) from the coordinates ``q`` (name -> rad)."""
    angles = []
    for ax in "zxy":
        side = owner[-2:] if owner.endswith(("_r", "_l")) else ""
        src = (owner[:-2] if side else owner) + f"_r{ax}" + side
        name, sign = dofs.get(src, (None, 1.0))
        angles.append(sign * q.get(name, 0.0))
    return Rotation.from_euler("ZXY", angles)


def _world(body, q, dofs, joints, cache):
    """Rotation and position of ``body``'s frame (its centre of mass) in the world."""
    if body in cache:
        return cache[body]
    if body not in joints:  # the root: its translation coordinates, then its rotation
        out = (_rotation(q, dofs, body), np.array([q["pelvis_tx"], q["pelvis_ty"], q["pelvis_tz"]]))
    else:
        parent, pin, pic, joint = joints[body]
        rp, xp = _world(parent, q, dofs, joints, cache)
        r = rp * _rotation(q, dofs, joint)
        out = (r, xp + rp.apply(pin) - r.apply(pic))
    cache[body] = out
    return out


def test_structure_and_notes(h1922):
    path, pm, notes = h1922
    m = pm.mj
    assert [m.joint(i).name for i in range(m.njnt)] == COORDINATES
    assert m.nq == m.nv == 19 and len(pm.muscles) == 22 and m.nbody == 9
    masses = {b.get("name").value: float(b.get("mass").value) for b in load_file(path).get("model").select("body")}
    for name, mass in masses.items():
        if mass > 0:
            assert m.body_mass[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)] == pytest.approx(mass)
    # Hyfydy's limits on every rotation with a dof: hip rotation's zero range is a 20 N m/rad spring, and the left
    # hip adduction's limits (-20..45 deg about +x) read in the inverted coordinate (-45..20)
    lim = {x.coordinate: x.params[:3].tolist() for x in pm.limit_forces}
    assert lim["hip_rotation_r"] == [0.0, 0.0, 20.0] and lim["hip_adduction_l"] == [-45.0, 20.0, 20.0]
    assert lim["hip_adduction_r"] == [-45.0, 20.0, 20.0] and lim["lumbar_bending"] == [-10.0, 10.0, 500.0]
    text = "\n".join(notes)
    assert "knee_r (x, y)" in text and "joint_motor lumbar_motor" in text and "display geometry only" in text


def test_path_lengths_equal_an_independent_forward_kinematics(h1922):
    """MuJoCo's MTU lengths of the imported model against the .hfd's joints and path points composed with scipy
    (intrinsic z-x-y per joint) at 50 random poses: equal to 1e-12 m."""
    path, pm, _ = h1922
    m, d = pm.mj, mujoco.MjData(pm.mj)
    dofs, joints, paths = _hfd_kinematics(path)
    rng = np.random.default_rng(7)
    for _ in range(50):
        q = {name: rng.uniform(-0.6, 0.6) for name in COORDINATES}
        q["pelvis_ty"] = 1.0
        for i, name in enumerate(COORDINATES):
            d.qpos[m.jnt_qposadr[i]] = q[name]
        mujoco.mj_fwdPosition(m, d)
        cache: dict = {}
        for k, muscle in enumerate(pm.muscles):
            points = []
            for body, local in paths[muscle]:
                r, x = _world(body, q, dofs, joints, cache)
                points.append(x + r.apply(local))
            length = sum(np.linalg.norm(b - a) for a, b in zip(points, points[1:]))
            assert d.actuator_length[k] == pytest.approx(length, abs=1e-12)


def test_equal_coordinates_on_both_sides_are_a_mirror_pose(h1922):
    """With the inverted left sources, the same hip, knee and ankle values on both sides (pelvis and lumbar in the
    sagittal plane) give mirror images: every right muscle as long as its left twin, contact spheres mirrored."""
    _, pm, _ = h1922
    m, d = pm.mj, mujoco.MjData(pm.mj)
    rng = np.random.default_rng(11)
    idx = {m.joint(i).name: m.jnt_qposadr[i] for i in range(m.njnt)}
    for _ in range(20):
        d.qpos[:] = 0.0
        d.qpos[idx["pelvis_ty"]] = 1.0
        d.qpos[idx["pelvis_tilt"]] = rng.uniform(-0.3, 0.3)
        d.qpos[idx["lumbar_extension"]] = rng.uniform(-0.5, 0.1)
        for c in ("hip_flexion", "hip_adduction", "hip_rotation", "knee_angle", "ankle_angle"):
            d.qpos[idx[c + "_r"]] = d.qpos[idx[c + "_l"]] = rng.uniform(-0.5, 0.5)
        mujoco.mj_fwdPosition(m, d)
        for k, muscle in enumerate(pm.muscles):
            if muscle.endswith("_r"):
                twin = pm.muscles.index(muscle[:-2] + "_l")
                assert d.actuator_length[k] == pytest.approx(d.actuator_length[twin], abs=1e-12)
        pos = {s.name: d.site_xpos[s.site] for s in pm.spheres}
        for name, x in pos.items():
            if name.endswith("_r"):
                mirror = pos[name[:-2] + "_l"] * np.array([1.0, 1.0, -1.0])
                assert np.abs(x - mirror).max() < 1e-12


def test_a_symmetric_passive_drop_stays_in_the_sagittal_plane(h1922):
    """Dropped from a symmetric pose with equal excitations, the model moves in its sagittal plane only: contact,
    friction, muscles and limits act symmetrically (lateral coordinates stay below 1e-9 over 0.3 s)."""
    from scone_py.plant.plant import Plant

    _, pm, _ = h1922
    pl = Plant(pm, nsim=1, nthread=1)
    q = np.zeros(pm.mj.nq)
    q[1], q[3] = 0.95, -0.1
    pl.set_state(qpos=q[None], activation=np.full((1, pl.n_muscles), 0.05))
    pl.excitation[:] = 0.05
    pl.step(int(round(0.3 / pm.mj.opt.timestep)))
    lateral = [COORDINATES.index(c) for c in ("pelvis_tz", "pelvis_list", "pelvis_rotation", "lumbar_bending",
                                               "lumbar_rotation")]
    assert np.abs(pl.qpos[0, lateral]).max() < 1e-9
    assert pl.qpos[0, 1] < 0.95  # it did fall onto its feet
    r = [COORDINATES.index(c + "_r") for c in ("hip_flexion", "hip_adduction", "hip_rotation", "knee_angle")]
    left = [COORDINATES.index(c + "_l") for c in ("hip_flexion", "hip_adduction", "hip_rotation", "knee_angle")]
    assert np.abs(pl.qpos[0, r] - pl.qpos[0, left]).max() < 1e-9


def test_a_3d_rotation_without_a_dof_is_a_located_error(tmp_path):
    # a pelvis with all six root dofs and a leg whose hip has a range about x (line 4) but only a flexion dof
    root = " ".join(f"dof {{ name = {a} source = pelvis_{a} }}" for a in ("rz", "rx", "ry", "tx", "ty", "tz"))
    bad = write(tmp_path / "b.hfd", "model {\n"
                "body { name = ground mass = 0 inertia { x = 0 y = 0 z = 0 } }\n"
                "body { name = pelvis mass = 1 inertia { x = 1 y = 1 z = 1 } }\n"
                "body { name = leg mass = 1 inertia { x = 1 y = 1 z = 1 } joint { name = hip parent = pelvis "
                "pos_in_parent = [ 0 0 0 ] pos_in_child = [ 0 0 0 ] limits { x = -10..10 y = 0..0 z = -30..30 } } }\n"
                f"{root}\ndof {{ name = hip_flexion source = hip_rz }}\n}}\n")
    with pytest.raises(SconeError) as e:
        hfd_to_mjcf(bad)
    assert "rotates about x" in e.value.message and "source = hip_rx" in e.value.message
    assert e.value.loc.line == 4


def test_convert_command_prints_the_importers_notes(h1922, tmp_path, capsys):
    from scone_py.cli import main

    path, _, _ = h1922
    out = tmp_path / "H1922v2n.xml"
    assert main(["convert", str(path), "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    # capsules, welded rotations, the joint motor, and the joint stiffness left unapplied (rigid joints)
    assert printed.count("note: ") == 4 and "welded" in printed and "not applied" in printed and out.is_file()
    assert load_mjcf(out).mj.nq == 19


def test_each_contact_sphere_keeps_its_own_radius_stiffness(h1922):
    """H1922's feet have a heel of radius 0.03 m and toes of 0.02 m in one force each: each sphere's OpenSim-form
    stiffness is Hyfydy's material stiffness (11006.4) converted with its own radius, k = 3 / (4 sqrt(r)) k^1.5
    (reference/model.md 2.3), so that the heel is not as stiff as a toe."""
    _, pm, _ = h1922
    k_hfd = 11006.4
    for s in pm.spheres:
        assert s.params[0] == pytest.approx(3.0 / (4.0 * np.sqrt(s.radius)) * k_hfd ** 1.5, rel=1e-9), s.name
    radii = {s.name: s.radius for s in pm.spheres}
    assert radii["heel_r"] == 0.03 and radii["toe_lat_r"] == 0.02

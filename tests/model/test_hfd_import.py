"""Hyfydy .hfd import against scone-py's own MJCF models (same model, Hyfydy's COM-centred frames)."""
from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from scone_py.cli import main
from scone_py.core.errors import SconeError
from scone_py.model.hfd import hfd_to_mjcf
from scone_py.model.mjcf import load_mjcf
from tests.conftest import REPO, write

MODELS = REPO / "scenarios" / "models"


@pytest.mark.parametrize("name", ["H0918v3", "H0914v3"])
def test_hfd_import_equals_the_own_model(scone_files, name):
    imp = load_mjcf("x", xml=hfd_to_mjcf(scone_files / f"Tutorials3/models/{name}.hfd"))
    own = load_mjcf(MODELS / f"{name}.xml")
    a, b = imp.mj, own.mj
    assert [a.joint(i).name for i in range(a.njnt)] == [b.joint(i).name for i in range(b.njnt)]
    assert imp.muscles == own.muscles
    # masses and inertias body by body
    for i in range(1, b.nbody):
        j = mujoco.mj_name2id(a, mujoco.mjtObj.mjOBJ_BODY, b.body(i).name)
        assert a.body_mass[j] == pytest.approx(b.body_mass[i])
        assert a.body_inertia[j] == pytest.approx(b.body_inertia[i])
    # muscle parameters (the .hfd carries no max_contraction_velocity or minimum_activation: SCONE's 10 and 0.01)
    assert np.allclose(imp.muscle_params, own.muscle_params)
    # contact: Hyfydy's stiffness converted back to OpenSim's (model.md 2.3), friction coefficients equal
    s_imp, s_own = imp.spheres[0], own.spheres[0]
    assert s_imp.params[0] == pytest.approx(5e6, rel=1e-5) and s_imp.radius == s_own.radius
    assert s_imp.params[2:4].tolist() == s_own.params[2:4].tolist() == [0.9, 0.6]
    # the files really differ in: viscous friction (OpenSim 0.6, Hyfydy none) and transition velocity (0.15 / 0.1)
    assert (s_imp.params[4], s_own.params[4]) == (0.0, 0.6)
    # same MTU lengths at random poses: joint frames and path points agree
    da, db = mujoco.MjData(a), mujoco.MjData(b)
    rng = np.random.default_rng(3)
    for _ in range(100):
        for i in range(2, b.njnt):
            v = rng.uniform(*b.jnt_range[i])
            da.qpos[a.jnt_qposadr[i]] = db.qpos[b.jnt_qposadr[i]] = v
        mujoco.mj_fwdPosition(a, da)
        mujoco.mj_fwdPosition(b, db)
        assert np.abs(da.actuator_length - db.actuator_length).max() < 1e-10
    # joint limits: Hyfydy's law on hip, knee and ankle; the knee's 114.592 N m/rad is OpenSim's 2 N m/deg
    knee = next(x for x in imp.limit_forces if x.coordinate == "knee_angle_r")
    assert knee.params[:4].tolist() == [-120.0, -5.0, 114.592, 2.86479]
    assert knee.params[2] == pytest.approx(2.0 * 180 / math.pi, rel=1e-5)
    assert {x.coordinate for x in imp.limit_forces} >= {"hip_flexion_r", "ankle_angle_l"}


def test_hyfydy_limit_torque():
    from scone_py.model.limits import hyfydy_limit_torque

    prm = np.array([-120.0, -5.0, 114.592, 2.86479, 0, 0])
    q = math.radians(5.0)  # 10 degrees beyond the upper limit
    assert hyfydy_limit_torque(q, 0.0, prm) == pytest.approx(-114.592 * math.radians(10))
    # moving further out (+0.5 rad/s) increases the torque by (1 + 2.86479 * 0.5)
    assert hyfydy_limit_torque(q, 0.5, prm) == pytest.approx(-114.592 * math.radians(10) * (1 + 2.86479 * 0.5))
    q = math.radians(-125.0)  # below the lower limit, moving further down
    assert hyfydy_limit_torque(q, -0.5, prm) == pytest.approx(114.592 * math.radians(5) * (1 + 2.86479 * 0.5))
    assert hyfydy_limit_torque(math.radians(-60), 3.0, prm) == 0.0


def test_convert_command(scone_files, tmp_path, capsys):
    out = tmp_path / "h.xml"
    assert main(["convert", str(scone_files / "Tutorials3/models/H0918v3.hfd"), "-o", str(out)]) == 0
    m = mujoco.MjModel.from_xml_path(str(out))  # plain MuJoCo opens it
    assert m.nu == 18 and sum(m.body_mass) == pytest.approx(74.5314)
    assert main(["convert", str(scone_files / "Tutorials3/models/H0918v3.hfd").replace(".hfd", ".par"),
                 "-o", str(out)]) == 2  # neither .hfd nor .osim (and never a file beside SCONE's)


def test_unsupported_hfd_features_are_located_errors(tmp_path):
    bad = write(tmp_path / "b.hfd", """model {
        body { name = ground mass = 0 inertia { x = 0 y = 0 z = 0 } }
        body { name = pelvis mass = 1 inertia { x = 1 y = 1 z = 1 } }
        body { name = leg mass = 1 inertia { x = 1 y = 1 z = 1 }
            joint { name = hip parent = pelvis pos_in_parent { x = 0 y = 0 z = 0 } pos_in_child { x = 0 y = 0 z = 0 }
                    limits { x = -10..10 y = 0..0 z = -30..30 } } }
        dof { name = tilt source = pelvis_rz } dof { name = tx source = pelvis_tx } dof { name = ty source = pelvis_ty }
    }""")
    with pytest.raises(SconeError) as e:
        hfd_to_mjcf(bad)
    assert "planar models" in e.value.message and e.value.loc.line == 5


def test_scone_tutorial_hyfydy_scenario_runs_unedited(scone_files, tmp_path, capsys):
    # Tutorial 4a (ModelHyfydy, H0918v3.hfd) with SCONE's optimised parameters: it simulates on scone-py's plant
    import json

    par = scone_files / "Tutorials3/init/H0918GaitRS2Hfd4.par"
    scenario = scone_files / "Tutorials3/Tutorial 4a - Gait - Hyfydy.scone"
    assert main(["evaluate", str(par), "--scenario", str(scenario), "--json", "--strict", "-r", str(tmp_path),
                 "CmaOptimizer.SimulationObjective.max_duration=0.5"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["sim_time"] > 0 and math.isfinite(out["fitness"])


def _ground_edit(scone_files, tmp_path, edit: str, name: str):
    """SCONE's H0918v3.hfd with its ground plane's ``ori`` or ``pos`` replaced."""
    text = (scone_files / "Tutorials3/models/H0918v3.hfd").read_text()
    start = text.index("type = plane")
    head, tail = text[:start], text[start:]
    key = "ori { x = 0 y = 0 z = -90 }" if edit.startswith("ori") else "pos { x = 0 y = 0 z = 0 }"
    assert key in tail
    return write(tmp_path / name, head + tail.replace(key, edit, 1))


def test_a_raised_or_sideways_ground_is_refused(scone_files, tmp_path):
    for edit in ("pos { x = 0 y = 0.1 z = 0 }", "ori { x = 0 y = 10 z = -90 }"):
        bad = _ground_edit(scone_files, tmp_path, edit, "bad.hfd")
        with pytest.raises(SconeError) as e:
            hfd_to_mjcf(bad)
        assert "offset from the origin or tilted out of the sagittal plane" in e.value.message
        assert e.value.loc.line > 300


def test_a_sloped_ground_is_level_ground_with_gravity_turned(scone_files, tmp_path):
    """SCONE's Tutorial 4d slope (the ground plane turned 5 deg, ori z = -95): the model dropped passively onto it
    moves as the same model on level ground with gravity turned by the slope, seen from the slope: its contact is
    computed in the plane's frame. From SCONE's standing pose (its initial state file, no load fitting) the pelvis
    and every coordinate agree within 1e-6 over 0.4 s of settling onto the slope."""
    from scone_py.simulation.batch import BatchSimulation

    angle = math.radians(-5.0)
    slope = _ground_edit(scone_files, tmp_path, "ori { x = 0 y = 0 z = -95 }", "slope.hfd")
    level_text = (scone_files / "Tutorials3/models/H0918v3.hfd").read_text()
    g = 9.81
    gx, gy = -g * math.sin(angle), -g * math.cos(angle)  # R(-angle) (0, -g): gravity seen from the slope
    assert "gravity" not in level_text  # the default (0, -9.81, 0)
    level = write(tmp_path / "level.hfd", level_text.replace("model {", f"model {{\n\tgravity {{ x = {gx!r} y = "
                                                                     f"{gy!r} z = 0 }}", 1))
    sims = []
    for f in (slope, level):
        sc = write(tmp_path / f"{f.stem}.scone", f"""CmaOptimizer {{ SimulationObjective {{ max_duration = 0.4
            ModelHyfydy {{ model_file = {f} initial_load = 0 fixed_control_step_size = 0.005
                state_init_file = {scone_files / "Tutorials3/init/InitStateStand.zml"} }}
            BalanceMeasure {{ termination_height = 0.01 }} }} }}""")
        sims.append(BatchSimulation(sc, [{}], copies=False))
    a, b = sims
    ca, sa = math.cos(-angle), math.sin(-angle)  # R(-angle): world of a -> world of b
    q = a.plant.qpos[0].copy()
    dofs = a.dofs
    ix, iy, it = (a.qpos_adr[dofs.index(n)] for n in ("pelvis_tx", "pelvis_ty", "pelvis_tilt"))
    body = a.plant.model.mj.body_pos[mujoco.mj_name2id(a.plant.model.mj, mujoco.mjtObj.mjOBJ_BODY, "pelvis")]
    wx, wy = body[0] + q[ix], body[1] + q[iy]
    q[ix], q[iy] = ca * wx - sa * wy - body[0], sa * wx + ca * wy - body[1]
    q[it] += -angle
    b.plant.set_state(qpos=q[None, :], qvel=a.plant.qvel.copy(), activation=a.plant.activation.copy())
    for _ in range(80):
        a.step()
        b.step()
    qa, qb = a.plant.qpos[0], b.plant.qpos[0]
    wx, wy = body[0] + qa[ix], body[1] + qa[iy]
    np.testing.assert_allclose([ca * wx - sa * wy - body[0], sa * wx + ca * wy - body[1], qa[it] - angle],
                               [qb[ix], qb[iy], qb[it]], atol=1e-6)
    others = [a.qpos_adr[k] for k, n in enumerate(dofs) if not n.startswith("pelvis")]
    np.testing.assert_allclose(qa[others], qb[others], atol=1e-6)
    assert abs(qa[ix] - a.trajectory.qpos[0][0, ix]) > 1e-3  # it moved: fell and slid


def test_joint_point_path_muscles_and_unnamed_geometry_import(scone_files, tmp_path):
    """Hyfydy's joint_point_path_muscle (a point path muscle whose force Hyfydy applies as joint torques: on rigid
    joints the same generalised force) imports as a point path muscle, with a note; an unnamed geometry (Hyfydy
    allows one; SCONE's Benchmarks/230119.H1922v7b3UT box has none) is called geometry<index>. Same MTU lengths and
    contact as the unedited model."""
    from scone_py.model.hfd import hfd_import

    text = (scone_files / "Tutorials3/models/H0918v3.hfd").read_text()
    first = text.index("point_path_muscle")
    edited = text[:first] + "joint_" + text[first:]
    start = edited.index("name = heel_r")
    edited = edited[:start] + edited[start + len("name = heel_r"):]
    f = write(tmp_path / "H0918v3.hfd", edited)
    mjcf, notes = hfd_import(f)
    assert any("joint_point_path_muscle" in n and "rigid joints" in n for n in notes)
    original = hfd_to_mjcf(scone_files / "Tutorials3/models/H0918v3.hfd")
    index = next(i for i, g in enumerate(text.split("geometry {")[1:]) if "name = heel_r" in g)
    assert f'name="geometry{index}"' in mjcf and 'name="heel_r"' not in mjcf
    assert mjcf.replace(f"geometry{index}", "heel_r") == original

"""The batched plant: lockstep simulation, forces applied where the kernels say, muscle equilibrium at start."""
from __future__ import annotations

import numpy as np
import pytest

from scone_py.model import muscles as mus
from scone_py.model.mjcf import load_mjcf
from scone_py.plant.plant import Plant
from tests.conftest import REPO

MODEL = REPO / "scenarios" / "models" / "H0918v3.xml"


@pytest.fixture(scope="module")
def model():
    return load_mjcf(MODEL)


def standing(model, nsim):
    pl = Plant(model, nsim=nsim, nthread=1)
    q = np.zeros(9)
    q[1] = 0.94  # pelvis_ty: heels just touching
    pl.set_state(qpos=np.tile(q, (nsim, 1)), activation=np.full((nsim, pl.n_muscles), 0.2))
    return pl


def test_identical_simulations_stay_identical_and_match_a_single_one(model):
    pl = standing(model, 4)
    pl.excitation[:] = 0.3
    pl.excitation[3, 5] = 0.9  # one simulation differs
    pl.step(300)
    assert np.array_equal(pl.qpos[0], pl.qpos[1]) and np.array_equal(pl.qpos[0], pl.qpos[2])
    assert not np.array_equal(pl.qpos[0], pl.qpos[3])
    one = standing(model, 1)
    one.excitation[:] = 0.3
    one.step(300)
    assert np.array_equal(one.qpos[0], pl.qpos[0])
    assert np.array_equal(one.activation[0], pl.activation[0])


def test_equilibrated_muscles_start_with_zero_fibre_velocity(model):
    pl = standing(model, 2)
    pl.excitation[:] = pl.activation  # no activation change
    pl.compute_forces()
    vel = pl.muscle_channel(mus.OUT_FIBER_VELOCITY)
    force = pl.tendon_force
    loaded = force > 1.0
    assert loaded.any() and np.abs(vel[loaded]).max() < 1e-6
    # the tendon forces drive the joints: the kernel's generalised muscle force (-J^T F from the path points) is
    # part of the applied force (which here holds nothing else: the knees are inside their limits)
    assert np.abs(pl.muscle_qfrc).max() > 10.0
    assert np.allclose(pl.muscle_qfrc, pl.muscle_moment(), rtol=0, atol=1e-9)
    assert np.allclose(pl.qfrc_applied, pl.muscle_qfrc + pl.limit_torque(), rtol=0, atol=1e-12)


def test_contact_force_and_moment_are_applied_to_the_foot(model):
    pl = standing(model, 1)
    q = pl.qpos[0].copy()
    q[1] -= 0.01  # push the feet 1 cm into the ground
    pl.set_state(qpos=q[None], qvel=np.zeros((1, 9)))
    pl.compute_forces()
    calcn_r = next(s.body for s in model.spheres if s.name == "heel_r")
    spheres = [i for i, s in enumerate(model.spheres) if s.body == calcn_r]
    total = sum(pl.contact_out[0, i, :3] for i in spheres)
    assert total[1] > 100 and np.allclose(pl.xfrc_applied[0, calcn_r, :3], total)
    com = pl.xipos[0, calcn_r]
    moment = sum(np.cross(pl.contact_out[0, i, 3:6] - com, pl.contact_out[0, i, :3]) for i in spheres)
    assert np.allclose(pl.xfrc_applied[0, calcn_r, 3:], moment)
    grf = pl.ground_reaction()[0]
    assert pl.force_names == ["foot_r", "foot_l"] and np.allclose(grf[0], total)


def test_knee_limit_force_reaches_the_knee(model):
    pl = standing(model, 1)
    q = pl.qpos[0].copy()
    knee = model.joint_index("knee_angle_r")
    q[model.mj.jnt_qposadr[knee]] = np.radians(5.0)  # 10 deg beyond the -5 deg limit
    pl.set_state(qpos=q[None])
    pl.compute_forces()
    dof = model.mj.jnt_dofadr[knee]
    assert pl.limit_torque()[0, dof] == pytest.approx(-20.0)  # 2 N m/deg
    assert pl.qfrc_applied[0, dof] == pytest.approx(-20.0 + pl.muscle_qfrc[0, dof])  # with the muscles' moment


def test_stages_the_plant_does_not_use_are_skipped_without_changing_a_step():
    """With the Hunt-Crossley contact the model has no MuJoCo contacts or constraints: collision detection and the
    constraint solver are disabled (mjcf.skip_unused_stages), and 200 steps of a walking-like state come out the
    same to the last bit as with them. MuJoCo's own contact keeps both."""
    import mujoco

    pm = load_mjcf(MODEL)
    flags = mujoco.mjtDisableBit
    assert pm.mj.opt.disableflags & int(flags.mjDSBL_CONTACT) and pm.mj.opt.disableflags & int(flags.mjDSBL_CONSTRAINT)
    assert load_mjcf(MODEL, contact_model="mujoco").mj.opt.disableflags == 0
    runs = []
    for disable in (pm.mj.opt.disableflags, 0):
        pm.mj.opt.disableflags = disable
        pl = standing(pm, 2)
        pl.qvel[:, 0] = 1.2  # walking forwards, the heels sliding
        pl.excitation[:] = 0.4
        pl.step(200)
        runs.append(np.concatenate([pl.qpos.ravel(), pl.qvel.ravel(), pl.contact_out[..., :3].ravel()]))
    assert np.array_equal(runs[0], runs[1])
    assert np.abs(runs[0][-12:]).max() > 0  # the feet touch the ground: there is contact to get right


def test_a_model_with_joint_ranges_keeps_the_constraint_solver(tmp_path):
    import mujoco

    text = MODEL.read_text()
    limited = text.replace('<joint name="knee_angle_r"', '<joint name="knee_angle_r" limited="true"', 1)
    assert limited != text
    path = tmp_path / "limited.xml"
    path.write_text(limited)
    pm = load_mjcf(path)
    assert not pm.mj.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)


def test_a_spline_knees_muscle_moment_is_about_its_coordinate():
    """Human0914 (SCONE 1.x's model: its knees translate along quartic fits of splines of the knee angle, joints
    coupled by equality constraints): the muscles' moment about knee_angle_r for a unit tendon force is minus the
    total derivative of the MTU length along the coupling, dL/dtheta with the translations following (central
    differences, h = 1e-5 rad, off the splines' knots, to 1e-8 m), as OpenSim's moment about a coordinate is; the
    hinge's own part alone misses the translations' share by over a millimetre for the vasti."""
    import mujoco

    from scone_py.model.mjcf import couple_joints

    pm = load_mjcf(REPO / "scenarios" / "models" / "Human0914.xml")
    m = pm.mj
    knee = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "knee_angle_r")
    angles, h = np.array([-1.55, -0.95, -0.35, 0.07]), 1e-5  # off the splines' knots
    q = np.tile(m.key_qpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "default")], (3 * angles.size, 1))
    q[:, m.jnt_qposadr[knee]] = (angles[:, None] + np.array([-h, 0.0, h])).ravel()
    couple_joints(m, q)
    pl = Plant(pm, nsim=q.shape[0])
    assert pl.coupled
    pl.set_state(qpos=q, qvel=np.zeros((q.shape[0], m.nv)), activation=np.full((q.shape[0], pl.n_muscles), 0.3))
    pl.update_sensors()
    length = pl.mtu_length.reshape(angles.size, 3, pl.n_muscles)
    slope = (length[:, 2] - length[:, 0]) / (2 * h)  # dL/dtheta per pose and muscle
    out = pl.muscle_out.reshape(q.shape[0], pl.n_muscles, mus.N_OUT)
    dof = m.jnt_dofadr[knee]
    hinge_gap = {}
    for k, name in enumerate(pm.muscles):
        out[:, :, mus.OUT_TENDON_FORCE] = 0.0
        out[:, k, mus.OUT_TENDON_FORCE] = 1.0
        moment = pl.muscle_moment()[1::3, dof]
        assert moment == pytest.approx(-slope[:, k], abs=1e-8), name
        hinge_gap[name] = np.abs(pl._dof_muscle_moment()[1::3, dof] - moment).max()
    assert hinge_gap["vasti_r"] > 1e-3 and hinge_gap["soleus_r"] == 0.0

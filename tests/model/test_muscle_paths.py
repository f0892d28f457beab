"""Muscle paths computed by the plant's kernel (mjcf.MusclePaths, plant.path_lengths / path_generalized_force).

For paths of fixed via points the plant steps the model without the muscles' MuJoCo tendons and actuators (they are
about half of MuJoCo's step) and computes each MTU length and the muscles' generalised force itself. The
specification is MuJoCo's own spatial tendon: length = the sum of the distances between consecutive sites, force on
the joints = -J^T F with J the tendon Jacobian (what a tendon actuator with ctrl = F applies).
"""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

from scone_py.model.mjcf import load_mjcf
from scone_py.plant.plant import Plant
from tests.conftest import REPO

MODEL = REPO / "scenarios" / "models" / "H0918v3.xml"


def random_poses(mj, n, seed=0):
    """n poses inside the joint ranges (pelvis translations as loaded)."""
    rng = np.random.default_rng(seed)
    q = np.tile(mj.qpos0, (n, 1))
    for j in range(3, mj.njnt):
        lo, hi = mj.jnt_range[j]
        q[:, mj.jnt_qposadr[j]] = rng.uniform(lo, hi, n)
    q[:, 1] = 0.94
    q[:, 2] = rng.uniform(-0.3, 0.3, n)
    return q


def test_the_plant_steps_the_model_without_the_muscle_tendons():
    pm = load_mjcf(MODEL)
    assert pm.paths is not None and pm.mj.ntendon == 18 and pm.mj.nu == 18
    pl = Plant(pm, nsim=1)
    assert pl.mj is pm.mj_plant and pl.mj.ntendon == 0 and pl.mj.nu == 0
    assert (pl.mj.nbody, pl.mj.njnt, pl.mj.nsite, pl.mj.nsensordata) == (pm.mj.nbody, pm.mj.njnt, pm.mj.nsite,
                                                                          pm.mj.nsensordata)
    # 18 muscles with 2 to 4 via points each, 54 in all
    assert pm.paths.start.size == 19 and pm.paths.points.shape == (54, 6)
    assert (pm.paths.points[:, 2] == 0).all() and pm.paths.functions.shape == (0, 5)  # every point fixed


def test_lengths_and_joint_forces_equal_mujocos_tendons_at_100_poses():
    pm = load_mjcf(MODEL)
    n = 100
    q = random_poses(pm.mj, n)
    pl = Plant(pm, nsim=n)
    pl.set_state(qpos=q, qvel=np.zeros((n, pm.mj.nv)), activation=np.full((n, pl.n_muscles), 0.5))
    pl.update_sensors()
    moment = pl.muscle_moment()
    d = mujoco.MjData(pm.mj)
    worst_length = worst_force = 0.0
    for s in range(n):
        d.qpos[:] = q[s]
        d.ctrl[:pl.n_muscles] = pl.tendon_force[s]
        mujoco.mj_forward(pm.mj, d)
        worst_length = max(worst_length, np.abs(pl.mtu_length[s] - d.actuator_length[:pl.n_muscles]).max())
        worst_force = max(worst_force, np.abs(moment[s] - d.qfrc_actuator).max() / np.abs(d.qfrc_actuator).max())
        assert np.allclose(pl.muscle_qfrc[s], moment[s], rtol=0, atol=1e-9)  # what the step applied
    assert np.abs(pl.tendon_force).max() > 100.0  # real forces
    assert worst_length < 1e-12  # m: the same sums of distances
    assert worst_force < 1e-12  # relative to the largest generalised force


def test_motion_equals_mujocos_tendons_to_rounding():
    """400 steps (0.2 s) from a walking-like state, feet sliding on the ground: the kernel's paths against MuJoCo's
    tendons and actuators on the same model."""
    runs = []
    for kernel in (True, False):
        pm = load_mjcf(MODEL)
        if not kernel:
            pm.mj_plant = None  # step the loaded model: MuJoCo computes the paths
        pl = Plant(pm, nsim=2)
        assert (pl.paths is not None) == kernel
        q = random_poses(pm.mj, 2, seed=4) * 0.3 + pm.mj.qpos0 * 0.7
        q[:, 1] = 0.93
        pl.set_state(qpos=q, qvel=np.tile([1.2] + [0.0] * 8, (2, 1)), activation=np.full((2, pl.n_muscles), 0.3))
        pl.excitation[:] = 0.4
        pl.step(400)
        runs.append((pl.qpos.copy(), pl.fiber_length.copy(), pl.contact_out[..., :3].sum()))
    assert np.abs(runs[0][2]) > 100  # in contact with the ground
    assert np.abs(runs[0][0] - runs[1][0]).max() < 1e-9
    assert np.abs(runs[0][1] - runs[1][1]).max() < 1e-9


def test_a_model_that_refers_to_a_muscle_tendon_keeps_mujocos_tendons(tmp_path):
    """A tendon sensor on a muscle's tendon needs MuJoCo's tendon: the plant then steps the loaded model."""
    xml = MODEL.read_text().replace("</mujoco>", '  <sensor><tendonpos name="sol" tendon="soleus_r"/></sensor>\n'
                                                 "</mujoco>")
    path = tmp_path / "with_sensor.xml"
    path.write_text(xml)
    pm = load_mjcf(path)
    assert pm.paths is None and pm.mj_plant is None
    pl = Plant(pm, nsim=1)
    assert pl.mj is pm.mj and pl.paths is None
    pl.set_state(qpos=random_poses(pm.mj, 1))
    pl.update_sensors()
    assert np.array_equal(pl.mtu_length, pl.actuator_length[:, :pl.n_muscles])
    assert np.array_equal(pl.ctrl[:, :pl.n_muscles], pl.tendon_force)  # the actuators carry the tendon forces


def test_mass_changes_after_loading_reach_the_stepped_model():
    """AddedMass and body-mass scaling change the loaded model's masses (and mj_setConst): the plant's model gets
    them, with its derived constants."""
    pm = load_mjcf(MODEL)
    b = mujoco.mj_name2id(pm.mj, mujoco.mjtObj.mjOBJ_BODY, "tibia_r")
    pm.mj.body_mass[b] += 0.7
    pm.mj.opt.timestep = 0.00025
    mujoco.mj_setConst(pm.mj, mujoco.MjData(pm.mj))
    pl = Plant(pm, nsim=1)
    assert pl.mj.body_mass[b] == pytest.approx(pm.mj.body_mass[b])
    assert np.array_equal(pl.mj.body_subtreemass, pm.mj.body_subtreemass)
    assert pl.mj.opt.timestep == 0.00025 and pl.dt == 0.00025

"""MuJoCo's own foot contact as a model option (``contact_model = mujoco``), next to the default Hunt-Crossley law."""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

from scone_py.core.errors import SconeError
from scone_py.model import contact as hc
from scone_py.model.mjcf import load_mjcf
from scone_py.plant.compile import fix_initial_load, total_contact_force
from scone_py.plant.plant import Plant
from scone_py.scenario.init import par_point
from scone_py.scenario.load import load_scenario
from scone_py.simulation.batch import BatchSimulation
from tests.conftest import REPO, STABILITY_FIRST_RS2_PAR

MODEL = REPO / "scenarios" / "models" / "H0918v3.xml"
GAIT = REPO / "scenarios" / "gait"
OPTION = "CmaOptimizer.SimulationObjective.ModelMuJoCo.contact_model=mujoco"


@pytest.fixture(scope="module")
def model():
    return load_mjcf(MODEL, contact_model="mujoco")


def test_only_sphere_ground_pairs_collide_with_the_hunt_crossley_friction(model):
    mj = model.mj
    default = load_mjcf(MODEL).mj
    assert not default.geom_contype.any() and not default.geom_conaffinity.any()  # the default: scone-py's contact
    plane = [g for g in range(mj.ngeom) if mj.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE]
    assert len(plane) == 1 and mj.geom_contype[plane[0]] == 0 and mj.geom_conaffinity[plane[0]] == 1
    mu = model.spheres[0].params[hc.PARAM_COLUMNS.index("dynamic_friction")]
    for s in model.spheres:
        g = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, s.name)
        assert (mj.geom_contype[g], mj.geom_conaffinity[g]) == (1, 0)  # spheres never collide with each other
        assert mj.geom_friction[g, 0] == mu and s.contact_sensor >= 0
    assert mj.geom_friction[plane[0], 0] == mu


def test_contact_out_is_the_ground_force_mujoco_solves_for(model):
    """contact_out (from the contact sensors) against mj_contactForce of every contact, rotated out of its frame."""
    pl = Plant(model, nsim=1)
    q = model.mj.qpos0.copy()
    q[1] = 0.90  # feet pressed into the ground
    pl.set_state(qpos=q[None], activation=np.full((1, pl.n_muscles), 0.05))
    d = mujoco.MjData(model.mj)
    d.qpos[:] = q
    mujoco.mj_forward(model.mj, d)
    assert d.ncon >= 4
    total = np.zeros(3)
    for i in range(d.ncon):
        c = d.contact[i]
        f = np.zeros(6)
        mujoco.mj_contactForce(model.mj, d, i, f)
        world = c.frame.reshape(3, 3).T @ f[:3]  # force of geom1 (the ground) on geom2 (the sphere)
        assert model.mj.geom_type[c.geom[0]] == mujoco.mjtGeom.mjGEOM_PLANE
        total += world
    measured = pl.contact_out[0, :, :3].sum(axis=0)
    assert total[1] > 100  # pushes the feet up
    np.testing.assert_allclose(measured, total, rtol=1e-9, atol=1e-9)
    assert pl.contact_out[0, :, 6].all()


def test_initial_load_reaches_its_target_with_mujoco_contact(model):
    """SCONE's initial_load search (pelvis height for one body weight on the feet) with MuJoCo's contact forces."""
    q = model.mj.qpos0.copy()
    q[1] = 0.95
    qpos, ok = fix_initial_load(model, q, np.zeros(model.mj.nv), "pelvis_ty", 1.0)
    assert ok is True
    d = mujoco.MjData(model.mj)
    d.qpos[:] = qpos
    weight = model.mass * abs(model.mj.opt.gravity[1])
    assert abs(total_contact_force(model, d) - weight) / weight <= 0.1  # SCONE's 10 % tolerance


def test_a_walking_gait_runs_on_mujoco_contact_and_its_feet_carry_the_body():
    """Over whole strides the mean vertical ground force equals body weight (momentum balance), whatever the
    contact law; the stability-first RS2 gait keeps walking for the 5 s simulated here."""
    sc = GAIT / "H0918v3_RS2.scone"
    params = load_scenario(sc).params
    values = par_point(params, STABILITY_FIRST_RS2_PAR)
    sim = BatchSimulation(sc, [values], overrides=[OPTION, "CmaOptimizer.SimulationObjective.max_duration=5"])
    assert sim.plant.mujoco_contact
    grf_y = []
    for _ in range(int(round(5.0 / sim.control_step))):
        sim.step()
        grf_y.append(sim.plant.contact_out[0, :, 1].sum())
    assert sim.running[0]  # did not fall
    weight = sim.plant.model.mass * abs(sim.plant.model.mj.opt.gravity[1])
    mean = np.mean(grf_y[len(grf_y) // 5:])
    assert abs(mean - weight) / weight < 0.05


def test_an_unknown_contact_model_is_a_located_error():
    with pytest.raises(SconeError) as e:
        load_scenario(GAIT / "H0918v3_RS2.scone",
                      overrides=["CmaOptimizer.SimulationObjective.ModelMuJoCo.contact_model=bullet"])
    assert "contact_model" in str(e.value) and "hunt_crossley" in str(e.value)


def test_the_integration_step_is_a_model_option_and_must_divide_the_control_step():
    """contact_model = mujoco at a 2.5 ms step (docs/models.md): the stability-first gait still walks its first 5 s."""
    sc = GAIT / "H0918v3_RS2.scone"
    params = load_scenario(sc).params
    values = par_point(params, STABILITY_FIRST_RS2_PAR)
    step = "CmaOptimizer.SimulationObjective.ModelMuJoCo.integration_step="
    sim = BatchSimulation(sc, [values], overrides=[OPTION, step + "0.0025"])
    assert sim.plant.dt == 0.0025 and sim.substeps == 2
    sim.run(5.0)
    assert sim.running[0] and sim.time >= 5.0 - 1e-9
    with pytest.raises(SconeError) as e:
        BatchSimulation(sc, [values], overrides=[step + "0.003"])
    assert "not a multiple of the integration step" in str(e.value) and "fixed_control_step_size" in str(e.value)

"""scone-py's MJCF H0918v3 against OpenSim 4.6 on SCONE's H0918v3.osim: MTU lengths and moment arms at random
poses (issue acceptance: within 0.1 mm and 1 mm), masses, and the MJCF's custom data."""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

from scone_py.model.mjcf import load_mjcf
from scone_py.scenario.model_names import read_model_names
from tests.conftest import REPO, opensim_or_skip

MODELS = REPO / "scenarios" / "models"


def test_models_load_in_plain_mujoco_with_the_h0918_mass():
    for name, n in (("H0918v3", 18), ("H0914v3", 14)):
        m = mujoco.MjModel.from_xml_path(str(MODELS / f"{name}.xml"))
        assert m.nu == n and m.ntendon == n and m.nq == 9
        # reference/model.md 2: talus and toes removed, 8 bodies, 74.5314 kg
        assert sum(m.body_mass) == pytest.approx(74.5314, abs=1e-9)


def test_custom_data_is_read():
    pm = load_mjcf(MODELS / "H0918v3.xml")
    i = pm.muscles.index("soleus_r")
    assert pm.muscle_params[i].tolist() == [3549, 0.044, 0.248, 0.4939, 10, 0.01]
    assert [s.name for s in pm.spheres] == ["heel_r", "toe_r", "heel_l", "toe_l"]
    assert pm.spheres[0].params.tolist() == [5e6, 1, 0.9, 0.6, 0.6, 0.15] and pm.spheres[0].radius == 0.03
    assert [(x.coordinate, x.params.tolist()) for x in pm.limit_forces] == [
        ("knee_angle_r", [-5, 2, -120, 2, 0.5, 0.01]), ("knee_angle_l", [-5, 2, -120, 2, 0.5, 0.01])]


def test_names_reader_understands_scone_py_mjcf():
    n = read_model_names(MODELS / "H0918v3.xml")
    assert n.dofs[:3] == ["pelvis_tx", "pelvis_ty", "pelvis_tilt"] and len(n.muscles) == 18
    assert [leg.foot_body for leg in n.legs()] == ["calcn_l", "calcn_r"]


@pytest.fixture(scope="module")
def opensim():
    osim = opensim_or_skip()
    osim.Logger.setLevelString("error")
    return osim


@pytest.mark.parametrize("model", ["H0918v3", "H0914v3"])
def test_mtu_lengths_and_moment_arms_match_opensim(scone_files, opensim, model):
    om = opensim.Model(str(scone_files / f"Tutorials3/models/{model}.osim"))
    state = om.initSystem()
    coords, muscles = om.getCoordinateSet(), om.getMuscles()
    m = mujoco.MjModel.from_xml_path(str(MODELS / f"{model}.xml"))
    d = mujoco.MjData(m)
    joints = [m.joint(i).name for i in range(m.njnt)]
    rng = np.random.default_rng(2026)
    moment = np.zeros((m.nu, m.nv))
    max_dl = max_dma = 0.0
    for _ in range(100):
        for i, name in enumerate(joints):
            lo, hi = m.jnt_range[i]
            v = rng.uniform(-0.5, 0.5) if name in ("pelvis_tx", "pelvis_ty") else rng.uniform(lo, hi)
            d.qpos[m.jnt_qposadr[i]] = v
            coords.get(name).setValue(state, v, False)
        om.realizePosition(state)
        mujoco.mj_fwdPosition(m, d)
        mujoco.mju_sparse2dense(moment, d.actuator_moment, d.moment_rownnz, d.moment_rowadr, d.moment_colind)
        for j in range(muscles.getSize()):
            mu = muscles.get(j)
            a = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, mu.getName())
            max_dl = max(max_dl, abs(mu.getLength(state) - d.actuator_length[a]))
            for i, name in enumerate(joints[2:], start=2):
                ma = mu.computeMomentArm(state, coords.get(name))
                max_dma = max(max_dma, abs(ma - (-moment[a, m.jnt_dofadr[i]])))
    assert max_dl < 1e-4      # 0.1 mm
    assert max_dma < 1e-3     # 1 mm


def isometric_differences(scone_files, opensim, family):
    """(100 poses, 18 muscles) tendon force differences to OpenSim's Millard equilibrium at full activation [Fmax]."""
    from scone_py.model import muscles as mus

    pm = load_mjcf(MODELS / "H0918v3.xml")
    pm.muscle_curves = family
    tables = pm.curve_tables()
    m, d = pm.mj, mujoco.MjData(pm.mj)
    om = opensim.Model(str(scone_files / "Tutorials3/models/H0918v3.osim"))
    state = om.initSystem()
    coords, muscles = om.getCoordinateSet(), om.getMuscles()
    joints = [m.joint(i).name for i in range(m.njnt)]
    rng = np.random.default_rng(7)
    diffs = np.zeros((100, len(pm.muscles)))
    for k in range(100):
        for i, name in enumerate(joints):
            lo, hi = m.jnt_range[i]
            v = 0.0 if name in ("pelvis_tx", "pelvis_ty") else rng.uniform(lo, hi)
            d.qpos[m.jnt_qposadr[i]] = v
            coords.get(name).setValue(state, v, False)
        for j in range(muscles.getSize()):
            muscles.get(j).setActivation(state, 1.0)
        om.equilibrateMuscles(state)
        om.realizeDynamics(state)
        mujoco.mj_fwdPosition(m, d)
        L = d.actuator_length[:len(pm.muscles)].copy()
        ours = mus.isometric_tendon_force(L, np.ones_like(L), pm.muscle_params, mus.CURVE_FAMILIES[family], tables)
        for j in range(muscles.getSize()):
            mu = muscles.get(j)
            i = pm.muscles.index(mu.getName())
            diffs[k, i] = (ours[i] - mu.getTendonForce(state)) / mu.getMaxIsometricForce()
    return diffs


def test_millard_isometric_force_matches_opensim(scone_files, opensim):
    """Issue acceptance: mean within 0.04 Fmax and max within 0.15 Fmax per muscle, 100 random poses. Measured
    0.022 and 0.090; the largest differences are poses where OpenSim holds the fibre at its minimum normalised
    length 0.4441 and scone-py's equilibrium shortens further (docs/models.md, examined 2026-12-21)."""
    diffs = np.abs(isometric_differences(scone_files, opensim, "millard2012"))
    assert diffs.mean(axis=0).max() < 0.04
    assert diffs.max() < 0.15


def test_m2012fast_isometric_force_against_opensim_millard(scone_files, opensim):
    """The m2012fast curves against OpenSim's Millard equilibrium at full activation, 100 random poses.

    Measured (docs/models.md): mean |dF| 0.009-0.043 Fmax per muscle, max 0.133 Fmax; the bounds guard them."""
    diffs = np.abs(isometric_differences(scone_files, opensim, "m2012fast"))
    assert diffs.mean(axis=0).max() < 0.05
    assert diffs.max() < 0.15

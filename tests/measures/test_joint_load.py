"""JointLoadMeasure: |joint reaction force| / body weight (SCONE's Joint::GetLoad), muscles acting at their path
points. Checked against MuJoCo's own Newton-Euler pass at the state each integration step starts from:
mj_rnePostConstraint's cfrc_int, the force the parent transmits to the child's subtree, where MuJoCo applies the
spatial tendons' forces at their path points (cfrc_ext) as Hyfydy applies muscle forces; so it is the joint
reaction force itself, computed independently of the measure's subtree balance."""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

from scone_py.core.errors import SconeError
from scone_py.measures.base import walk
from scone_py.measures.body import JointLoadRT
from scone_py.scenario.load import load_scenario
from scone_py.simulation.batch import BatchSimulation
from tests.conftest import REPO, write

GAIT = REPO / "scenarios" / "gait"
SCENARIO = f"""CmaOptimizer {{
	SimulationObjective {{
		max_duration = 1.5
		ModelMuJoCo {{
			model_file = {REPO}/scenarios/models/H0918v3.xml
			state_init_file = {GAIT}/init/H0918v3_walk_state.zml
			initial_state_offset = 0~0.01<-0.5,0.5>
			initial_state_offset_exclude = "*_tx;*_ty;*_u"
			initial_load = 1
			fixed_control_step_size = 0.005
		}}
		<< {REPO}/scenarios/controllers/H0918v3_RS2.scone >>
		CompositeMeasure {{
			GaitMeasure {{ name = Gait weight = 100 threshold = 0.05 termination_height = 0.85 min_velocity = 1.0 }}
			JointLoadMeasure {{ name = Knee joint = knee_r max = 0 abs_penalty = 1 mode = highest }}
			JointLoadMeasure {{ name = Ankle joint = ankle_l max = 2 abs_penalty = 1 }}
		}}
	}}
}}
"""


def reference_load(m: JointLoadRT, mj, state: dict, bw) -> float:
    """|F_J| / BW at a state (qpos, qvel) with the forces applied from it (ctrl: tendon forces, xfrc, qfrc)."""
    d = mujoco.MjData(mj)
    d.qpos[:], d.qvel[:], d.ctrl[:] = state["q"], state["v"], state["ctrl"]
    d.xfrc_applied[:], d.qfrc_applied[:] = state["xfrc"], state["qfrc"]
    mujoco.mj_forward(mj, d)
    mujoco.mj_rnePostConstraint(mj, d)
    child = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, m.child)
    return float(np.linalg.norm(d.cfrc_int[child, 3:]) / bw)


def test_joint_load_matches_mujocos_newton_euler_pass(tmp_path):
    path = write(tmp_path / "load.scone", SCENARIO)
    sim = BatchSimulation(path, [{}])
    measures = [m for m in walk(sim.measure) if isinstance(m, JointLoadRT)]
    assert [m.child for m in measures] == ["tibia_r", "calcn_l"]
    knee = measures[0]
    assert knee.owner.size > 0  # vasti, hamstrings, gastrocnemius, ... cross the knee
    mj, plant = sim.plant.model.mj, sim.plant
    snapshot = {}

    def keep_state(k, mask):
        if k == sim.substeps - 1:  # the state the control step's last integration step starts from
            snapshot["q"], snapshot["v"] = plant.qpos[0].copy(), plant.qvel[0].copy()
        if k == sim.substeps:  # the forces that step applied (the simulation recomputes them after the step)
            # the loaded model's tendon actuators carry the tendon forces (the plant applied them as the
            # generalised force muscle_qfrc, without MuJoCo's tendons)
            ctrl = np.zeros(mj.nu)
            ctrl[:plant.n_muscles] = plant.tendon_force[0]
            snapshot.update(ctrl=ctrl, xfrc=plant.xfrc_applied[0].copy(),
                            qfrc=plant.qfrc_applied[0] - plant.muscle_qfrc[0])

    plant.substep_hooks.insert(0, keep_state)
    errors, loads = [], []
    for _ in range(240):  # 1.2 s: stance, push-off and swing of both legs
        sim.step()
        if not sim.running[0]:
            break
        for m in measures:
            ref = reference_load(m, mj, snapshot, sim.bw)
            errors.append(abs(m.load[0] - ref))
            loads.append(ref)
    loads = np.array(loads)
    assert loads.max() > 2.0  # a real load: several body weights at the knee in stance
    # the measure's acceleration is the COM velocity change over the 0.5 ms step (first order in the step);
    # measured 2026-12-13: largest difference 0.0046 BW at a 5.36 BW peak
    assert max(errors) < 0.002 * loads.max()
    f = sim.fitness()
    assert np.isfinite(f[0])


def test_joint_load_needs_a_known_joint(tmp_path):
    with pytest.raises(SconeError, match="no joint 'kne_r'") as e:
        load_scenario(write(tmp_path / "bad.scone", SCENARIO.replace("joint = knee_r", "joint = kne_r")))
    assert "knee_r" in (e.value.hint or "")

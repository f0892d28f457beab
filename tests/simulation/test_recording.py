"""scone_py.simulation.recording: SCONE's channels of a simulation."""
from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import REPO

STUDY = REPO / "scenarios" / "studies" / "equinus_negative_stiffness_afo"


def test_a_spline_knees_recorded_muscle_moment_is_about_its_coordinate():
    """Seed 002 on Human0914 (its knees' translations follow the knee angle): the recorded
    ``knee_angle_r.muscle_moment`` is the muscles' moment about the knee coordinate, the translations' share included
    (Plant.muscle_moment): at the recorded poses (the translations where the soft coupling held them) and tendon
    forces the plant gives the recorded value to 1e-9 N m, and the hinge's own part differs from it (the recorder's
    bound row, which leaves the couplings out, is not taken for such a model)."""
    import mujoco

    import scone_py
    from scone_py.model import muscles as mus
    from scone_py.model.mjcf import load_mjcf
    from scone_py.plant.plant import Plant

    ev = scone_py.evaluate(STUDY / "unimpaired_f0914.scone", STUDY / "init" / "f0914_gait10.par",
                           overrides=["CmaOptimizer.SimulationObjective.max_duration=0.3"])
    ch = ev.channels
    pm = load_mjcf(REPO / "scenarios" / "models" / "Human0914.xml")
    m = pm.mj
    rows = np.linspace(5, ch["time"].size - 1, 4).astype(int)
    q = np.zeros((rows.size, m.nq))
    for j in range(m.njnt):
        q[:, m.jnt_qposadr[j]] = ch[m.joint(j).name][rows]
    pl = Plant(pm, nsim=rows.size)
    pl.set_state(qpos=q, qvel=np.zeros((rows.size, m.nv)), activation=np.full((rows.size, pl.n_muscles), 0.3))
    pl.update_sensors()
    out = pl.muscle_out.reshape(rows.size, pl.n_muscles, mus.N_OUT)
    for k, name in enumerate(pm.muscles):
        out[:, k, mus.OUT_TENDON_FORCE] = ch[f"{name}.force"][rows]
    dof = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "knee_angle_r")]
    recorded = ch["knee_angle_r.muscle_moment"][rows]
    assert pl.muscle_moment()[:, dof] == pytest.approx(recorded, abs=1e-9)
    assert np.abs(pl._dof_muscle_moment()[:, dof] - recorded).max() > 0.1  # N m: the translations' share


def test_mechanical_work_on_a_spline_knee_counts_each_coordinate_once(tmp_path):
    """MechanicalWork (sum over the coordinates of |muscle moment x velocity|) on Human0914: the coordinates are the
    joints that follow no other, the knee's moment with its translations' share; the effort is the time average of
    that sum from the recorded channels (0.3 s of SCONE 1.x's gait; 0.5 % apart: the measure samples every 1 ms
    control step, the channels at 100 Hz), and not the sum that counts the translations' forces again."""
    import scone_py
    from scone_py.model.mjcf import joint_couplings, load_mjcf

    text = (STUDY / "unimpaired_f0914.scone").read_text()
    text = text.replace("<< ../../measures/seed002_equinus_objective.scone >>",
                        "CompositeMeasure { EffortMeasure { name = E measure_type = MechanicalWork } }")
    for rel in ("../../models/", "../../controllers/", "init/"):
        text = text.replace(rel, str((STUDY / rel).resolve()) + "/")
    path = tmp_path / "work.scone"
    path.write_text(text)
    ev = scone_py.evaluate(path, STUDY / "init" / "f0914_gait10.par",
                           overrides=["CmaOptimizer.SimulationObjective.max_duration=0.3"])
    raw = ev.measures["CompositeMeasure"]["children"]["E"]["raw"]
    m = load_mjcf(REPO / "scenarios" / "models" / "Human0914.xml").mj
    following = {m.joint(j1).name for j1, _, _ in joint_couplings(m)}
    assert following
    ch, t = ev.channels, ev.channels["time"]
    dofs = [k[:-len(".muscle_moment")] for k in ch if k.endswith(".muscle_moment")]

    def average(names):
        y = sum(np.abs(ch[d + ".muscle_moment"] * ch[d + "_u"]) for d in names)
        return np.trapezoid(y, t) / (t[-1] - t[0])

    assert raw == pytest.approx(average([d for d in dofs if d not in following]), rel=0.02)
    assert raw != pytest.approx(average(dofs), rel=0.1)  # 14 % more

"""SCONE's 3D gait (Examples3 ``Gait3D - H1922 - Hyfydy.scone``) on scone-py's plant: the joint motor that the torso
reflexes drive, and how long SCONE's optimised parameters walk (issue 32; docs/fidelity.md, "3D gait")."""
from __future__ import annotations

import numpy as np
import pytest

from scone_py.devices import laws
from tests.conftest import SCENARIOS

SCENARIO = SCENARIOS / "Examples3" / "Gait3D - H1922 - Hyfydy.scone"
PAR = SCENARIOS / "Examples3" / "init" / "H1922GaitRS2Hfd4.par"
QUIET = ["CmaOptimizer.SimulationObjective.CompositeController.NoiseController.proportional_noise=0"]


@pytest.fixture(scope="module")
def sim():
    if not SCENARIO.is_file():
        pytest.skip(f"SCONE's 3D gait scenario not found at {SCENARIO} (set SCONE_PY_SHARED to the shared folder)")
    from scone_py.core.parfile import read_par
    from scone_py.scenario.init import values_from_par
    from scone_py.scenario.load import load_scenario
    from scone_py.simulation.batch import BatchSimulation

    sc = load_scenario(SCENARIO, overrides=QUIET)
    point = dict(zip(sc.params.names(), values_from_par(sc.params, read_par(PAR), str(PAR)).values))
    s = BatchSimulation(SCENARIO, [point], overrides=QUIET, record=100.0)
    s.run(0.3)
    return s


def test_the_torso_reflexes_drive_the_lumbar_motor(sim):
    """Each BodyOrientationReflex's output is its coordinate's motor input [N m]: the motor's moment is that input
    minus the motor's damping (20 N m s/rad in H1922v2n.hfd) times the coordinate's speed."""
    pl = sim.plant
    motors = [sim.plant.devices.names[i] for i in pl.devices.motor_rows()]
    assert motors == ["lumbar_extension_motor", "lumbar_bending_motor", "lumbar_rotation_motor"]
    names = sim.controller.reflex_names
    out = sim._reflex_out[0]
    params = pl._device_params[0, pl.devices.motor_rows()]
    for k, coordinate in enumerate(("lumbar_extension", "lumbar_bending", "lumbar_rotation")):
        rows = [r for r, n in enumerate(names) if n == f"{coordinate}-torso"]
        assert len(rows) == 1 and params[k, laws.MOTOR_INPUT] == pytest.approx(out[rows].sum(), abs=1e-12)
        assert params[k, laws.MOTOR_INPUT] != 0.0
    rec = sim.recorder.arrays(0)
    moment, speed = rec["lumbar_extension_motor.moment"], rec["lumbar_extension_u"]
    # the recorded moment is the last computed step's; the input is this control step's, so compare the motor law
    # at the recorded state with the input the moment was computed from: moment + 20 speed is that input
    inputs = moment + 20.0 * speed
    assert np.abs(moment).max() > 1.0 and np.abs(inputs).max() > 1.0
    assert np.abs(rec["lumbar_extension_motor.power"] - moment * speed).max() < 1e-9
    # the out-of-plane channels of a 3D recording: sideways GRF and centre of pressure per leg, com_z
    for leg in ("leg0_l", "leg1_r"):
        assert f"{leg}.grf_z" in rec and f"{leg}.cop_z" in rec
    assert "com_z" in rec and np.abs(rec["com_z"]).max() < 0.2
    # SCONE's initial state starts in right stance with the right foot near the midline (hip adducted 0.05 rad,
    # pelvis listed 0.056 rad): its centre of pressure 2.4 cm right of the origin; the unloaded left leg's is zero
    assert rec["leg1_r.cop_z"][0] == pytest.approx(0.024, abs=0.002) and rec["leg0_l.cop_z"][0] == 0.0
    assert np.abs(rec["leg1_r.cop_z"]).max() < 0.1 and np.abs(rec["leg1_r.grf_z"]).max() > 1.0


def test_the_swing_reflexes_read_the_other_femurs_roll_mirrored_on_the_left_as_scone(sim):
    """H1922RS2v3's swing glut_med / add_mag reflexes read ``femur_o`` about x. SCONE's sensor takes the body's side
    (``Sensors.cpp`` GetSensorSide, SCONE 2.0.6 on) and mirrors a left one (``Side.h``: the x and y Euler angles
    negated, the angular velocity's axis with x and y negated): so the right leg's reflexes read femur_l's roll
    negated and the left leg's read femur_r's as it is, the same value for both legs in a mirror-symmetric gait."""
    import mujoco

    ch = sim.controller.channels
    femurs = {b.body: b for b in ch.body_sensors if b.body.startswith("femur")}
    assert set(femurs) == {"femur_l", "femur_r"}
    assert femurs["femur_l"].scale == -1.0 and femurs["femur_l"].axis == (-1.0, -0.0, 0.0)
    assert femurs["femur_r"].scale == 1.0 and femurs["femur_r"].axis == (1.0, 0.0, 0.0)
    torso = [b for b in ch.body_sensors if b.body == "torso"]
    assert torso and all(b.scale == 1.0 for b in torso)  # TorsoBO1v3 has no side (dual_sided = 0)
    frame = np.zeros((1, ch.size))
    sim._body_sensors(frame)
    mj, batch = sim.plant.model.mj, sim.plant.batch
    for name, sign in (("femur_l", -1.0), ("femur_r", 1.0)):
        b = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, name)
        R = batch.bind("xmat")[0, b].reshape(3, 3)
        roll = np.arctan2(-R[1, 2], R[1, 1])  # the x angle of the YZX Euler angles (xo::euler_yzx_from_quat)
        rate = R[:, 0] @ batch.bind("cvel")[0, b, :3]  # angular velocity about the body's x axis, world frame
        assert abs(roll) > 1e-3
        assert frame[0, ch.body(femurs[name], 0)] == pytest.approx(sign * roll, abs=1e-12)
        assert frame[0, ch.body(femurs[name], 1)] == pytest.approx(sign * rate, abs=1e-12)


def test_scone_3d_gait_replay_walks_as_far_as_measured():
    """SCONE's optimised 3D gait, unedited: measured 2.370 s (1.94 m) before falling since the left orientation
    sensors are mirrored as SCONE's (2.765 s, 1.70 m before); Hyfydy walks it 20 s. The floor guards today's state
    while the difference is found (issue 32 asks for 10 s and more)."""
    if not SCENARIO.is_file():
        pytest.skip(f"SCONE's 3D gait scenario not found at {SCENARIO}")
    from scone_py import api

    ev = api.evaluate(SCENARIO, PAR, record=False)
    assert ev.fell and 2.3 <= ev.sim_time < 20.0 and ev.distance > 1.8


def test_3d_models_default_to_the_per_sphere_friction():
    """The per-foot friction schemes move a foot's spheres as one point mass, which in 3D ignores the foot's turn
    about the vertical: with them SCONE's 3D gait yawed to -4.2 rad within 2 s, and since the left orientation
    sensors are mirrored to -1.26 rad, falling at 1.43 s, where the per-sphere scheme turns it at most 0.59 rad and it
    falls at 2.37 s (docs/fidelity.md). 3D models take the per-sphere semi_implicit scheme; the planar imports keep
    the exponential one."""
    if not SCENARIO.is_file():
        pytest.skip(f"SCONE's 3D gait scenario not found at {SCENARIO}")
    from scone_py import api
    from scone_py.plant.compile import compile_model
    from scone_py.scenario.load import load_scenario

    pm3, _ = compile_model(load_scenario(SCENARIO).model)
    assert pm3.is_3d() and pm3.friction_integration == "semi_implicit"
    pm2, _ = compile_model(load_scenario(SCENARIOS / "Examples3" / "Gait2D - H0918 - Hyfydy.scone").model)
    assert not pm2.is_3d() and pm2.friction_integration == "exponential"
    ev = api.evaluate(SCENARIO, PAR, record=True,
                      overrides=["CmaOptimizer.SimulationObjective.ModelHyfydy.friction_integration=exponential"])
    default = api.evaluate(SCENARIO, PAR, record=True)
    assert ev.channels["pelvis_rotation"].min() < -1.0 < -0.8 < default.channels["pelvis_rotation"].min()
    assert ev.sim_time < default.sim_time - 0.5


def test_the_replay_camera_follows_the_pelvis_sideways_and_the_grf_arrows_lean():
    """render / report of a 3D recording: the camera looks at the pelvis's forward and sideways position, and a
    stance leg's GRF arrow starts at its recorded centre of pressure, its sideways component included."""
    if not SCENARIO.is_file():
        pytest.skip(f"SCONE's 3D gait scenario not found at {SCENARIO}")
    import mujoco

    from scone_py import api, playback
    from scone_py.plant.compile import compile_model
    from scone_py.scenario.load import load_scenario

    ev = api.evaluate(SCENARIO, PAR, overrides=["CmaOptimizer.SimulationObjective.max_duration=1.0"])
    replay = playback.Replay(compile_model(load_scenario(SCENARIO).model)[0].mj, ev.channels)
    replay.set_time(0.9)
    cam = replay.camera()
    assert cam.lookat[2] == pytest.approx(replay.data.xpos[replay.pelvis, 2]) and abs(cam.lookat[2]) > 0.05
    scene = mujoco.MjvScene(replay.mj, maxgeom=100)
    replay.add_grf_arrows(scene, 0.9)
    assert scene.ngeom >= 1
    loaded = [leg for leg in replay.legs if np.interp(0.9, replay.time, ev.channels[f"{leg}.grf_norm_y"]) > 0.01]
    start = scene.geoms[0].pos
    assert start[2] == pytest.approx(np.interp(0.9, replay.time, ev.channels[f"{loaded[0]}.cop_z"]), abs=0.03)

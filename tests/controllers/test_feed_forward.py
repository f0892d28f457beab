"""FeedForwardController with SCONE's function blocks, and SequentialController (each child in its time window, on
a clock that starts with it): values computed by hand from the functions' definitions (SCONE's
PieceWiseConstantFunction, PieceWiseLinearFunction on xo's piecewise functions, Polynomial, SineWave)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import scone_py
from scone_py.controllers import runtime as rt
from tests.conftest import REPO

X = np.array([0.0, 0.2, 0.5])
Y = np.array([0.1, 0.5, 0.3])


@pytest.mark.parametrize("t,expected", [(-1.0, 0.1), (0.0, 0.1), (0.1, 0.1), (0.2, 0.5), (0.4, 0.5), (0.5, 0.3),
                                        (2.0, 0.3)])
def test_piecewise_constant(t, expected):
    assert rt._function_value(0, 3, False, X, Y, t) == expected


@pytest.mark.parametrize("t,expected,flat", [
    (0.1, 0.3, False), (0.35, 0.4, False), (0.5, 0.3, False),
    (-0.1, 0.1 - 0.1 * (0.4 / 0.2), False),      # extrapolated along the first segment
    (0.8, 0.3 + 0.3 * (-0.2 / 0.3), False),      # and along the last
    (-0.1, 0.1, True), (0.8, 0.3, True),         # flat_extrapolation: clamped to the points' range
])
def test_piecewise_linear(t, expected, flat):
    assert rt._function_value(1, 3, flat, X, Y, t) == pytest.approx(expected)


def test_polynomial_and_sine():
    c = np.array([0.1, -0.2, 0.5])
    assert rt._function_value(2, 3, False, X, c, 0.7) == pytest.approx(0.1 - 0.2 * 0.7 + 0.5 * 0.49)
    sine = np.array([0.3, 2.0, 0.4, 0.5])  # amplitude, frequency, phase, offset
    expected = 0.5 + 0.3 * math.sin(2 * math.pi * 2 * 0.15 + 0.4)
    assert rt._function_value(3, 4, False, X, sine, 0.15) == pytest.approx(expected)


def scenario(tmp_path, controller: str, duration: float = 0.6):
    models = REPO / "scenarios" / "models"
    f = tmp_path / "ff.scone"
    f.write_text(f"""CmaOptimizer {{ SimulationObjective {{ max_duration = {duration}
	ModelMuJoCo {{ model_file = {models / 'H0918v3.xml'} fixed_control_step_size = 0.005 }}
	{controller}
	GaitMeasure {{ min_velocity = 0 termination_height = 0 }}
}} }}""")
    return f


def test_feed_forward_excitation_follows_its_function(tmp_path):
    f = scenario(tmp_path, "FeedForwardController { include = \"tib_ant_*;soleus_*\" PieceWiseLinear { "
                           "control_points = 3 control_point_y = 0.3~0.01<0,1> control_point_dt = 0.2~0.01<0.1,1> } }")
    sc = scone_py.load(f)
    names = [p.name for p in sc.params]
    # symmetric: one function per muscle pair, SCONE's names, in the model's muscle order (soleus before tib_ant)
    assert names == ["soleus.Y0", "soleus.DT0", "soleus.Y1", "soleus.DT1", "soleus.Y2",
                     "tib_ant.Y0", "tib_ant.DT0", "tib_ant.Y1", "tib_ant.DT1", "tib_ant.Y2"]
    values = {"tib_ant.Y0": 0.1, "tib_ant.DT0": 0.2, "tib_ant.Y1": 0.5, "tib_ant.DT1": 0.3, "tib_ant.Y2": 0.3,
              "soleus.Y0": 0.9, "soleus.DT0": 0.4, "soleus.Y1": 0.2, "soleus.DT1": 0.4, "soleus.Y2": 0.0}
    ch = scone_py.evaluate(sc, values=values).channels
    t_control = ch["time"] - 0.005  # the recorded excitation was computed at the start of the last control step
    ok = t_control >= 0
    for side in "lr":
        tib = np.interp(t_control, [0.0, 0.2, 0.5], [0.1, 0.5, 0.3])  # within [0, 0.5], then the last segment
        tib = np.where(t_control > 0.5, 0.3 + (t_control - 0.5) * (0.3 - 0.5) / 0.3, tib)
        sol = np.interp(t_control, [0.0, 0.4, 0.8], [0.9, 0.2, 0.0])
        amin = 0.01  # the excitation is clamped to the muscle's activation range
        assert ch[f"tib_ant_{side}.excitation"][ok] == pytest.approx(np.clip(tib, amin, 1)[ok], abs=1e-12)
        assert ch[f"soleus_{side}.excitation"][ok] == pytest.approx(np.clip(sol, amin, 1)[ok], abs=1e-12)
        assert np.all(ch[f"vasti_{side}.excitation"][ok] == amin)  # not driven


def test_sequential_controller_switches_children_and_restarts_their_clock(tmp_path):
    f = scenario(tmp_path, """SequentialController {
		transition_intervals = [ 0.3~0.01<0.1,1> ]
		FeedForwardController { include = vasti_r PieceWiseConstant { control_points = 1 control_point_y = 0.2 } }
		FeedForwardController { include = vasti_r Polynomial { degree = 1 coefficient0 = 0.4 coefficient1 = 1 } }
	}""")
    names = [p["name"] for p in scone_py.parameters(scone_py.load(f))]
    assert names == ["transition1"]
    ch = scone_py.evaluate(f, values={"transition1": 0.3}).channels
    t = ch["time"] - 0.005
    u = ch["vasti_r.excitation"]
    first, second = (t >= 0) & (t < 0.3 - 1e-9), t >= 0.3 - 1e-9
    assert u[first] == pytest.approx(0.2)
    # the second child's clock starts at 0.3 s: 0.4 + (t - 0.3)
    assert u[second] == pytest.approx(np.minimum(0.4 + (t[second] - 0.3), 1.0), abs=1e-12)
    assert ch["vasti_l.excitation"][t >= 0] == pytest.approx(0.01)  # only the right vasti is driven


def test_a_constant_function_drives_its_actuators_with_its_value(tmp_path):
    """SCONE's ConstantFunction (`Constant { value = ... }`, Examples3's Interactive Demo): a parameter named value
    under the actuator's prefix, the excitation that value throughout."""
    f = scenario(tmp_path, "FeedForwardController { include = \"vasti_*\" Constant { value = 0.3~0.01<0,1> } }")
    sc = scone_py.load(f)
    assert [p.name for p in sc.params] == ["vasti.value"]  # symmetric: one function for the pair
    ch = scone_py.evaluate(sc, values={"vasti.value": 0.42}).channels
    t = ch["time"] - 0.005
    for side in "lr":
        assert ch[f"vasti_{side}.excitation"][t >= 0] == pytest.approx(0.42, abs=1e-12)
    fixed = scenario(tmp_path, "FeedForwardController { include = vasti_r ConstantFunction { value = 0.25 } }")
    assert scone_py.parameters(scone_py.load(fixed)) == []  # a plain number is no parameter
    assert scone_py.evaluate(fixed).channels["vasti_r.excitation"][t >= 0] == pytest.approx(0.25, abs=1e-12)


def test_controller_start_and_stop_time(tmp_path):
    f = scenario(tmp_path, "FeedForwardController { include = vasti_r start_time = 0.1 stop_time = 0.4 "
                           "PieceWiseConstant { control_points = 1 control_point_y = 0.5 } }")
    ch = scone_py.evaluate(f).channels
    t = ch["time"] - 0.005
    on = (t >= 0.1 - 1e-9) & (t < 0.4 - 1e-9)
    assert ch["vasti_r.excitation"][on] == pytest.approx(0.5)
    assert ch["vasti_r.excitation"][(t >= 0) & ~on] == pytest.approx(0.01)


def test_feed_forward_in_a_gait_state_runs_on_the_time_since_its_state_began(tmp_path):
    """SCONE's ConditionalController children see the time since their state became active."""
    from scone_py.controllers.runtime import SWING
    from scone_py.simulation.batch import BatchSimulation

    gait = REPO / "scenarios" / "gait" / "init" / "H0918v3_walk_state.zml"
    f = scenario(tmp_path, """GaitStateController { symmetric = 1 ConditionalControllers {
		ConditionalController { states = "Swing" FeedForwardController { include = "tib_ant*" PieceWiseLinear {
			control_points = 2 control_point_y = 0.2~0.01<0,1> control_point_dt = 0.1~0.01<0.01,1>
			flat_extrapolation = 1 } } }
	} }""", duration=1.0)
    f.write_text(f.read_text().replace("fixed_control_step_size = 0.005",
                                       f"fixed_control_step_size = 0.005 state_init_file = {gait} initial_load = 1"))
    sc = scone_py.load(f)
    names = [p.name for p in sc.params]
    assert [n.split(".", 1)[1] for n in names] == ["tib_ant.Y0", "tib_ant.DT0", "tib_ant.Y1"]
    values = dict(zip(names, (0.2, 0.1, 0.8)))
    sim = BatchSimulation(f, [values])
    legs = [leg.side for leg in sim.legs]
    tib = [sim.plant.model.muscles.index(f"tib_ant_{side}") for side in legs]
    since, was = [None, None], [False, False]
    checked = 0
    for _ in range(180):
        u = sim.control()
        for i in range(2):
            swing = sim.controller.machine.state[0, i] == SWING
            if swing and not was[i]:
                since[i] = sim.time
            was[i] = swing
            # 0.2 when the swing begins, rising to 0.8 over 0.1 s, then flat (flat_extrapolation)
            expected = min(0.2 + 6.0 * (sim.time - since[i]), 0.8) if swing else 0.01
            assert u[0, tib[i]] == pytest.approx(expected), (sim.time, i)
            checked += swing
        sim.plant.excitation[:] = u
        sim.plant.step(sim.substeps)
        sim.time += sim.control_step
        sim._record()
    assert checked > 10 and all(s is not None for s in since)


def test_feed_forward_drives_joint_motors_as_scones_actuators(scone_files, tmp_path):
    """SCONE's FeedForwardController drives the model's actuators, muscles and the coordinates its joint motors
    drive (SCONE's Examples3 'Jump2D - H0906 - Joint Motor - Hyfydy': no muscles, six unnamed joint motors). Here
    SCONE's H0918v3.hfd without its muscles and with unnamed motors on the hips: one polynomial per coordinate
    pair (symmetric), its value the motor's input torque [N m]; the motors' damping and stiffness are zero, so the
    recorded moment is that input."""
    import re

    text = (scone_files / "Tutorials3/models/H0918v3.hfd").read_text()
    text = re.sub(r"\tpoint_path_muscle \{.*?\n\t\}\n", "", text, flags=re.S)
    assert "point_path_muscle" not in text
    motors = "".join(f"\tjoint_motor {{ joint = hip_{s} max_torque = 100 stiffness = 0 damping = 0 }}\n"
                     for s in "rl")
    text = text[:text.rindex("}")] + motors + "}\n"
    (tmp_path / "motors.hfd").write_text(text)
    state = scone_files / "Tutorials3/init/InitStateH0918Gait10.zml"
    scenario = tmp_path / "motors.scone"
    scenario.write_text(f"""CmaOptimizer {{ SimulationObjective {{ max_duration = 0.1
        ModelHyfydy {{ model_file = motors.hfd state_init_file = {state} fixed_control_step_size = 0.005 }}
        FeedForwardController {{ symmetric = 1 Polynomial {{ degree = 1 coefficient0 = 7~1<-100,100>
                                                          coefficient1 = 30~1<-100,100> }} }}
        JumpMeasure {{ termination_height = 0.5 }} }} }}""")
    sc = scone_py.load(scenario)
    assert sc.params.names() == ["hip_flexion.C0", "hip_flexion.C1"]
    ev = scone_py.evaluate(sc)
    t, moment = ev.channels["time"], ev.channels["hip_flexion_r_motor.moment"]
    assert ev.error is None and np.abs(moment - ev.channels["hip_flexion_l_motor.moment"]).max() == 0.0
    assert moment[5] == pytest.approx(7.0 + 30.0 * t[5], abs=0.2)  # the control step's value held over it

"""ScriptController and ScriptMeasure: SCONE's Lua scripts (Tutorial 6a) and Python scripts, with SCONE's semantics
(``sconelua/ScriptController.cpp``, ``ScriptMeasure.cpp``, ``lua_script.cpp``: every block key in ``scone``,
``init(model, par, side)`` creating parameters, ``update`` every step, ``result`` at the end)."""
from __future__ import annotations

import numpy as np
import pytest

import scone_py
from scone_py.core.errors import SconeError
from scone_py.simulation.batch import BatchSimulation
from tests.conftest import REPO, SCONE, write

SCRIPTS = REPO / "scenarios" / "scripts"
TUTORIAL_6A = SCONE / "scenarios" / "Tutorials3" / "Tutorial 6a - Script - Body Height - Hyfydy.scone"


def lua():
    return pytest.importorskip("lupa", reason="Lua scripts need the script extra (pip install lupa)")


def test_a_python_controller_reproduces_the_reflex_controller_to_the_last_bit():
    """stand_reflexes.py (a ScriptController) against stand_reflexes.scone's ReflexController: the same parameters,
    fitness and recorded excitations (measured: fitness 86.669323, both fall at 0.855 s at the means)."""
    built_in = scone_py.evaluate(SCRIPTS / "stand_reflexes.scone")
    script = scone_py.evaluate(SCRIPTS / "stand_reflexes_python.scone")
    assert scone_py.load(SCRIPTS / "stand_reflexes_python.scone").params.names() == \
        scone_py.load(SCRIPTS / "stand_reflexes.scone").params.names()
    assert script.fitness == built_in.fitness and script.sim_time == built_in.sim_time
    for m in ("soleus_r", "vasti_l", "iliopsoas_r", "tib_ant_l"):
        assert np.array_equal(script.channels[f"{m}.excitation"], built_in.channels[f"{m}.excitation"])
    assert "soleus_r.length_feedback" in script.channels  # store_data(frame)


def test_tutorial_6a_builds_its_parameters_from_the_lua_init(scone_files):
    lua()
    sc = scone_py.load(TUTORIAL_6A)
    names = sc.params.names()
    assert len(names) == 36 and names[:2] == ["hamstrings_r.offset", "hamstrings_r.slope"]
    offset = sc.params.find("hamstrings_r.offset")
    assert (offset.mean, offset.std, offset.min, offset.max) == (0.3, 0.01, 0.0, 1.0)


def test_tutorial_6a_measure_is_the_recorded_height_averaged_over_the_duration(scone_files):
    """Its ScriptMeasure result against the same quantity from the recording (at the control rate, so that every
    update is a sample): the sum of dt x calcn_r's height over the updates (t = dt .. the fall), over 2 s; and
    the fall stops it when the centre of mass is below 0.5 m (measured: 1.14 s)."""
    lua()
    sc = scone_py.load(TUTORIAL_6A)
    sim = BatchSimulation(TUTORIAL_6A, [{p.name: p.mean for p in sc.params}], record=200.0, copies=False)
    sim.run()
    fitness = float(sim.fitness()[0])
    ch = sim.recorder.arrays(0)
    t, h = ch["time"], ch["body_height"]
    assert 1.0 < sim.end_time[0] < 2.0 and t[-1] == pytest.approx(sim.end_time[0])
    expected = 0.0
    for x in h[1:]:
        expected += 0.005 * x
    assert fitness == pytest.approx(expected / 2.0, rel=1e-12)


def test_the_python_body_height_measure_gives_the_lua_measures_result(scone_files, tmp_path):
    lua()
    text = TUTORIAL_6A.read_text().replace('"measures/ScriptMeasureBodyHeight.lua"', f'"{SCRIPTS / "body_height.py"}"')
    text = text.replace("models/", f"{TUTORIAL_6A.parent}/models/").replace("init/", f"{TUTORIAL_6A.parent}/init/")
    text = text.replace('"controllers/', f'"{TUTORIAL_6A.parent}/controllers/')
    python = scone_py.evaluate(write(tmp_path / "6a_python.scone", text))
    assert python.fitness == scone_py.evaluate(TUTORIAL_6A).fitness


def controller(tmp_path, script: str, suffix: str = ".py", extra: str = ""):
    path = write(tmp_path / f"ctrl{suffix}", script)
    return write(tmp_path / "s.scone", f"""CmaOptimizer {{ SimulationObjective {{ max_duration = 1
		ModelMuJoCo {{ model_file = {REPO / 'scenarios/models/H0918v3.xml'} initial_load = 1
			fixed_control_step_size = 0.005 }}
		ScriptController {{ name = Mine script_file = {path} {extra} }}
		CompositeMeasure {{ BalanceMeasure {{ termination_height = 0.6 }} }} }} }}""")


def test_an_update_that_returns_true_stops_the_simulation(tmp_path):
    f = controller(tmp_path, "def update(model, time):\n    return time >= 0.1\n")
    assert scone_py.evaluate(f).sim_time == pytest.approx(0.1)


def test_the_blocks_keys_reach_the_script_as_strings(tmp_path):
    f = controller(tmp_path, "def init(model, par, side):\n    global k\n    k = float(scone.stop_at)\n"
                             "def update(model, time):\n    return time >= k\n", extra="stop_at = 0.25")
    assert scone_py.evaluate(f).sim_time == pytest.approx(0.25)


def test_a_lua_controller_adds_its_inputs(tmp_path):
    lua()
    script = """function init(model, par, side)
  gain = par:create_from_mean_std("gain", 0.4, 0.1, 0, 1)
  soleus = model:find_actuator("soleus_r")
end
function update(model)
  soleus:add_input(gain)
  return false
end"""
    f = controller(tmp_path, script, ".lua")
    assert scone_py.load(f).params.names() == ["Mine.gain"]
    ev = scone_py.evaluate(f)
    assert np.all(ev.channels["soleus_r.excitation"][1:] == pytest.approx(0.4))
    assert np.all(ev.channels["soleus_l.excitation"][1:] == pytest.approx(0.01))  # the minimum activation


def test_a_lua_error_names_the_scripts_line(tmp_path):
    lua()
    f = controller(tmp_path, "function update(model)\n  return model:no_such_thing()\nend", ".lua")
    with pytest.raises(SconeError) as e:
        scone_py.evaluate(f)
    assert "ctrl.lua" in str(e.value) and "no_such_thing" in str(e.value)


def test_a_python_error_names_the_scripts_line(tmp_path):
    f = controller(tmp_path, "def update(model, time):\n    x = 1\n    return 1 / 0\n")
    with pytest.raises(SconeError, match=r"ctrl.py:3: ZeroDivisionError"):
        scone_py.evaluate(f)


def test_a_controller_script_without_update_is_refused(tmp_path):
    f = controller(tmp_path, "def init(model, par, side):\n    pass\n")
    with pytest.raises(SconeError, match="no function update"):
        scone_py.load(f)


def test_init_sees_the_models_names_not_its_state(tmp_path):
    f = controller(tmp_path, "def init(model, par, side):\n    model.com_pos()\ndef update(model, time):\n"
                             "    return False\n")
    with pytest.raises(SconeError, match="names, not its state"):
        scone_py.load(f)


def test_the_command_line_reports_a_script_error_without_a_traceback(tmp_path, capsys):
    from scone_py.cli import main

    f = controller(tmp_path, "def update(model, time):\n    return undefined_name\n")
    assert main(["evaluate", str(f)]) == 2
    err = capsys.readouterr().err
    assert "ctrl.py:2: NameError" in err and "Traceback" not in err


def test_tutorial_6a_optimises_upwards_with_its_scripts_copied_into_the_results(scone_files, tmp_path):
    """Tutorial 6a's measure has minimize = 0: the optimisation maximises it, and the results folder holds both
    Lua scripts, so that its config.scone evaluates there."""
    lua()
    from scone_py.optim.results import maximizes
    from scone_py.optim.run import optimize

    over = ["CmaOptimizer.max_generations=2", "CmaOptimizer.lambda=4",
            "CmaOptimizer.SimulationObjective.max_duration=0.2"]
    result = optimize(TUTORIAL_6A, over, output_root=tmp_path, jobs=1, log=lambda m: None)
    folder = result.folder
    assert maximizes(folder)
    assert (folder / "ScriptControllerFeedForward.lua").is_file() and (folder / "ScriptMeasureBodyHeight.lua").is_file()
    par = sorted(folder.glob("*.par"))[-1]
    assert scone_py.evaluate(folder / "config.scone", par=par).fitness == pytest.approx(result.best, rel=1e-12)


def test_a_script_retunes_its_child_reflexes_through_control_parameters(tmp_path):
    """Tutorial 6c's mechanism: a ScriptController around the RS2 controller reads a reflex gain in init() and sets
    it in update(). Setting it to its own value changes nothing (bit for bit); setting the soleus force gain of the
    early-stance reflexes to twice its value from the first step gives the simulation of the .par with that gain
    doubled."""
    from scone_py.scenario.init import par_point
    from tests.devices.conftest import PAR, scenario_with

    script = write(tmp_path / "retune.py", """def init(model, par, side, cont):
    global kf, names
    names = cont.get_control_parameter_names()
    kf = cont.get_control_parameter("S11111.soleus.KF")


def update(model, time, cont):
    cont.set_control_parameter("S11111.soleus.KF", float(scone.factor) * kf)
    return False
""")
    rs2 = f"<< {REPO / 'scenarios/controllers/H0918v3_RS2.scone'} >>"
    plain = scenario_with(tmp_path, "", duration=0.6, name="plain.scone")
    values = par_point(scone_py.load(plain).params, PAR)
    base = scone_py.evaluate(plain, values=values)
    for factor in (1, 2):
        f = scenario_with(tmp_path, "", duration=0.6, name=f"retune{factor}.scone",
                          controller=f"ScriptController {{ script_file = {script} factor = {factor}\n{rs2}\n}}")
        ev = scone_py.evaluate(f, values=values)
        if factor == 1:
            assert ev.fitness == base.fitness
            assert np.array_equal(ev.channels["soleus_r.excitation"], base.channels["soleus_r.excitation"])
        else:
            doubled = dict(values)
            doubled["S11111.soleus.KF"] *= 2
            ref = scone_py.evaluate(plain, values=doubled)
            assert ev.fitness == ref.fitness and ev.fitness != base.fitness
            assert np.array_equal(ev.channels["soleus_r.excitation"], ref.channels["soleus_r.excitation"])


def test_without_lupa_a_lua_script_says_what_to_install(tmp_path, monkeypatch):
    import sys

    f = controller(tmp_path, "function update(model) return false end", ".lua")
    monkeypatch.setitem(sys.modules, "lupa", None)  # import lupa now raises ImportError
    with pytest.raises(SconeError) as e:
        scone_py.load(f)
    assert "needs the lupa package" in str(e.value) and "scone-py[script]" in e.value.hint


def test_a_script_pushes_a_body_as_a_perturbation_controller_does(tmp_path):
    """Tutorial 6b's mechanism: body:add_external_moment adds a moment that stays until the script adds its
    opposite. A script that turns a 50 N m moment on the torso on at 0.1 s and off at 0.2 s simulates exactly as a
    PerturbationController with that moment from 0.1 s for 0.1 s (the same RS2 gait, both with
    enable_external_forces = 1); without enable_external_forces the push is SCONE's error."""
    from tests.devices.conftest import PAR, scenario_with

    script = write(tmp_path / "gyro.py", """def init(model, par, side):
    global torso, on
    torso, on = model.find_body("torso"), False


def update(model, time):
    global on
    if not on and 0.1 - 1e-9 <= time < 0.2 - 1e-9:
        torso.add_external_moment(0, 0, 50.0)
        on = True
    elif on and time >= 0.2 - 1e-9:
        torso.add_external_moment(vec3(0, 0, -50.0))
        on = False
    return False
""")
    rs2 = f"<< {REPO / 'scenarios/controllers/H0918v3_RS2.scone'} >>"
    pushed = scenario_with(tmp_path, "enable_external_forces = 1", duration=0.5, name="push.scone",
                           controller=f"CompositeController {{ {rs2} PerturbationController {{ body = torso "
                                      "start_time = 0.1 duration = 0.1 moment = [ 0 0 50 ] } }")
    scripted = scenario_with(tmp_path, "enable_external_forces = 1", duration=0.5, name="script.scone",
                             controller=f"CompositeController {{ {rs2} ScriptController {{ script_file = {script} "
                                        "} }")
    a, b = scone_py.evaluate(pushed, par=PAR), scone_py.evaluate(scripted, par=PAR)
    plain = scone_py.evaluate(scenario_with(tmp_path, "", duration=0.5, name="plain.scone"), par=PAR)
    assert a.fitness == b.fitness and np.array_equal(a.channels["pelvis_tilt"], b.channels["pelvis_tilt"])
    assert not np.array_equal(a.channels["pelvis_tilt"], plain.channels["pelvis_tilt"])
    disabled = scenario_with(tmp_path, "", duration=0.5, name="off.scone",
                             controller=f"CompositeController {{ {rs2} ScriptController {{ script_file = {script} "
                                        "} }")
    with pytest.raises(SconeError, match="External forces are not enabled"):
        scone_py.evaluate(disabled, par=PAR)


def delays_scenario(tmp_path, script: str, suffix: str = ".py"):
    """A standing H0918v3 with SCONE's neural_delays block and a ScriptController; control step 5 ms."""
    path = write(tmp_path / f"delays{suffix}", script)
    return write(tmp_path / "d.scone", f"""CmaOptimizer {{ SimulationObjective {{ max_duration = 0.3
		ModelMuJoCo {{ model_file = {REPO / 'scenarios/models/H0918v3.xml'} initial_load = 1
			fixed_control_step_size = 0.005
			neural_delays {{ soleus = 0.040 ankle_angle = 0.030 }} }}
		ScriptController {{ name = Mine script_file = {path} }}
		CompositeMeasure {{ BalanceMeasure {{ termination_height = 0.6 }} }} }} }}""")


def test_a_delayed_actuator_applies_its_input_its_buffer_size_of_control_steps_later(tmp_path):
    """Tutorial 6d's delayed actuator (SCONE's DelayedActuatorGroup, Model::UpdateControlValues): a one-way delay
    of 20 ms (half of neural_delays' two-way 40 ms) is 4 control steps of 5 ms; what update() adds at step k reaches
    the muscle at step k + 4, and the first input from the start. The left soleus gets the same input at once."""
    script = """def init(model, par, side):
    global late, now, size
    late = model.find_muscle("soleus_r").create_delayed_actuator(model.find_one_way_neural_delay("soleus"))
    now = model.find_muscle("soleus_l")
    size = late.delay_buffer_size()
def update(model, time):
    late.add_input(0.1 + 0.5 * time)
    now.add_input(0.1 + 0.5 * time)
    return False
"""
    f = delays_scenario(tmp_path, script)
    sim = BatchSimulation(f, [{}], record=200.0)  # a sample per control step
    sim.run()
    ns = sim.scripts[0][0].impl.namespace
    assert ns["size"] == 4
    ch = sim.recorder.arrays(0)
    # sample 0 is the initial state; sample k >= 1 holds the excitation of control step k - 1
    right, left = ch["soleus_r.excitation"][1:], ch["soleus_l.excitation"][1:]
    assert len(right) == 60
    np.testing.assert_array_equal(right[4:], left[:-4])  # 4 control steps later, the same numbers
    np.testing.assert_array_equal(right[:5], np.full(5, left[0]))  # the first input until then
    assert np.all(np.diff(left) > 0)  # the input grows: a shift is visible


def test_a_delayed_sensor_reads_its_value_its_buffer_size_of_control_steps_ago(tmp_path):
    """Delayed length and position sensors (SCONE's DelayedSensorGroup): at control step k a one-way delay of
    20 ms (4 steps) reads the value of step k - 4, the first value until then; 15 ms (the ankle's 30 ms two-way) is
    3 steps. A sensor asked for twice with the same delay is one channel."""
    script = """def init(model, par, side):
    global length, again, ankle, soleus, dof, log
    soleus = model.find_muscle("soleus_r")
    dof = model.find_dof("ankle_angle_r")
    length = soleus.create_delayed_length_sensor(model.find_one_way_neural_delay("soleus"))
    again = model.create_delayed_muscle_length_sensor("soleus_r", 0.02)
    ankle = dof.create_delayed_position_sensor(model.find_one_way_neural_delay("ankle_angle"))
    log = []
def update(model, time):
    log.append((length.value(), again.value(), soleus.normalized_fiber_length(), ankle.value(), dof.position()))
    return False
"""
    sim = BatchSimulation(delays_scenario(tmp_path, script), [{}])
    sim.run()
    ns = sim.scripts[0][0].impl.namespace
    log = np.array(ns["log"])
    # update() runs once more at t = 0 before the first step: the initial activations come from the controller
    # (initialize_activations_from_controller, as SCONE does), after which the muscles are equilibrated again; at
    # t = 0 the rings take the current values, so each call reads what it sees
    assert log[0][0] == log[0][2] and log[1][0] == log[1][2]
    log = log[1:]
    assert len(log) == 60 and ns["ankle"].delay_buffer_size() == 3
    assert len(sim.scripts[0][0].model.delays.sensors) == 2  # length (twice) and position
    delayed, again, current, ankle, position = log.T
    np.testing.assert_array_equal(delayed, again)
    np.testing.assert_array_equal(delayed[4:], current[:-4])
    np.testing.assert_array_equal(delayed[:5], np.full(5, current[0]))
    np.testing.assert_array_equal(ankle[3:], position[:-3])
    assert np.ptp(current) > 1e-3 and np.ptp(position) > 1e-3  # the values change: the shifts are visible


def test_delayed_sensors_need_a_positive_delay_and_one_delay_per_sensor(tmp_path):
    bad = "def init(model, par, side):\n    model.find_muscle('soleus_r').create_delayed_force_sensor(0)\n" \
          "def update(model, time):\n    return False\n"
    with pytest.raises(SconeError, match="invalid neural delay 0"):
        scone_py.load(delays_scenario(tmp_path, bad))
    twice = "def init(model, par, side):\n    m = model.find_muscle('soleus_r')\n" \
            "    m.create_delayed_force_sensor(0.01)\n    m.create_delayed_force_sensor(0.02)\n" \
            "def update(model, time):\n    return False\n"
    with pytest.raises(SconeError, match="cannot have different delays"):
        scone_py.load(delays_scenario(tmp_path, twice))
    assert scone_py.load(delays_scenario(tmp_path, "def update(model, time):\n    return False\n")) is not None


def test_the_neural_delays_lua_script_of_tutorial_6d_runs(tmp_path):
    """Tutorial 6d's controller (every muscle a delayed length and force reflex through a delayed actuator, its
    delays from the model's neural_delays), written here in Lua as the tutorial has it: it builds its 3 parameters
    per muscle and simulates."""
    lua()
    script = """function init(model, par, side)
  sensorL, sensorF, actuator, KL = {}, {}, {}, {}
  for i = 1, model:muscle_count() do
    local mus = model:muscle(i)
    local delay = model:find_one_way_neural_delay(string.sub(mus:name(), 1, -3))
    if delay == 0 then delay = 0.01 end
    sensorL[i] = mus:create_delayed_length_sensor(delay)
    sensorF[i] = mus:create_delayed_force_sensor(delay)
    actuator[i] = mus:create_delayed_actuator(delay)
    KL[i] = par:create_from_mean_std(mus:name() .. ".KL", 0.5, 0.01, 0, 4)
  end
end
function update(model)
  for i = 1, #actuator do
    actuator[i]:add_input(KL[i] * (sensorL[i]:value() - 0.9) + 0.2 * sensorF[i]:value())
  end
  return false
end"""
    f = delays_scenario(tmp_path, script, ".lua")
    assert len(scone_py.load(f).params.names()) == 18
    ev = scone_py.evaluate(f)
    assert ev.error is None and ev.sim_time > 0.05


def test_a_bodys_contact_force_and_point_are_its_legs_ground_reaction(tmp_path):
    """body:contact_force() and contact_point() (SCONE's LuaBody; ScriptMeasureJump.lua records the first's y):
    for the foot of H0918v3, whose contact spheres are all on calcn_r, they are the right leg's recorded GRF [N] and
    centre of pressure, sample for sample; a body without contact spheres has none."""
    script = """def update(model, time):
    return False
def store_data(frame):
    foot = model.find_body("calcn_r")
    f, p = foot.contact_force(), foot.contact_point()
    frame.set_value("foot.fx", f.x)
    frame.set_value("foot.fy", f.y)
    frame.set_value("foot.px", p.x)
    frame.set_value("femur.fy", model.find_body("femur_r").contact_force().y)
def init(m, par, side):
    global model
    model = m
"""
    f = controller(tmp_path, script)
    ev = scone_py.evaluate(f)
    ch = ev.channels
    assert np.ptp(ch["foot.fy"]) > 100  # the foot is loaded and unloaded: the comparison means something
    np.testing.assert_allclose(ch["foot.fy"], ch["leg1_r.grf_y"], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(ch["foot.fx"], ch["leg1_r.grf_x"], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(ch["foot.px"], ch["leg1_r.cop_x"], rtol=1e-12, atol=1e-12)
    assert np.all(ch["femur.fy"] == 0.0)


CHILD_A = "ReflexController { name = A MuscleReflex { target = soleus delay = 0.02 KL = 0.5 L0 = 0.9 } }"
CHILD_B = "ReflexController { name = B MuscleReflex { target = tib_ant delay = 0.02 KL = 0.8 L0 = 0.8 } }"


def children_scenario(tmp_path, script: str, children: str, suffix: str = ".py", name: str = "c.scone"):
    path = write(tmp_path / f"children{suffix}", script)
    return write(tmp_path / name, f"""CmaOptimizer {{ SimulationObjective {{ max_duration = 0.5
		ModelMuJoCo {{ model_file = {REPO / 'scenarios/models/H0918v3.xml'} initial_load = 1
			fixed_control_step_size = 0.005 }}
		ScriptController {{ name = Mine script_file = {path} {children} }}
		CompositeMeasure {{ BalanceMeasure {{ termination_height = 0.6 }} }} }} }}""")


def test_a_script_disables_a_child_controller_as_if_it_were_not_there(tmp_path):
    """SCONE's controller:set_child_enabled(i, b) / is_child_enabled / child(i):enable(b): with child B disabled
    from the first step the simulation is the one without B, bit for bit; B's reflex records 0; enabling it again
    from 0.25 s brings its reflex back; a Lua script does the same through child(2):enable(false)."""
    script = """def update(model, time, cont):
    global seen
    seen = (cont.child_count(), cont.child(1).name(), cont.child(2).name())
    cont.set_child_enabled(2, time >= float(scone.back_at))
    assert cont.is_child_enabled(2) == (time >= float(scone.back_at))
    return False
"""
    without = scone_py.evaluate(children_scenario(tmp_path, "def update(model, time, cont):\n    return False\n",
                                                  CHILD_A, name="a.scone"))
    never = children_scenario(tmp_path, script, CHILD_A + " " + CHILD_B + " back_at = 99", name="never.scone")
    ev = scone_py.evaluate(never)
    assert ev.fitness == without.fitness
    for m in ("soleus_r", "tib_ant_r", "tib_ant_l"):
        assert np.array_equal(ev.channels[f"{m}.excitation"], without.channels[f"{m}.excitation"])
    assert np.all(ev.channels["tib_ant_r.reflex"] == 0.0) and np.all(ev.channels["tib_ant_l.reflex"] == 0.0)
    assert np.ptp(ev.channels["soleus_r.reflex"]) > 0
    sim = BatchSimulation(never, [{}])
    sim.run(0.01)
    assert sim.scripts[0][0].impl.namespace["seen"] == (2, "A", "B")
    back = scone_py.evaluate(children_scenario(tmp_path, script, CHILD_A + " " + CHILD_B + " back_at = 0.25",
                                               name="back.scone"))
    t = back.channels["time"]
    ta = back.channels["tib_ant_r.excitation"]
    assert np.array_equal(ta[t <= 0.25], ev.channels["tib_ant_r.excitation"][t <= 0.25])
    assert not np.array_equal(ta[t > 0.3], ev.channels["tib_ant_r.excitation"][t > 0.3])
    lua()
    lua_script = """function update(model, time, cont)
  cont:child(2):enable(false)
  return false
end"""
    ev_lua = scone_py.evaluate(children_scenario(tmp_path, lua_script, CHILD_A + " " + CHILD_B, ".lua",
                                                 name="lua.scone"))
    assert ev_lua.fitness == without.fitness


def test_a_child_without_reflexes_cannot_be_disabled(tmp_path):
    script = "def update(model, time, cont):\n    cont.set_child_enabled(1, False)\n    return False\n"
    ff = "FeedForwardController { symmetric = 1 Polynomial { degree = 0 coefficient0 = 0.1 } }"
    f = children_scenario(tmp_path, script, ff)
    with pytest.raises(SconeError, match="has no reflexes"):
        scone_py.evaluate(f)


def test_a_perturbed_body_and_a_script_pushed_body_record_their_own_channels(tmp_path):
    """Tutorial 6b has both: a PerturbationController on one body and a script pushing another (every body gets an
    external-force slot with enable_external_forces). The .sto has the perturbed body's external_* channels only,
    and every channel after them is the one its name says: the same reflex outputs as the same simulation recorded
    without the script's push where it does not act yet (before 0.1 s), bit for bit."""
    from tests.devices.conftest import PAR, scenario_with

    script = write(tmp_path / "gyro.py", """def update(model, time):
    if 0.1 - 1e-9 <= time < 0.105 - 1e-9:
        model.find_body("femur_r").add_external_moment(0, 0, 20.0)
    return False
""")
    rs2 = f"<< {REPO / 'scenarios/controllers/H0918v3_RS2.scone'} >>"
    push = "PerturbationController { body = torso start_time = 0.2 duration = 0.1 force = [ 30 0 0 ] }"
    both = scenario_with(tmp_path, "enable_external_forces = 1", duration=0.4, name="both.scone",
                         controller=f"CompositeController {{ {rs2} {push} ScriptController {{ script_file = "
                                    f"{script} }} }}")
    only = scenario_with(tmp_path, "enable_external_forces = 1", duration=0.4, name="only.scone",
                         controller=f"CompositeController {{ {rs2} {push} }}")
    a, b = scone_py.evaluate(both, par=PAR), scone_py.evaluate(only, par=PAR)
    assert [k for k in a.channels if ".external_" in k] == [f"torso.external_{q}_{x}" for q in ("force", "moment")
                                                              for x in "xyz"]
    t = a.channels["time"]
    assert np.all(a.channels["torso.external_force_x"][(t >= 0.2) & (t < 0.3 - 1e-9)] == 30.0)
    reflexes = [k for k in a.channels if k.endswith(".reflex")]
    assert reflexes and list(a.channels) == list(b.channels)
    early = t < 0.1 - 1e-9
    for k in reflexes + ["metabolic_power", "soleus_r.excitation"]:
        assert np.array_equal(a.channels[k][early], b.channels[k][early]), k
    assert not np.array_equal(a.channels["pelvis_tilt"], b.channels["pelvis_tilt"])  # the script's push acts

"""ModelOpenSim4 names its initial-state offsets by OpenSim 4's state paths, as SCONE does
(``/jointset/ground_pelvis/pelvis_tilt/value.offset``, in OpenSim 4's state order), and .par files that use either
form fit either kind of model."""
from __future__ import annotations

import pytest

import scone_py
from scone_py.core.parfile import ParEntry
from scone_py.scenario.init import values_from_par
from tests.conftest import SCONE, opensim_or_skip, write

EX = SCONE / "scenarios" / "Examples3"


def scenario(tmp_path, model_type: str, exclude: str):
    return write(tmp_path / f"{model_type}.scone", f"""CmaOptimizer {{ SimulationObjective {{ max_duration = 1
		{model_type} {{
			model_file = "{EX / 'models/H0918v3.osim'}"
			state_init_file = "{EX / 'init/InitStateH0918Gait10ActA.zml'}"
			initial_state_offset = 0~0.01<-0.5,0.5>
			initial_state_offset_exclude = "{exclude}"
			initial_load = 1 fixed_control_step_size = 0.005 }}
		<< "{EX / 'controllers/H0918RS2v3.scone'}" >>
		GaitMeasure {{ min_velocity = 1 }} }} }}""")


def test_an_opensim4_models_offsets_are_named_and_ordered_as_scone_names_them(scone_files, tmp_path):
    """The exclusion of SCONE's OpenSim 4 gait example ('*_tx*;*_ty*;*_u;*/speed') leaves the seven rotational
    coordinates, named as SCONE's H0918GaitRS2Osim4.par names them, in that file's order."""
    sc = scone_py.load(scenario(tmp_path, "ModelOpenSim4", "*_tx*;*_ty*;*_u;*/speed"))
    joints = ["ground_pelvis/pelvis_tilt", "hip_r/hip_flexion_r", "knee_r/knee_angle_r", "ankle_r/ankle_angle_r",
              "hip_l/hip_flexion_l", "knee_l/knee_angle_l", "ankle_l/ankle_angle_l"]
    assert sc.params.names()[:7] == [f"/jointset/{j}/value.offset" for j in joints]
    assert sc.params.names()[7] == "stance_load_threshold"


def test_the_state_paths_are_opensim_46s_own_in_its_order(scone_files, tmp_path):
    osim = opensim_or_skip()
    model = osim.Model(str(EX / "models/H0918v3.osim"))
    model.initSystem()
    names = model.getStateVariableNames()
    theirs = [names.get(i) for i in range(names.getSize())]
    sc = scone_py.load(scenario(tmp_path, "ModelOpenSim4", ""))
    ours = [path for path, _ in sc.model.names.opensim4_state_names()]
    assert ours == theirs


def test_a_par_in_either_form_fits_either_model(scone_files, tmp_path):
    osim4 = scone_py.load(scenario(tmp_path, "ModelOpenSim4", "*_tx*;*_ty*;*_u;*/speed"))
    osim3 = scone_py.load(scenario(tmp_path, "ModelOpenSim3", "*_tx;*_ty;*_u"))
    assert osim3.params.names()[0] == "pelvis_tilt.offset"
    short = [ParEntry("pelvis_tilt.offset", 0.03, 0.03, 0.001), ParEntry("knee_angle_l.offset", -0.02, -0.02, 0.001)]
    long = [ParEntry("/jointset/ground_pelvis/pelvis_tilt/value.offset", 0.03, 0.03, 0.001),
            ParEntry("/jointset/knee_l/knee_angle_l/value.offset", -0.02, -0.02, 0.001)]
    for sc in (osim4, osim3):
        for entries in (short, long):
            v = values_from_par(sc.params, entries)
            assert v.unknown == []
            names = sc.params.names()
            first = names[0]
            knee = next(n for n in names if "knee_angle_l" in n)
            assert v.values[names.index(first)] == 0.03 and v.values[names.index(knee)] == -0.02


def test_scones_opensim3_gait_evaluates_on_the_opensim4_form_of_its_scenario(scone_files, tmp_path):
    """SCONE's OpenSim 3 gait .par (coordinate names) on the ModelOpenSim4 scenario: every name fits, and the
    simulation is the ModelOpenSim3 scenario's (the same plant), to the last bit."""
    par = EX / "init/H0918GaitRS2Osim3.par"
    over = ["CmaOptimizer.SimulationObjective.max_duration=0.5"]
    four = scone_py.evaluate(scone_py.load(scenario(tmp_path, "ModelOpenSim4", "*_tx*;*_ty*;*_u;*/speed"),
                                           overrides=over), par=par)
    three = scone_py.evaluate(scone_py.load(scenario(tmp_path, "ModelOpenSim3", "*_tx;*_ty;*_u"), overrides=over),
                              par=par)
    assert not [w for w in four.warnings if "not in the scenario" in str(w)]
    assert four.fitness == pytest.approx(three.fitness, rel=0, abs=0)

"""Model names (coordinates, muscles, bodies, legs) and the model's parameters: initial-state offsets,
Properties, activation limits, in SCONE's order (Model.cpp, ModelOpenSim3.cpp)."""
from __future__ import annotations

import pytest

from scone_py.scenario.load import load_scenario
from scone_py.scenario.model_names import read_model_names
from tests.conftest import scenario_text

H0918_DOFS = ["pelvis_tilt", "pelvis_tx", "pelvis_ty", "hip_flexion_r", "knee_angle_r", "ankle_angle_r",
              "hip_flexion_l", "knee_angle_l", "ankle_angle_l"]
H0918_MUSCLES = [f"{m}_{s}" for s in "rl" for m in ("hamstrings", "bifemsh", "glut_max", "iliopsoas", "rect_fem",
                                                     "vasti", "gastroc", "soleus", "tib_ant")]


@pytest.mark.parametrize("file", ["Tutorials3/models/H0918v3.hfd", "Tutorials3/models/H0918v3.osim",
                                  "Examples3/models/H0918v3.hfd", "Examples3/models/H0918v3.osim"])
def test_h0918_names(scone_files, file):
    n = read_model_names(scone_files / file)
    assert n.dofs == H0918_DOFS
    assert n.muscles == H0918_MUSCLES
    assert [leg.name for leg in n.legs()] == ["leg0_l", "leg1_r"]
    assert [leg.foot_body for leg in n.legs()] == ["calcn_l", "calcn_r"]
    assert {"heel_r", "toe_l"} <= set(n.contact_geometries)


@pytest.mark.parametrize("file", ["Tutorials3/models/H0914v3.hfd", "Tutorials3/models/H0914v3.osim",
                                  "Examples3/models/H0914v3.osim"])
def test_h0914_has_fourteen_muscles(scone_files, file):
    n = read_model_names(scone_files / file)
    assert len(n.muscles) == 14 and "bifemsh_r" not in n.muscles and n.dofs == H0918_DOFS


def test_state_names_are_positions_velocities_then_muscle_states(tiny, tmp_path):
    tiny("")
    n = read_model_names(tmp_path / "tiny.hfd")
    s = n.state_names()
    assert s[:7] == ["pelvis_tilt", "pelvis_tx", "pelvis_ty", "knee_angle_r", "ankle_angle_r", "knee_angle_l",
                     "ankle_angle_l"]
    assert s[7] == "pelvis_tilt_u" and s[14:16] == ["soleus_r.activation", "soleus_r.fiber_length"]


def test_offsets_follow_state_order_and_patterns(tiny):
    text = scenario_text(model_extra='initial_state_offset = 0~0.01<-0.5,0.5> '
                                     'initial_state_offset_exclude = "*_tx;*_ty;*_u"')
    assert load_scenario(tiny(text)).params.names() == [
        "pelvis_tilt.offset", "knee_angle_r.offset", "ankle_angle_r.offset", "knee_angle_l.offset",
        "ankle_angle_l.offset"]


def test_symmetric_offsets_share_one_parameter(tiny):
    text = scenario_text(model_extra='initial_state_offset = 0~0.01<-0.5,0.5> initial_state_offset_symmetric = 1 '
                                     'initial_state_offset_include = "*_angle_?"')
    assert load_scenario(tiny(text)).params.names() == ["knee_angle.offset", "ankle_angle.offset"]


def test_model_parameter_order(tiny):
    # base parameters, Properties, max_individual_muscle_activation, muscle_activation, offsets, controller
    text = scenario_text(
        model_extra="initial_load = ~1<0.5,2> initial_state_offset = ~0.01<-1,1> "
                    "initial_state_offset_include = pelvis_tilt "
                    "Properties { soleus_r { max_isometric_force.factor = ~0.5<0,1> } "
                    "heel_r { pos.offset { x = ~0.01<-0.1,0.1> y = 0 z = 0 } } } "
                    "max_individual_muscle_activation = ~1<0,1> "
                    "muscle_activation { include = tib_ant_* min_activation = ~0.02<0,0.1> }",
        controller="ReflexController { MuscleReflex { target = soleus C0 = ~0.1 } }")
    assert load_scenario(tiny(text)).params.names() == [
        "initial_load", "soleus_r.max_isometric_force.factor", "heel_r.pos.offset.x",
        "soleus.max_activation", "tib_ant.max_activation", "tib_ant.min_activation", "pelvis_tilt.offset",
        "soleus.C0"]


def test_tutorial_5a_weakness_properties_are_constants(scone_files):
    sc = load_scenario(scone_files / "Tutorials3/Tutorial 5a - Plantarflexor Weakness - Hyfydy.scone")
    assert not any("max_isometric_force" in n for n in sc.params.names())
    assert sc.params.names()[:7][-1] == "ankle_angle_l.offset"


def test_properties_qualifier_errors(tiny):
    from scone_py.core.errors import SconeError

    with pytest.raises(SconeError, match="unsupported qualifier '.scale'"):
        load_scenario(tiny(scenario_text(model_extra="Properties { soleus_r { max_isometric_force.scale = 2 } }")))


def test_state_init_file_names_the_model_lacks_are_warned(tiny, tmp_path):
    (tmp_path / "init.zml").write_text("values { pelvis_tilt = 0.1 hip_flexion_r = 0.2 }")
    sc = load_scenario(tiny(scenario_text(model_extra="state_init_file = init.zml")))
    assert any("values.hip_flexion_r" in w.message and w.loc.line == 1 for w in sc.warnings)

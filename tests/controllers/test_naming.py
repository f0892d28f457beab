"""SCONE's parameter names and creation order (scone-semantics.md 2.3; GaitStateController.cpp, Reflex.cpp,
MuscleReflex.cpp, DofReflex.cpp, ConditionalMuscleReflex.cpp, Location.cpp, Factories.cpp)."""
from __future__ import annotations

import pytest

from scone_py.core.parfile import read_par
from scone_py.scenario.load import load_scenario
from tests.conftest import scenario_text


@pytest.mark.parametrize("scenario,par", [
    ("Tutorials3/Tutorial 4a - Gait - Hyfydy.scone", "Tutorials3/init/H0918GaitRS2Hfd4.par"),
    ("Examples3/Gait2D - H0918 - OpenSim3.scone", "Examples3/init/H0918GaitRS2Osim3.par"),
    ("Examples3/Gait2D - H0918 - Hyfydy.scone", "Examples3/init/H0918GaitRS2Hfd4.par"),
])
def test_free_parameters_are_exactly_the_par_file_names_in_order(scone_files, scenario, par):
    sc = load_scenario(scone_files / scenario)
    assert sc.params.names() == [e.name for e in read_par(scone_files / par)]


def test_rs2_controller_stds_use_its_auto_std_factor(scone_files):
    sc = load_scenario(scone_files / "Tutorials3/Tutorial 4a - Gait - Hyfydy.scone")
    p = sc.params.find("S00011.vasti.KL")  # KL = ~2<0,4>, auto_std_factor = 0.02 in H0918RS2v3.scone
    assert (p.mean, p.std, p.min, p.max) == (2.0, pytest.approx(0.04), 0.0, 4.0)
    p = sc.params.find("pelvis_tilt.offset")  # initial_state_offset = 0~0.01<-0.5,0.5>
    assert (p.mean, p.std, p.min, p.max) == (0.0, 0.01, -0.5, 0.5)
    p = sc.params.find("stance_load_threshold")  # ~0.3<0.001,1>: 0.02 * 0.3 = 0.006 -> minimum 0.01
    assert p.std == pytest.approx(0.01)


# Geyer & Herr 2010 controller on H0914 (no .par is shared for it). Listed by hand from the naming rules:
# offsets for the 7 rotational coordinates (model order), then the symmetric stance threshold, then each
# ConditionalController with its state mask (MSB = Landing ... LSB = EarlyStance), reflex names target or
# target-source, MuscleReflex parameters in the order delay KL L0 KV V0 KF F0 KS S0 KA A0 C0, DofReflex in the
# order delay P0 KP V0 KV A0 KA C0, ConditionalMuscleReflex adding <reflex>-<dof>.delay/pos_max/pos_min; constants
# (delay = 0.020, P0 = -0.105, allow_neg_L = 0) are not parameters.
GH2010_NAMES = [
    "pelvis_tilt.offset", "hip_flexion_r.offset", "knee_angle_r.offset", "ankle_angle_r.offset",
    "hip_flexion_l.offset", "knee_angle_l.offset", "ankle_angle_l.offset",
    "stance_load_threshold",
    # all five states: S11111
    "S11111.tib_ant.KL", "S11111.tib_ant.L0", "S11111.tib_ant-soleus.KF",
    # EarlyStance LateStance Liftoff: S00111
    "S00111.soleus.KF", "S00111.gastroc.KF",
    # EarlyStance LateStance: S00011, reflexes inside Reflexes { }
    "S00011.vasti.KF", "S00011.vasti.C0", "S00011.vasti-knee_angle.pos_max",
    "S00011.hamstrings-pelvis_tilt.KP", "S00011.hamstrings-pelvis_tilt.KV", "S00011.hamstrings-pelvis_tilt.C0",
    "S00011.glut_max-pelvis_tilt.KP", "S00011.glut_max-pelvis_tilt.KV", "S00011.glut_max-pelvis_tilt.C0",
    "S00011.iliopsoas-pelvis_tilt.KP", "S00011.iliopsoas-pelvis_tilt.KV", "S00011.iliopsoas-pelvis_tilt.C0",
    # Liftoff: S00100
    "S00100.iliopsoas.C0", "S00100.glut_max.C0",
    # Swing Landing: S11000; the DofReflex's P0 is free here and comes before KP
    "S11000.iliopsoas.KL", "S11000.iliopsoas.L0",
    "S11000.iliopsoas-pelvis_tilt.P0", "S11000.iliopsoas-pelvis_tilt.KP",
    "S11000.iliopsoas-hamstrings.KL", "S11000.iliopsoas-hamstrings.L0",
    "S11000.hamstrings.KF", "S11000.glut_max.KF",
]


def test_geyer_herr_controller_names_by_hand(scone_files):
    sc = load_scenario(scone_files / "Examples3/Gait2D - GeyerHerr2010 - OpenSim3.scone")
    assert sc.params.names() == GH2010_NAMES
    # auto_std_factor = 0.05 in ControllerGH2010v12.scone: KP ~1.91 -> std 0.0955
    assert sc.params.find("S00011.hamstrings-pelvis_tilt.KP").std == pytest.approx(0.0955)


def gait(body: str, **kw) -> str:
    return scenario_text(controller=f"GaitStateController {{ {kw.get('gsc', '')} ConditionalControllers {{ "
                                    f"{body} }} }}")


def cc(states: str, reflexes: str, extra: str = "") -> str:
    return f'ConditionalController {{ states = "{states}" {extra} ReflexController {{ {reflexes} }} }}'


def names(tiny, text):
    return load_scenario(tiny(text)).params.names()


def test_symmetric_left_and_right_share_names_left_first(tiny):
    text = gait(cc("EarlyStance", "MuscleReflex { target = soleus KL = ~1 }"),
                gsc="stance_load_threshold = ~0.2<0,1> swing_load_threshold = ~0.05<0,1>")
    assert names(tiny, text) == ["stance_load_threshold", "swing_load_threshold", "S00001.soleus.KL"]


def test_not_symmetric_gives_leg_prefixes_and_sided_names(tiny):
    text = gait(cc("EarlyStance", "MuscleReflex { target = soleus KL = ~1 }") +
                cc("Swing;Landing", "MuscleReflex { target = tib_ant C0 = ~0.1 }"),
                gsc="symmetric = 0 stance_load_threshold = ~0.2<0,1>")
    # instances outer, legs inner (GaitStateController.cpp); leg 0 is left
    assert names(tiny, text) == [
        "leg0_l.stance_load_threshold", "leg1_r.stance_load_threshold",
        "S00001.soleus_l.KL", "S00001.soleus_r.KL",
        "S01000.tib_ant_l.C0", "S01000.tib_ant_r.C0", "S10000.tib_ant_l.C0", "S10000.tib_ant_r.C0"]


def test_opposite_side_source_is_named_with_o(tiny):
    text = gait(cc("LateStance", "MuscleReflex { target = soleus source = tib_ant_o KF = ~0.5 }"))
    assert names(tiny, text) == ["S00010.soleus-tib_ant_o.KF"]
    sc = load_scenario(tiny(text))
    reflexes = [r for c in sc.optimizer.children[0].children[1].children[0].children for r in c.children]
    assert [(r.target_muscle, r.source_muscle) for r in reflexes] == [("soleus_l", "tib_ant_r"),
                                                                      ("soleus_r", "tib_ant_l")]


def test_legs_key_creates_one_side_only(tiny):
    text = gait(cc("Swing", "MuscleReflex { target = soleus KL = ~1 }", extra="legs = right"),
                gsc="symmetric = 0")
    assert names(tiny, text) == ["S01000.soleus_r.KL"]


def test_controller_name_is_a_prefix_and_top_level_reflexes_are_dual_sided(tiny):
    text = scenario_text(controller="ReflexController { name = Balance auto_std_factor = 0.5 "
                                    "MuscleReflex { target = soleus KL = ~1 } "
                                    "DofReflex { target = tib_ant source = pelvis_tilt KP = ~2 } }")
    sc = load_scenario(tiny(text))
    assert sc.params.names() == ["Balance.soleus.KL", "Balance.tib_ant-pelvis_tilt.KP"]
    assert [p.std for p in sc.params] == [0.5, 1.0]
    rc = sc.optimizer.children[0].children[1]
    assert [r.side for r in rc.children] == ["l", "r", "l", "r"]


def test_reflex_clamps_use_the_enclosing_prefix(tiny):
    text = gait(cc("EarlyStance", "MuscleReflex { target = soleus max_control_value = ~0.5<0,1> KL = ~1 }"))
    assert names(tiny, text) == ["S00001.max_control_value", "S00001.soleus.KL"]


def test_conditional_muscle_reflex_names(tiny):
    text = gait(cc("EarlyStance", "ConditionalMuscleReflex { target = soleus KF = ~1 dof = knee_angle "
                                  "delay = ~0.01<0,0.1> pos_max = ~-0.1<-1,0> pos_min = ~-1<-2,0> }"))
    # the reflex's own delay, KF; then <reflex>-<dof as written>.delay, pos_max, pos_min (the delay is shared
    # text but a separate parameter)
    assert names(tiny, text) == ["S00001.soleus.delay", "S00001.soleus.KF", "S00001.soleus-knee_angle.delay",
                                 "S00001.soleus-knee_angle.pos_max", "S00001.soleus-knee_angle.pos_min"]


def test_par_name_overrides_the_reflex_name(tiny):
    text = gait(cc("EarlyStance", "MuscleReflex { target = soleus par_name = SOL KL = ~1 }"))
    assert names(tiny, text) == ["S00001.SOL.KL"]


def test_feed_forward_function_parameters(tiny):
    text = scenario_text(controller="FeedForwardController { symmetric = 1 PieceWiseConstant { control_points = 2 "
                                    "control_point_y = ~0.3<0,1> control_point_dt = ~0.2<0.01,1> } }")
    # one function per muscle pair, in model muscle order (soleus, tib_ant); Y0, DT0, Y1
    assert names(tiny, text) == ["soleus.Y0", "soleus.DT0", "soleus.Y1", "tib_ant.Y0", "tib_ant.DT0", "tib_ant.Y1"]


def test_sequential_controller_transition_parameters(tiny):
    text = scenario_text(controller="SequentialController { transition_intervals = [ ~0.5<0,1> ] "
                                    "ReflexController { name = A MuscleReflex { target = soleus C0 = ~0.1 } } "
                                    "ReflexController { name = B MuscleReflex { target = soleus C0 = ~0.2 } } }")
    assert names(tiny, text) == ["A.soleus.C0", "B.soleus.C0", "transition1"]


def test_controller_parameters_block_and_references(tiny):
    text = scenario_text(controller="ReflexController { name = R Parameters { gain = ~2<0,4> } "
                                    "MuscleReflex { target = soleus KL = gain } }",
                         objective_extra="Parameters { global_dt = ~0.1<0,1> }")
    sc = load_scenario(tiny(text))
    assert sc.params.names() == ["global_dt", "R.gain"]


def test_measure_parameters_have_no_prefix(tiny):
    text = scenario_text(measure="CompositeMeasure { GaitMeasure { start_time = ~1<0,2> min_velocity = 1 } }")
    assert names(tiny, text) == ["start_time"]

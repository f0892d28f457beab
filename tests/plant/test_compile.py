"""From a scenario's model block to the plant: Properties, initial state, SCONE's initial_load search."""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

from scone_py.core.errors import SconeError
from scone_py.model import muscles as mus
from scone_py.plant.compile import compile_model, total_contact_force
from scone_py.scenario.load import load_scenario
from tests.conftest import REPO, write

MODELS = REPO / "scenarios" / "models"


def scenario(tmp_path, model_extra="", init=True):
    state = ("values { pelvis_tilt = -0.1 pelvis_ty = 0.95 knee_angle_r = -0.3 }\n"
             "velocities { pelvis_tx = 1.2 }\nactivations { soleus_r = 0.3 }\n")
    write(tmp_path / "init.zml", state)
    text = f"""CmaOptimizer {{ SimulationObjective {{ max_duration = 1
        ModelMuJoCo {{ model_file = "{MODELS / 'H0918v3.xml'}" {'state_init_file = init.zml' if init else ''}
            {model_extra} }}
        GaitMeasure {{ min_velocity = 1 }} }} }}"""
    sc = load_scenario(write(tmp_path / "s.scone", text))
    return sc.optimizer.children[0].children[0]


def test_initial_state_from_file_and_offsets(tmp_path):
    block = scenario(tmp_path, "initial_load = 0 initial_state_offset = 0.05 "
                               "initial_state_offset_include = \"knee_angle_r;pelvis_tx_u\"")
    pm, init = compile_model(block)
    q = {pm.mj.joint(i).name: init.qpos[pm.mj.jnt_qposadr[i]] for i in range(pm.mj.njnt)}
    assert q["pelvis_tilt"] == -0.1 and q["pelvis_ty"] == 0.95
    assert q["knee_angle_r"] == pytest.approx(-0.3 + 0.05)  # the offset is a constant 0.05 here
    assert init.qvel[0] == pytest.approx(1.2 + 0.05)      # pelvis_tx_u offset
    assert init.activation[pm.muscles.index("soleus_r")] == 0.3
    assert init.activation[pm.muscles.index("soleus_l")] == 0.05  # initial_equilibration_activation
    assert init.load_fixed is None


def test_an_initial_state_from_a_storage_file_is_its_first_row(tmp_path):
    """SCONE 1.x's tutorials start from .sto states (``data/InitStateGait10.sto``: a name line, a header, the
    column names, one row of 462 columns): coordinates by name, ``<coordinate>_u`` velocities,
    ``<muscle>.activation``; the second row and the columns that are no state (``soleus_r.F``) are ignored."""
    names = ["time", "pelvis_tilt", "pelvis_ty", "knee_angle_r", "pelvis_tx_u", "soleus_r.activation",
             "soleus_r.fiber_length", "soleus_r.F"]
    rows = [[0, -0.1, 0.95, -0.3, 1.2, 0.3, 0.05, 900.0], [0.01, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]]
    write(tmp_path / "init.sto", "a state\nversion=1\nnRows=2\nnColumns=8\ninDegrees=no\nendheader\n"
          + "\t".join(names) + "\n" + "".join("\t".join(str(v) for v in r) + "\n" for r in rows))
    write(tmp_path / "s.scone", f"""CmaOptimizer {{ SimulationObjective {{ max_duration = 1
        ModelMuJoCo {{ model_file = "{MODELS / 'H0918v3.xml'}" state_init_file = init.sto initial_load = 0 }}
        GaitMeasure {{ min_velocity = 1 }} }} }}""")
    sc = load_scenario(tmp_path / "s.scone")
    pm, init = compile_model(sc.optimizer.children[0].children[0])
    q = {pm.mj.joint(i).name: init.qpos[pm.mj.jnt_qposadr[i]] for i in range(pm.mj.njnt)}
    assert (q["pelvis_tilt"], q["pelvis_ty"], q["knee_angle_r"]) == (-0.1, 0.95, -0.3)
    assert init.qvel[0] == 1.2
    assert init.activation[pm.muscles.index("soleus_r")] == 0.3


def test_a_storage_state_without_rows_is_a_located_error(tmp_path):
    from scone_py.plant.compile import read_state_file

    path = write(tmp_path / "empty.sto", "version=1\nendheader\ntime\tpelvis_tilt\n")
    with pytest.raises(SconeError, match="has no rows") as e:
        read_state_file(path)
    assert e.value.loc.file == str(path)


def test_initial_load_reaches_scone_tolerance(tmp_path):
    block = scenario(tmp_path, "initial_load = 1")
    pm, init = compile_model(block)
    d = mujoco.MjData(pm.mj)
    d.qpos[:], d.qvel[:] = init.qpos, init.qvel
    bw = pm.mass * 9.80665
    assert init.load_fixed is True
    assert abs(total_contact_force(pm, d) - bw) / bw <= 0.1  # SCONE: within 10 % of initial_load BW


def test_what_building_the_plant_finds_reaches_evaluate_as_located_warnings(scone_files, tmp_path):
    """What compile_model finds (here the omnidirectional root on a planar model) is a warning of `evaluate`, at its
    scenario key (the initial state's warnings, initial_load's among them, used to stay there unseen)."""
    from scone_py import api

    path = write(tmp_path / "s.scone", f"""CmaOptimizer {{ SimulationObjective {{ max_duration = 0.01
        ModelHyfydy {{ model_file = "{scone_files / 'Tutorials3/models/H0918v3.hfd'}"
            use_omnidirectional_root_dofs = 1 }}
        GaitMeasure {{ }} }} }}""")
    ev = api.evaluate(path, record=False)
    text = "\n".join(ev.warnings)
    assert "'use_omnidirectional_root_dofs = 1' has no effect on a planar model" in text and "s.scone:3:" in text


def test_properties_weaken_muscles(tmp_path):
    block = scenario(tmp_path, "Properties { soleus_r { max_isometric_force.factor = 0.4 } "
                               "gastroc_l { tendon_slack_length = 0.4 } }")
    pm, _ = compile_model(block)
    i, j = pm.muscles.index("soleus_r"), pm.muscles.index("gastroc_l")
    assert pm.muscle_params[i, mus.FMAX] == pytest.approx(0.4 * 3549)
    assert pm.muscle_params[j, mus.LSLACK] == 0.4
    assert pm.muscle_params[pm.muscles.index("soleus_l"), mus.FMAX] == 3549


def test_properties_set_the_foot_contact(tmp_path):
    """Seed 001 Table C.1: a Hunt-Crossley force's stiffness 2e6 N/m and dissipation 1 s/m on both of its spheres,
    and a sphere's radius; the other foot keeps H0918v3's 5e6 N/m and 0.03 m."""
    from scone_py.model import contact as hc

    block = scenario(tmp_path, "Properties { foot_r { stiffness = 2e6 dissipation.factor = 0.5 } "
                               "heel_l { radius = 0.04 } }")
    pm, _ = compile_model(block)
    by_name = {s.name: s for s in pm.spheres}
    k, c = hc.PARAM_COLUMNS.index("stiffness"), hc.PARAM_COLUMNS.index("dissipation")
    for name in ("heel_r", "toe_r"):
        assert by_name[name].params[k] == 2e6 and by_name[name].params[c] == 0.5
    assert by_name["heel_l"].params[k] == 5e6 and by_name["heel_l"].radius == 0.04
    assert by_name["toe_l"].radius == 0.03


@pytest.mark.parametrize("properties, message", [
    ("foot_r { stifness = 2e6 }", "unknown property 'stifness' of contact force foot_r"),
    ("heel_r { stiffness = 2e6 }", "unknown property 'stiffness' of contact sphere heel_r"),
    ("foot_r { stiffness = -1 }", "foot_r.stiffness must stay positive"),
    ("toe_l { radius = 0 }", "toe_l.radius must stay positive"),
])
def test_contact_property_mistakes_are_located_errors(tmp_path, properties, message):
    block = scenario(tmp_path, f"Properties {{ {properties} }}")
    with pytest.raises(SconeError) as e:
        compile_model(block)
    assert message in e.value.message and e.value.loc.line == 3


def test_keep_passive_keeps_the_passive_and_tendon_forces_of_the_unweakened_muscle(tmp_path):
    """Seed 004's weakness: soleus at 20 % of its force "while passive muscle and tendon stiffness were adapted" so
    that the passive curves stay normal: with keep_passive = 1 the passive fibre force and the tendon force [N] at
    any strain equal those of the unweakened soleus, while the active force is 20 %; without it they are 20 %."""
    from scone_py.model import millard

    def forces(pm, name):
        i = pm.muscles.index(name)
        c = pm.millard[i] if i < len(pm.millard) and pm.millard[i] is not None else millard.MillardCurves()
        fmax = pm.muscle_params[i, mus.FMAX]
        stretch, strain = np.linspace(0.9, 1.6, 15), np.linspace(0.0, 0.06, 13)
        return (fmax * c.passive.evaluate(stretch)[0], fmax * c.tendon.evaluate(1.0 + strain)[0],
                fmax * c.active.evaluate(1.0)[0])

    curves = "muscle_curves = millard2012 "
    normal, _ = compile_model(scenario(tmp_path, curves))
    kept, _ = compile_model(scenario(tmp_path, curves + "Properties { soleus_r { max_isometric_force.factor = 0.2 "
                                                   "keep_passive = 1 } }"))
    weak, _ = compile_model(scenario(tmp_path, curves + "Properties { soleus_r { max_isometric_force.factor = 0.2 "
                                                   "} }"))
    (p0, t0, a0), (p1, t1, a1), (p2, t2, _) = (forces(m, "soleus_r") for m in (normal, kept, weak))
    assert p0.max() > 1000 and t0.max() > 1000  # the range holds real passive and tendon forces
    np.testing.assert_allclose(p1, p0, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(t1, t0, rtol=1e-12, atol=1e-9)
    assert a1 == pytest.approx(0.2 * a0)
    np.testing.assert_allclose(p2, 0.2 * p0, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(t2, 0.2 * t0, rtol=1e-12, atol=1e-9)
    assert forces(kept, "soleus_l")[0] == pytest.approx(p0)  # the other side untouched


def test_keep_passive_needs_millard_curves(tmp_path):
    block = scenario(tmp_path, "Properties { soleus_r { max_isometric_force.factor = 0.2 keep_passive = 1 } }")
    with pytest.raises(SconeError, match="keep_passive needs Millard's curves"):
        compile_model(block)


def test_muscle_force_multiplier_scales_every_muscle_before_the_properties(tmp_path):
    """muscle_force_multiplier = 0.9 (SCONE / Hyfydy: every muscle's max_isometric_force times it, at load): soleus
    3549 N -> 3194.1 N; a Properties .factor then multiplies that, an absolute value replaces it; the results
    folder's signature carries the model block's signature_postfix after the model's name."""
    block = scenario(tmp_path, "muscle_force_multiplier = 0.9 signature_postfix = W90 Properties { soleus_r { "
                               "max_isometric_force.factor = 0.5 } gastroc_r { max_isometric_force = 1000 } }")
    pm, _ = compile_model(block)
    fmax = {m: pm.muscle_params[i, mus.FMAX] for i, m in enumerate(pm.muscles)}
    assert fmax["soleus_l"] == pytest.approx(0.9 * 3549) and fmax["soleus_r"] == pytest.approx(0.5 * 0.9 * 3549)
    assert fmax["gastroc_r"] == 1000 and fmax["tib_ant_l"] == pytest.approx(0.9 * 1579)
    from scone_py.optim.cmaes import signature
    from scone_py.scenario.load import load_scenario

    sc = load_scenario(tmp_path / "s.scone")
    assert signature(sc) == "H0918v3.W90.D1"  # no signature_prefix in this scenario


def test_unknown_muscle_property_is_a_located_error(tmp_path):
    block = scenario(tmp_path, "Properties { soleus_r { max_isometric_forse.factor = 0.4 } }")
    with pytest.raises(SconeError) as e:
        compile_model(block)
    assert "unknown muscle property 'max_isometric_forse'" in e.value.message and e.value.loc.line == 3
    assert "max_isometric_force" in e.value.hint


def test_negative_fibre_length_is_rejected(tmp_path):
    block = scenario(tmp_path, "Properties { soleus_r { optimal_fiber_length = -0.1 } }")
    with pytest.raises(SconeError, match="must stay positive"):
        compile_model(block)


def test_curve_family_can_be_chosen_per_scenario(tmp_path):
    pm, _ = compile_model(scenario(tmp_path, "muscle_curves = millard2012"))
    assert pm.muscle_curves == "millard2012" and pm.curve_tables()[0].shape[1:] == (4, 2001, 2)


def _model_block(tmp_path, model_type, model_file, extra=""):
    text = f"""CmaOptimizer {{ SimulationObjective {{ max_duration = 1
        {model_type} {{ model_file = "{model_file}" state_init_file = init.zml {extra} }}
        GaitMeasure {{ min_velocity = 1 }} }} }}"""
    return load_scenario(write(tmp_path / "s.scone", text)).optimizer.children[0].children[0]


@pytest.mark.parametrize("extra, expected", [
    ("", False),  # the state file has activations: they are the initial ones (scone/model/Model.h)
    ("state_init_file_ignore_activations = 1", True),
    ("initialize_activations_from_controller = 1", True),
])
def test_initial_activations_come_from_the_controller_unless_the_state_file_has_them(tmp_path, extra, expected):
    from scone_py.plant.compile import activations_from_controller

    scenario(tmp_path)  # writes init.zml, with activations
    assert activations_from_controller(_model_block(tmp_path, "ModelMuJoCo", MODELS / "H0918v3.xml", extra)) \
        is expected


def test_without_activations_in_the_state_file_they_come_from_the_controller(tmp_path):
    from scone_py.plant.compile import activations_from_controller

    write(tmp_path / "init.zml", "values { pelvis_ty = 0.95 }\n")
    assert activations_from_controller(_model_block(tmp_path, "ModelMuJoCo", MODELS / "H0918v3.xml")) is True


def test_opensim_models_always_start_from_the_controller_and_read_no_activations(tmp_path, scone_files):
    """ModelOpenSim3::ReadState reads values and velocities only, and InitializeController always sets the
    activations to the controller's first excitations; the plant of an OpenSim model steps at 0.25 ms with the
    exponential friction unless the scenario says otherwise (docs/fidelity.md)."""
    from scone_py.plant.compile import activations_from_controller, default_integration_step

    scenario(tmp_path)
    osim = scone_files / "Examples3" / "models" / "H0918v3.osim"
    block = _model_block(tmp_path, "ModelOpenSim3", osim, "initialize_activations_from_controller = 0")
    assert activations_from_controller(block) is True
    pm, init = compile_model(block)
    assert init.activation[pm.muscles.index("soleus_r")] == 0.05  # not the file's 0.3
    assert default_integration_step(block) == 0.00025 and pm.friction_integration == "exponential"
    mujoco_block = _model_block(tmp_path, "ModelMuJoCo", MODELS / "H0918v3.xml")
    assert default_integration_step(mujoco_block) is None
    assert compile_model(mujoco_block)[0].friction_integration == "semi_implicit"
    hyfydy_block = _model_block(tmp_path, "ModelHyfydy", scone_files / "Tutorials3" / "models" / "H0918v3.hfd")
    assert default_integration_step(hyfydy_block) == 0.00025
    assert compile_model(hyfydy_block)[0].friction_integration == "exponential"
    assert activations_from_controller(hyfydy_block) is False  # its state file (init.zml) has activations


def test_muscle_and_model_modifiers_as_in_scones_scaled_gait_example(tmp_path):
    """SCONE's 'Gait2D - GeyerHerr2010 - Scaled' example's modifiers: vasti, gastrocnemius and soleus 10 % weaker
    (MuscleModifier, before Properties: a .factor there multiplies the modified value), the total mass set to 65 kg
    (ModelModifier: every segment's mass and inertia scaled), and BodyModifier named as not applied."""
    from scone_py.scenario.load import load_scenario

    plain, _ = compile_model(scenario(tmp_path, ""))
    block = scenario(tmp_path, 'MuscleModifier { include = "vasti*;gastroc*;soleus*" max_isometric_force { '
                               'factor = 0.9 } } ModelModifier { mass = 65 } BodyModifier { include = femur_r '
                               'scale = [ 1 1.2 1 ] } Properties { soleus_r { max_isometric_force.factor = 0.5 } }')
    pm, _ = compile_model(block)
    before = {m: plain.muscle_params[i, mus.FMAX] for i, m in enumerate(plain.muscles)}
    after = {m: pm.muscle_params[i, mus.FMAX] for i, m in enumerate(pm.muscles)}
    for m in ("vasti_l", "gastroc_r", "soleus_l"):
        assert after[m] == pytest.approx(0.9 * before[m])
    assert after["soleus_r"] == pytest.approx(0.5 * 0.9 * before["soleus_r"])
    assert after["tib_ant_l"] == before["tib_ant_l"] and after["hamstrings_r"] == before["hamstrings_r"]
    assert pm.mass == pytest.approx(65.0) and plain.mass != pytest.approx(65.0)
    ratio = pm.mj.body_inertia[1:] / plain.mj.body_inertia[1:]
    assert ratio == pytest.approx(65.0 / plain.mass)
    warnings = [str(w) for w in load_scenario(tmp_path / "s.scone").warnings]
    assert any("BodyModifier" in w and "not applied" in w for w in warnings)


def test_a_loaded_model_is_kept_per_file_version_and_each_build_gets_its_own_copy(tmp_path):
    """load_plant_model keeps what a model file gave (a batch builds one plant per parameter set, each generation
    again): a build that scales its masses, weakens a muscle and adds a device mass leaves the next build of the
    same file untouched, and a file edited in between is read again."""
    import shutil

    from scone_py.plant.compile import _loaded_plant_model

    model = tmp_path / "m.xml"
    shutil.copy(MODELS / "H0918v3.xml", model)
    text = f"""CmaOptimizer {{ SimulationObjective {{ max_duration = 1
        ModelMuJoCo {{ model_file = "{model}" initial_load = 0 {{extra}} }}
        GaitMeasure {{ min_velocity = 1 }} }} }}"""

    def build(extra):
        sc = load_scenario(write(tmp_path / "s.scone", text.replace("{extra}", extra)))
        return compile_model(sc.optimizer.children[0].children[0])[0]

    fresh = build("")
    changed = build("mass_scale = 1.5 Properties { soleus_r { max_isometric_force = 100 } }")
    again = build("")
    assert changed.mj.body_mass[1] == 1.5 * fresh.mj.body_mass[1]
    assert changed.muscle_params[changed.muscles.index("soleus_r"), mus.FMAX] == 100
    assert again.mj is not fresh.mj and again.mj_plant is not fresh.mj_plant
    assert np.array_equal(again.mj.body_mass, fresh.mj.body_mass)
    assert np.array_equal(again.muscle_params, fresh.muscle_params)
    hits = _loaded_plant_model.cache_info().hits
    build("")
    assert _loaded_plant_model.cache_info().hits == hits + 1  # the same file version: not loaded again
    soleus = '<numeric name="muscle:soleus_r" data="'
    edited = model.read_text().replace(soleus + "3549", soleus + "3000")
    assert edited != model.read_text()
    model.write_text(edited)
    reread = build("")
    assert reread.muscle_params[reread.muscles.index("soleus_r"), mus.FMAX] == 3000

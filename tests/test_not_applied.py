"""Every declared property is applied or says that it is not.

Specification (issue 23, item 3): a key that scone-py declares but does not apply gives a located warning in
``check`` and in every command that builds the scenario; the switches SCONE's base classes declare
(``disabled``, ``scale_weight_by_relative_duration``, ``use_first_non_zero_result``) change the result as SCONE's
source says (``Controller.cpp``, ``Measure.cpp``, ``CompositeMeasure.cpp``; ../shared/reference/scone-semantics.md
sections 6.1, 7.1 and 7.3).
"""
from __future__ import annotations

import numpy as np
import pytest

import scone_py
from scone_py.cli import main
from scone_py.scenario.registry import REGISTRY, field_name
from tests.conftest import REPO, scenario_text

RS2 = REPO / "scenarios" / "gait" / "H0918v3_RS2.scone"
RS2_PAR = REPO / "scenarios" / "gait" / "init" / "H0918v3_RS2.par"
OBJECTIVE = "CmaOptimizer.SimulationObjective"
MEASURE = OBJECTIVE + ".CompositeMeasure"
SHORT = [OBJECTIVE + ".max_duration=1"]


#: (where the key goes, the key = value line); each line of these is a key scone-py declares but does not apply
NOT_APPLIED = [
    ("optimizer", "enable_boundary_transformer = 0", "enable_boundary_transformer"),
    ("optimizer", "update_eigen_modulo = 10", "update_eigen_modulo"),
    ("model", "max_integration_step_size = 0.001", "max_integration_step_size"),
    ("model", "use_fixed_control_step_size = 0", "use_fixed_control_step_size"),
    ("model", "muscle_input_soft_limits = [0 1 2]", "muscle_input_soft_limits"),
    ("model", "zero_velocity_equilibration = 1", "zero_velocity_equilibration"),
    ("model", "integration_accuracy = 0.01", "integration_accuracy"),
    ("model", "move_static_bodies = 1", "move_static_bodies"),
    ("model", "blueprint { x = 1 }", "blueprint"),
    ("measure", "GaitMeasure { min_velocity = 1 use_height_wrt_feet = 1 }", "use_height_wrt_feet"),
    ("measure", "EffortMeasure { measure_type = Wang2012 store_individual_muscle_efforts = 1 }",
     "store_individual_muscle_efforts"),
]


def tiny_warnings(tiny, where: str, line: str) -> tuple[list, int]:
    """The ignored-key warnings of the tiny scenario with ``line`` spliced in, and the line number it is on."""
    kw = {"optimizer": {"optimizer_extra": line}, "model": {"model_extra": line},
          "measure": {"measure": line}}[where]
    text = scenario_text(**kw)
    path = tiny(text)
    line_no = next(i for i, t in enumerate(text.splitlines(), 1) if line in t)
    sc = scone_py.load(path)
    return [w for w in sc.warnings if w.category == "ignored-key"], line_no


@pytest.mark.parametrize("where, line, key", NOT_APPLIED)
def test_a_key_without_effect_gives_a_located_warning(tiny, where, line, key):
    warnings, line_no = tiny_warnings(tiny, where, line)
    assert len(warnings) == 1, warnings
    w = warnings[0]
    assert f"'{key}" in w.message and "no effect" in w.message
    assert w.loc is not None and w.loc.line == line_no


def test_a_value_that_is_applied_gives_no_warning(tiny):
    """enable_boundary_transformer = 1 and update_eigen_modulo = -1 are what the optimizer does."""
    warnings, _ = tiny_warnings(tiny, "optimizer", "enable_boundary_transformer = 1 update_eigen_modulo = -1")
    assert warnings == []


def test_opensim_integration_method_warns(tmp_path, scone_files):
    scenario = scone_files / "Tutorials3" / "Tutorial 4a - Gait - OpenSim.scone"
    sc = scone_py.load(scenario, [OBJECTIVE + ".ModelOpenSim3.integration_method=RungeKuttaMerson"])
    assert [w for w in sc.warnings if w.category == "ignored-key" and "integration_method" in w.message]


def test_check_and_evaluate_print_the_warning(capsys, tmp_path):
    override = "CmaOptimizer.update_eigen_modulo=10"
    assert main(["check", str(RS2), override]) == 0
    out = capsys.readouterr().out
    assert "'update_eigen_modulo = 10' has no effect" in out
    par = tmp_path / "gait.par"
    par.write_bytes(RS2_PAR.read_bytes())
    assert main(["evaluate", str(par), "--scenario", str(RS2), override] + SHORT) == 0
    err = capsys.readouterr().err
    assert "'update_eigen_modulo = 10' has no effect" in err


def test_every_declared_property_is_read_or_declares_why_not():
    """A source audit: each declared property's name is used by the code beyond its declaration, or the
    declaration carries an ``ignored=`` reason (the warning). Catches a property added without its runtime."""
    import re
    from pathlib import Path

    import scone_py.scenario.load  # noqa: F401  (registers every block type)

    source = "\n".join(p.read_text() for p in Path(scone_py.__file__).parent.rglob("*.py"))
    classes, todo = set(), list(REGISTRY.classes())
    while todo:
        c = todo.pop()
        if c not in classes:
            classes.add(c)
            todo += [p.block for p in c.props if p.block is not None]
    missing = set()
    for c in classes:
        for p in c.props:
            if p.ignored:
                continue
            quoted = len(re.findall(r"""["']""" + re.escape(p.name) + r"""["']""", source))
            declared = len(re.findall(r"""\bP(?:rop)?\(\s*["']""" + re.escape(p.name) + r"""["']""", source))
            attribute = len(re.findall(r"\.settings\." + re.escape(field_name(p.name)) + r"\b|\bv\."
                                       + re.escape(field_name(p.name)) + r"\b", source))  # typed settings reads
            if quoted <= declared and attribute == 0:
                missing.add(f"{c.type_name}.{p.name}")
    assert not missing, sorted(missing)


# -- disabled, scale_weight_by_relative_duration, use_first_non_zero_result ------------------------------------


@pytest.fixture(scope="module")
def rs2_1s():
    """The shipped RS2 gait over 1 s, its measure report."""
    return scone_py.evaluate(RS2, par=RS2_PAR, overrides=SHORT)


def test_a_disabled_measure_leaves_the_fitness(rs2_1s):
    """disabled = 1 on the Effort term: it adds nothing, the other terms are unchanged to the bit."""
    ev = scone_py.evaluate(RS2, par=RS2_PAR, overrides=SHORT + [MEASURE + ".EffortMeasure.disabled=1"])
    full, off = rs2_1s.measures["CompositeMeasure"]["children"], ev.measures["CompositeMeasure"]["children"]
    assert full["Effort"]["weighted"] > 0.1  # the term the test removes is not negligible
    assert off["Effort"]["weighted"] == 0.0
    for name in ("Gait", "MuscleActivation", "DofLimits", "GRF"):
        assert off[name]["weighted"] == full[name]["weighted"]
    assert ev.fitness == pytest.approx(rs2_1s.fitness - full["Effort"]["weighted"], rel=1e-12)


def test_a_disabled_controller_gives_no_excitation(rs2_1s):
    """disabled = 1 on the gait controller: every muscle gets its minimum activation (0.01 in H0918v3) only."""
    ev = scone_py.evaluate(RS2, par=RS2_PAR, overrides=SHORT + [OBJECTIVE + ".GaitStateController.disabled=1"])
    excitations = [k for k in ev.channels if k.endswith(".excitation")]
    assert len(excitations) == 18
    for k in excitations:
        np.testing.assert_allclose(ev.channels[k][1:], 0.01, rtol=0, atol=1e-12, err_msg=k)
    assert any(np.ptp(rs2_1s.channels[k]) > 0.1 for k in excitations)  # with the controller they move


def test_scale_weight_by_relative_duration(rs2_1s):
    """SCONE's Measure.cpp: weighted x (min(stop, end) - start) / (min(stop, max_duration) - start). The gait walks
    its 1 s, so the factor is 1 for Effort; for the GRF term (start_time = 1 s) the window is empty: factor 1."""
    ev = scone_py.evaluate(RS2, par=RS2_PAR, overrides=SHORT + [
        MEASURE + ".EffortMeasure.scale_weight_by_relative_duration=1", MEASURE + ".EffortMeasure.stop_time=0.5",
        OBJECTIVE + ".max_duration=2"])
    assert ev.sim_time == pytest.approx(2.0)
    # with stop_time 0.5 the measure's window ends before the simulation does: factor (0.5 - 0) / (0.5 - 0) = 1
    ref = scone_py.evaluate(RS2, par=RS2_PAR, overrides=SHORT + [
        MEASURE + ".EffortMeasure.stop_time=0.5", OBJECTIVE + ".max_duration=2"])
    assert ev.measures["CompositeMeasure"]["children"]["Effort"]["weighted"] == \
        ref.measures["CompositeMeasure"]["children"]["Effort"]["weighted"]


def test_scale_weight_by_relative_duration_of_a_fall():
    """A gait that falls at t_end < max_duration: the term is scaled by t_end / max_duration."""
    falls = [OBJECTIVE + ".max_duration=3", OBJECTIVE + ".GaitStateController.disabled=1"]
    ref = scone_py.evaluate(RS2, par=RS2_PAR, overrides=falls)
    ev = scone_py.evaluate(RS2, par=RS2_PAR, overrides=falls + [
        MEASURE + ".EffortMeasure.scale_weight_by_relative_duration=1"])
    assert ev.fell and ev.sim_time < 2.0
    w_ref = ref.measures["CompositeMeasure"]["children"]["Effort"]["weighted"]
    w = ev.measures["CompositeMeasure"]["children"]["Effort"]["weighted"]
    assert w == pytest.approx(w_ref * ev.sim_time / 3.0, rel=1e-12)


def test_use_first_non_zero_result(rs2_1s):
    """CompositeMeasure.cpp: with use_first_non_zero_result the raw result is the first child's non-zero weighted
    result. The RS2 gait's Gait term is 0 (it walks fast enough), so the result is the Effort term's."""
    ev = scone_py.evaluate(RS2, par=RS2_PAR, overrides=SHORT + [MEASURE + ".use_first_non_zero_result=1"])
    children = rs2_1s.measures["CompositeMeasure"]["children"]
    assert children["Gait"]["weighted"] == 0.0
    assert ev.fitness == children["Effort"]["weighted"]

"""The compiled control step (scone_py.simulation.compiled_step): the sensor frame, trajectory, measures,
terminations and next excitations of each control step in one kernel call give the Python reference's
(BatchSimulation(compiled_step=False)) fitness, end times, trajectory and every measure's result to the last bit."""
from __future__ import annotations

import shutil

import numpy as np
import pytest

from scone_py.core.parfile import read_par
from scone_py.measures.base import walk
from scone_py.scenario.init import values_from_par
from scone_py.scenario.load import load_scenario
from scone_py.simulation.batch import BatchSimulation, noise_trials
from tests.conftest import REPO

STUDY = REPO / "scenarios" / "studies" / "afo_stiffness_pf_weakness"
RS2 = REPO / "scenarios" / "gait" / "H0918v3_RS2.scone"
RS2_PAR = REPO / "scenarios" / "gait" / "init" / "H0918v3_RS2.par"


def _population(scenario, par, n, overrides=None, noise=0.02):
    sc = load_scenario(scenario, overrides=overrides)
    v = dict(zip(sc.params.names(), values_from_par(sc.params, read_par(par)).values))
    return [v] + noise_trials(sc, v, n - 1, noise=noise)


def _result(b: BatchSimulation) -> dict:
    f = b.fitness()
    tr = b.trajectory
    out = {"fitness": f.tolist(), "end": b.end_time.tolist(), "failed": b.failed.tolist(),
           "time": list(tr.time), "qpos": np.array(tr.qpos).tolist(), "com": np.array(tr.com).tolist(),
           "leg_state": np.array(tr.leg_state).tolist(), "excitation": b.plant.excitation.tolist()}
    for m in walk(b.measure):
        out[m.name + ":" + m.comp.type_name] = m.raw(b.end_time, b.max_duration).tolist()
    return out


def _both(scenario, values, duration, overrides=None, runs=(None,), fast=None):
    """(compiled, reference) results; the compiled step's fast path (one Batch.step and one bound kernel call per
    control step, where the scenario allows: ``fast`` says whether it must) and its per-step path give the same."""
    results = []
    for compiled, fast_path in ((True, True), (True, False), (False, False)):
        b = BatchSimulation(scenario, values, overrides=overrides, compiled_step=compiled)
        b.use_fast_path = fast_path
        for d in runs:
            b.run(duration if d is None else d)
        assert (b._compiled is not None) == compiled, b.compiled_step_reason
        if fast is not None and fast_path:
            assert b.ran_fast_path == fast, b._compiled.fast_reason()
        results.append(_result(b))
    assert results[0] == results[1]
    return results[0], results[2]


def test_the_shipped_gait_and_its_noisy_copies_agree_to_the_last_bit():
    """The RS2 gait (GaitMeasure, two cubed-activation EffortMeasures, banked DofMeasures and a ReactionForceMeasure
    from 1 s) and five copies with 2 % parameter noise, most of which fall: 3 s."""
    compiled, reference = _both(RS2, _population(RS2, RS2_PAR, 6), 3.0, fast=True)
    assert compiled == reference
    assert min(reference["end"]) < 3.0  # some copies fell: the termination path was taken


def test_the_seed_001_objective_agrees_to_the_last_bit():
    """Seed 001's objective: GaitMeasure, Uchida2016 cost of transport, banked activation, joint-limit and knee
    ligament penalties (the limit moments), and the probe-fed GRF-rate and head-acceleration measures (in the fast
    path's kernel), on its healthy gait and four copies with 8 % parameter noise."""
    scenario = STUDY / "pf_weakness_afo.scone"
    values = _population(scenario, STUDY / "init" / "org.par", 5, noise=0.08)
    compiled, reference = _both(scenario, values, 2.5, fast=True)
    assert compiled == reference
    assert all(v > 0 for v in reference["GRFJerk:GrfRateMeasure"])
    assert sum(e < 2.5 for e in reference["end"]) >= 2  # falls ended some (the probes of the others go on)


@pytest.fixture()
def mixed(tmp_path):
    """The RS2 scenario with an objective of windowed and nested gait and effort measures of every kind the kernel
    computes, and a disabled one."""
    shutil.copytree(REPO / "scenarios", tmp_path / "scenarios")
    sc = tmp_path / "scenarios" / "gait" / "H0918v3_RS2.scone"
    sc.write_text(sc.read_text().replace("<< ../measures/gait_walk_1ms.scone >>", """CompositeMeasure {
        GaitMeasure { name = Gait weight = 100 threshold = 0.05 termination_height = 0.85 min_velocity = 1.0 }
        GaitMeasure { name = LateGait start_time = 0.7 weight = 1 min_velocity = 1.2 max_velocity = 1.3 }
        CompositeMeasure { name = Late start_time = 0.5
            EffortMeasure { name = W measure_type = Wang2012 use_cost_of_transport = 1 stop_time = 1.5 }
            EffortMeasure { name = U measure_type = Uchida2016 }
            EffortMeasure { name = U3 measure_type = Umberger2003 include = "*_r" }
            EffortMeasure { name = U10 measure_type = Umberger2010 }
            EffortMeasure { name = B measure_type = Bhargava2004 exclude = "soleus_*" }
        }
        EffortMeasure { name = A measure_type = MuscleActivation use_muscle_volume_weighting = 1 }
        EffortMeasure { name = A2 measure_type = SquaredMuscleActivation }
        EffortMeasure { name = A3 measure_type = CubedMuscleActivation use_muscle_volume_weighting = 1 }
        EffortMeasure { name = F measure_type = TotalForce }
        EffortMeasure { name = S2 measure_type = SquaredMuscleStress }
        EffortMeasure { name = S3 measure_type = CubedMuscleStress }
        EffortMeasure { name = C measure_type = Constant }
        EffortMeasure { name = Off disabled = 1 measure_type = Wang2012 }
        DofMeasure { name = Knee dof = knee_angle_r position { min = -50 max = -10 abs_penalty = 1 } }
    }"""))
    return sc


def test_windows_nesting_and_every_effort_kind_agree_with_the_reference(mixed):
    compiled, reference = _both(mixed, _population(mixed, RS2_PAR, 3), 2.0)
    assert compiled == reference
    assert reference["Off:EffortMeasure"] == [0.0] * 3
    assert all(v > 0 for v in reference["W:EffortMeasure"])


def test_the_fast_path_with_mujocos_muscle_tendons(tmp_path):
    """A model whose muscle paths MuJoCo computes (a tendon sensor on one of them keeps its tendons: the plant copies
    the actuator lengths in and the tendon forces out), RS2 and two noisy copies: the fast path's branches for it."""
    shutil.copytree(REPO / "scenarios", tmp_path / "scenarios")
    xml = tmp_path / "scenarios" / "models" / "H0918v3.xml"
    xml.write_text(xml.read_text().replace("</mujoco>", '  <sensor><tendonpos name="sol" tendon="soleus_r"/>'
                                                        "</sensor>\n</mujoco>"))
    scenario = tmp_path / "scenarios" / "gait" / "H0918v3_RS2.scone"
    values = _population(scenario, RS2_PAR, 3)
    assert BatchSimulation(scenario, values).plant.paths is None
    compiled, reference = _both(scenario, values, 1.5, fast=True)
    assert compiled == reference


def test_a_run_in_parts_equals_one_run():
    """run(0.8) then run(): the second run starts from the excitations the compiled step computed last."""
    values = _population(RS2, RS2_PAR, 2)
    whole = BatchSimulation(RS2, values)
    whole.run(2.0)
    parts = BatchSimulation(RS2, values)
    parts.run(0.8)
    parts.run(1.2)
    assert parts._compiled is not None
    assert _result(parts) == _result(whole)


def test_the_recorded_channels_agree():
    """SCONE's channels at 100 Hz (what evaluate writes to the .sto): the recorder samples between the compiled
    step's measures and its controller, as between the Python step's record and control."""
    values = _population(RS2, RS2_PAR, 2)
    rows = []
    for compiled in (True, False):
        b = BatchSimulation(RS2, values, record=100, compiled_step=compiled)
        b.run(3.0)  # 301 rows: the bound row kernel's table (256 rows) grows once
        assert (b._compiled is not None) == compiled
        assert bool(b.recorder.bound) == compiled  # the compiled rows by one bound kernel call each
        rows.append((b.recorder.times, np.array(b.recorder.rows)))
    assert rows[0][0] == rows[1][0] and len(rows[0][0]) == 301
    assert np.array_equal(rows[0][1], rows[1][1], equal_nan=True)


def test_what_keeps_the_python_step():
    unbanked = BatchSimulation(RS2, [{}], bank=False)
    unbanked.run(0.05)
    assert unbanked._compiled is None and unbanked.compiled_step_reason.startswith("measure DofRT")
    off = BatchSimulation(RS2, [{}], compiled_step=False)
    off.run(0.05)
    assert off.compiled_step_reason == "switched off (compiled_step=False)"


@pytest.mark.parametrize("scenario, par", [
    ("Gait3D - H1922 - Hyfydy.scone", "H1922GaitRS2Hfd4.par"),  # 3D channels; its noise controller: Python step
    ("Gait2D - H0918 - OpenSim3.scone", "H0918GaitRS2Osim3.par"),  # an imported OpenSim model
])
def test_the_recorded_rows_of_scone_gaits_agree(scone_files, scenario, par):
    """The recorder's compiled row (fill_row) against its Python assembly on SCONE's own scenarios (shared)."""
    path = scone_files / "Examples3" / scenario
    values = _population(path, scone_files / "Examples3" / "init" / par, 2)
    rows = []
    for compiled in (True, False):
        b = BatchSimulation(path, values, record=100, compiled_step=compiled)
        assert b.recorder.compiled == compiled
        b.run(0.5)
        rows.append(np.array(b.recorder.rows))
    assert rows[0].shape == rows[1].shape and rows[0].shape[0] == 51
    assert np.array_equal(rows[0], rows[1], equal_nan=True)


def test_the_seed_002_objective_with_its_step_measure_agrees():
    """Seed 002's objective (the thesis's verbatim measures, a StepMeasure among them) on its unimpaired gait and two
    noisy copies: the StepMeasure's samples and every result the same."""
    study = REPO / "scenarios" / "studies" / "equinus_negative_stiffness_afo"
    scenario = study / "unimpaired.scone"
    values = _population(scenario, study / "init" / "unimpaired.par", 3)
    runs = []
    for compiled in (True, False):
        b = BatchSimulation(scenario, values, compiled_step=compiled)
        b.run(3.0)
        assert (b._compiled is not None) == compiled
        step = next(m for m in walk(b.measure) if m.comp.type_name == "StepMeasure")
        runs.append((_result(b), step.t, np.array(step.grf_y), np.array(step.cop), np.array(step.mask),
                     [len(step.cycles(s)) for s in range(3)]))
    (a, *sa), (r, *sr) = runs
    assert a == r
    assert sa[0] == sr[0] and all(np.array_equal(x, y) for x, y in zip(sa[1:4], sr[1:4])) and sa[4] == sr[4]
    assert min(sr[4]) >= 2  # gait cycles were found in 3 s


@pytest.mark.parametrize("scenario, reason", [
    ("studies/afo_stiffness_pf_weakness/pf_weakness_afo.scone", None),
    ("studies/afo_stiffness_pf_weakness/healthy.scone", None),
    ("studies/pathophysiology_afo/baseline.scone", None),
    ("studies/equinus_negative_stiffness_afo/altered.scone", None),
    ("studies/equinus_negative_stiffness_afo/afo_torque.scone", None),
    ("studies/viscoelastic_afo/afo.scone", None),
    ("studies/viscoelastic_afo/afo_tracking.scone", "measure MimicRT"),
    ("gait/H0918v3_GH2010.scone", None),
    ("gait/H0918v3_RS2_perturbed.scone", "external forces"),
])
def test_which_shipped_scenarios_run_compiled(scenario, reason):
    """The studies' objectives run the compiled step (what their sweeps spend their core-hours on); seed 000's
    tracking objective and the perturbed gait keep the Python step, and say why."""
    b = BatchSimulation(REPO / "scenarios" / scenario, [{}])
    b.prepare()
    assert b.compiled_step_reason == reason
    assert (b._compiled is None) == (reason is not None)
    if b._compiled is not None:  # and each takes the fast path
        assert b._compiled.fast_reason() is None

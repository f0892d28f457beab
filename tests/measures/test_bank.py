"""The penalty bank (scone_py.measures.bank): the range penalties of DofMeasure, MuscleMeasure and
ReactionForceMeasure sampled by one kernel call per control step give every measure's result to the last bit of
the Python reference (BatchSimulation(bank=False)), with activity windows and disabled measures as SCONE has them."""
from __future__ import annotations

import shutil

import numpy as np
import pytest

from scone_py.core.parfile import read_par
from scone_py.measures.bank import bank_measures
from scone_py.measures.base import walk
from scone_py.scenario.init import values_from_par
from scone_py.scenario.load import load_scenario
from scone_py.simulation.batch import BatchSimulation, noise_trials
from tests.conftest import REPO

STUDY = REPO / "scenarios" / "studies" / "afo_stiffness_pf_weakness"


def _raws(b: BatchSimulation) -> dict:
    f = b.fitness()
    out = {"fitness": f.tolist(), "end": b.end_time.tolist()}
    for m in walk(b.measure):
        out[m.name + ":" + m.comp.type_name] = m.raw(b.end_time, b.max_duration).tolist()
    return out


def _both(scenario, values, duration, overrides=None):
    runs = []
    for bank in (True, False):
        b = BatchSimulation(scenario, values, overrides=overrides, bank=bank)
        assert (b._bank is not None) == bank
        b.run(duration)
        runs.append(_raws(b))
    return runs


def _population(scenario, par, n, overrides=None):
    sc = load_scenario(scenario, overrides=overrides)
    v = dict(zip(sc.params.names(), values_from_par(sc.params, read_par(par)).values))
    return [v] + noise_trials(sc, v, n - 1, noise=0.02)


def test_the_shipped_gait_and_its_noisy_copies_give_the_same_results_to_the_last_bit():
    """The RS2 gait (its objective: two dual-sided DofMeasures, a ReactionForceMeasure from t = 1 s) and three copies
    with 2 % parameter noise, some of which fall: 3 s each."""
    scenario = REPO / "scenarios" / "gait" / "H0918v3_RS2.scone"
    banked, reference = _both(scenario, _population(scenario, REPO / "scenarios/gait/init/H0918v3_RS2.par", 4), 3.0)
    assert banked == reference
    assert reference["GRF:ReactionForceMeasure"] != [0.0] * 4  # the window from t = 1 s was sampled


def test_the_seed_001_objective_gives_the_same_results_to_the_last_bit():
    """Seed 001's objective (MuscleMeasures of the plantar flexors' activation, DofMeasures of the joint limits)."""
    scenario = STUDY / "pf_weakness_afo.scone"
    values = _population(scenario, STUDY / "init" / "org.par", 3)
    banked, reference = _both(scenario, values, 2.0)
    assert banked == reference


@pytest.fixture()
def windowed(tmp_path):
    """The RS2 scenario with an objective of windowed, nested and disabled banked measures."""
    shutil.copytree(REPO / "scenarios", tmp_path / "scenarios")
    sc = tmp_path / "scenarios" / "gait" / "H0918v3_RS2.scone"
    sc.write_text(sc.read_text().replace("<< ../measures/gait_walk_1ms.scone >>", """CompositeMeasure {
        GaitMeasure { name = Gait weight = 100 threshold = 0.05 termination_height = 0.85 min_velocity = 1.0 }
        CompositeMeasure { name = Late start_time = 0.5
            DofMeasure { name = Knee dof = knee_angle_r stop_time = 1.5
                         position { min = -50 max = -10 abs_penalty = 1 mode = highest }
                         velocity { min = -200 max = 200 squared_penalty = 1 mode = sum } }
            MuscleMeasure { name = Sol muscle = soleus_r start_time = 1.0
                            force { min = 0 max = 0.3 abs_penalty = 1 }
                            length { min = 0.9 max = 1.1 abs_penalty = 1 mode = lowest }
                            velocity { min = -0.2 max = 0.2 abs_penalty = 1 }
                            input { min = 0 max = 0.2 abs_penalty = 1 }
                            activation { min = 0 max = 0.2 abs_penalty = 1 } }
        }
        ReactionForceMeasure { name = Peak use_force_per_leg = 1 max = 1.2 abs_penalty = 1 mode = highest }
        DofMeasure { name = Off disabled = 1 dof = ankle_angle_l position { min = 0 max = 0 abs_penalty = 1 } }
    }"""))
    return sc


def test_windows_nesting_modes_and_disabled_measures_agree_with_the_reference(windowed):
    values = _population(windowed, REPO / "scenarios/gait/init/H0918v3_RS2.par", 3)
    banked, reference = _both(windowed, values, 2.5)
    assert banked == reference
    assert reference["Off:DofMeasure"] == [0.0] * 3
    assert all(v > 0 for v in reference["Knee:DofMeasure"])  # it was sampled in [0.5, 1.5) s


def test_a_tree_without_banked_measures_has_no_bank(tmp_path):
    shutil.copytree(REPO / "scenarios", tmp_path / "scenarios")
    sc = tmp_path / "scenarios" / "gait" / "H0918v3_RS2.scone"
    sc.write_text(sc.read_text().replace("<< ../measures/gait_walk_1ms.scone >>",
                                         "GaitMeasure { termination_height = 0.85 min_velocity = 1.0 }"))
    b = BatchSimulation(sc, [{}])
    assert b._bank is None and bank_measures(b.measure, 1) is None
    assert not np.any([m.banked for m in walk(b.measure)])

"""The controller's fused kernels (the gait states with the gates in one call, the reflexes with their sum and clamp
in another) against the controller's steps one call each (BatchSimulation(fused_control=False), the readable
reference): the same excitations, states and fitness to the last bit, and the fused reflex kernel only where the
excitation is the reflexes' alone."""
from __future__ import annotations

import numpy as np
import pytest

from scone_py.core.parfile import read_par
from scone_py.scenario.init import values_from_par
from scone_py.scenario.load import load_scenario
from scone_py.simulation.batch import BatchSimulation, noise_trials
from tests.conftest import REPO

GAIT = REPO / "scenarios" / "gait"
STUDY = REPO / "scenarios" / "studies" / "afo_stiffness_pf_weakness"


def _population(scenario, par, n):
    sc = load_scenario(scenario)
    v = dict(zip(sc.params.names(), values_from_par(sc.params, read_par(par)).values))
    return [v] + noise_trials(sc, v, n - 1, noise=0.02)


def _run(scenario, values, duration, fused):
    b = BatchSimulation(scenario, values, fused_control=fused)
    u, states = [], []
    for _ in range(int(round(duration / b.control_step))):
        if not b.running.any():
            break
        b.step()
        u.append(b.plant.excitation.copy())
        if b.controller.machine is not None:
            states.append(b.controller.machine.state.copy())
    return b, np.array(u), np.array(states), b.fitness()


@pytest.mark.parametrize("scenario, par", [
    (GAIT / "H0918v3_RS2.scone", GAIT / "init" / "H0918v3_RS2.par"),
    (GAIT / "H0918v3_GH2010.scone", GAIT / "init" / "H0918v3_GH2010.par"),
    (STUDY / "pf_weakness_afo.scone", STUDY / "init" / "org.par"),
], ids=["RS2", "GH2010", "seed001"])
def test_fused_and_reference_controllers_agree_to_the_last_bit(scenario, par):
    """The shipped RS2 and GH2010 gaits and the seed-001 scenario, each with two noisy copies (some fall): 2 s."""
    values = _population(scenario, par, 3)
    fused, u1, s1, f1 = _run(scenario, values, 2.0, True)
    ref, u2, s2, f2 = _run(scenario, values, 2.0, False)
    assert fused._plain_reflexes is True and ref._plain_reflexes is None  # the fused reflex kernel ran
    assert np.array_equal(u1, u2) and np.array_equal(s1, s2)
    assert np.array_equal(f1, f2, equal_nan=True)
    assert np.array_equal(fused.end_time, ref.end_time)


def test_a_controller_with_more_than_reflexes_keeps_the_step_by_step_path(scone_files):
    """SCONE's 3D gait: its torso reflexes drive the lumbar joint motor, and a NoiseController adds motor noise, so
    the fused reflex kernel is not used (the gait states' kernel is); the run is the reference's to the last bit."""
    ex = scone_files / "Examples3"
    scenario = ex / "Gait3D - H1922 - Hyfydy.scone"
    sc = load_scenario(scenario)
    values = [dict(zip(sc.params.names(), values_from_par(sc.params, read_par(ex / "init" /
                                                                               "H1922GaitRS2Hfd4.par")).values))]
    fused, u1, s1, f1 = _run(scenario, values, 0.5, True)
    ref, u2, s2, f2 = _run(scenario, values, 0.5, False)
    assert fused._plain_reflexes is False
    assert np.array_equal(u1, u2) and np.array_equal(s1, s2) and np.array_equal(f1, f2, equal_nan=True)

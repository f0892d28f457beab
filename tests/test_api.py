"""The Python API (scone_py.api): load, list parameters, evaluate a vector, a dict or a .par, read the channels."""
from __future__ import annotations

import numpy as np
import pytest

import scone_py
from scone_py.core.errors import SconeError
from scone_py.core.parfile import ParEntry, format_par
from tests.conftest import REPO

SCENARIO = REPO / "scenarios" / "gait" / "H0918v3_RS2.scone"
SHORT = ["CmaOptimizer.SimulationObjective.max_duration=0.2"]


@pytest.fixture(scope="module")
def sc():
    return scone_py.load(SCENARIO, SHORT)


def test_parameters_are_plain_dicts_in_scones_order(sc):
    pars = scone_py.parameters(sc)
    assert len(pars) == 53 and {"name", "mean", "std", "min", "max"} <= set(pars[0])
    assert pars[0]["name"] == sc.params.names()[0]


def test_the_means_a_vector_and_a_dict_give_the_same_simulation(sc):
    means = scone_py.evaluate(sc)
    vec = scone_py.evaluate(sc, values=[p.mean for p in sc.params])
    assert vec.fitness == means.fitness and np.array_equal(vec.channels["pelvis_tx"], means.channels["pelvis_tx"])
    name = sc.params.names()[1]
    changed = scone_py.evaluate(sc, values={name: 0.1})  # hip_flexion_r.offset: 0 -> 0.1 rad
    assert changed.fitness != means.fitness
    assert means.sim_time == pytest.approx(0.2) and not means.fell and means.error is None
    assert means.channels["time"].size == 21  # 100 Hz over 0.2 s, both ends included
    # the centre of mass moves forward at the speed reported
    assert means.distance > 0 and means.speed == pytest.approx(means.distance / 0.2)
    assert set(means.measures) == {"CompositeMeasure"} and "Gait" in means.measures["CompositeMeasure"]["children"]


def test_a_par_file_applies_its_best_column(sc, tmp_path):
    names = sc.params.names()
    entries = [ParEntry(p.name, p.mean, p.mean, p.std) for p in sc.params]
    entries[1] = ParEntry(names[1], 0.1, entries[1].mean, entries[1].std)
    par = tmp_path / "x.par"
    par.write_text(format_par(entries))
    from_par = scone_py.evaluate(sc, par=par)
    from_dict = scone_py.evaluate(sc, values={names[1]: entries[1].best})
    assert from_par.fitness == from_dict.fitness != scone_py.evaluate(sc, record=False).fitness


def test_overrides_reach_the_simulation():
    ev = scone_py.evaluate(SCENARIO, overrides=["CmaOptimizer.SimulationObjective.max_duration=0.1"], record=False)
    assert ev.sim_time == pytest.approx(0.1) and ev.channels == {}


def test_bad_vectors_and_names_are_clear_errors(sc):
    with pytest.raises(SconeError, match="the vector has 3 values; the scenario has 53"):
        scone_py.evaluate(sc, values=[1.0, 2.0, 3.0])
    with pytest.raises(SconeError, match="unknown parameter"):
        scone_py.evaluate(sc, values={"no.such.par": 1.0})

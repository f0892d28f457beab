"""Pathologies written as model Properties: weakness, shortened fibres, passive curve parameters, minimum
activation, knee ligament settings (SCONE's value and .factor forms)."""
from __future__ import annotations

import pytest

import scone_py
from scone_py.core.errors import SconeError
from scone_py.model import muscles as mus
from scone_py.plant.compile import compile_model
from scone_py.scenario.load import load_scenario
from tests.devices.conftest import scenario_with

# H0918v3 (scenarios/models/H0918v3.xml): soleus 3549 N, l_opt 0.044 m; gastroc 2241 N, l_opt 0.051 m
SOLEUS_FMAX, GASTROC_FMAX = 3549.0, 2241.0


def plant(tmp_path, block, name="p.scone"):
    f = scenario_with(tmp_path, block, name=name)
    return compile_model(load_scenario(f).model)[0]


def test_weakness_shortening_and_minimum_activation(tmp_path):
    """Seed 001/003: soleus and gastrocnemius at 40 %; seed 002: -30 % gastrocnemius optimal fibre length and a
    raised minimum activation."""
    pm = plant(tmp_path, "Properties { soleus_r { max_isometric_force.factor = 0.4 } "
                         "gastroc_r { max_isometric_force.factor = 0.4 optimal_fiber_length.factor = 0.7 "
                         "minimum_activation = 0.05 } }")
    P = pm.muscle_params
    sol, gas, sol_l = (pm.muscles.index(m) for m in ("soleus_r", "gastroc_r", "soleus_l"))
    assert P[sol, mus.FMAX] == pytest.approx(0.4 * SOLEUS_FMAX) and P[sol_l, mus.FMAX] == pytest.approx(SOLEUS_FMAX)
    assert P[gas, mus.FMAX] == pytest.approx(0.4 * GASTROC_FMAX)
    assert P[gas, mus.LOPT] == pytest.approx(0.7 * 0.051) and P[gas, mus.AMIN] == 0.05


def test_passive_fibre_and_tendon_curves_follow_their_named_parameters(tmp_path):
    """Seed 001 Appendix B re-parameterises the passive curves by OpenSim's names; the curve passes through
    (1 + strain at zero force, 0) and (1 + strain at one norm force, 1) with the given stiffness there."""
    pm = plant(tmp_path, "muscle_curves = millard2012\nProperties { soleus_r { fiber_strain_at_zero_force = 0.1 "
                         "fiber_strain_at_one_norm_force = 0.9 fiber_stiffness_at_one_norm_force = 3 "
                         "fiber_stiffness_at_low_force = 0.3 fiber_curviness = 0.6 "
                         "tendon_strain_at_one_norm_force = 0.08 tendon_stiffness_at_one_norm_force = 20 "
                         "tendon_norm_force_at_toe_end = 0.5 tendon_curviness = 0.4 } }")
    c = pm.millard[pm.muscles.index("soleus_r")]
    assert c.passive.value(1.1) == pytest.approx(0.0, abs=1e-12) and c.passive.value(1.9) == pytest.approx(1.0)
    assert c.passive.slope(1.9) == pytest.approx(3.0)
    assert c.tendon.value(1.0) == pytest.approx(0.0, abs=1e-12) and c.tendon.value(1.08) == pytest.approx(1.0)
    assert c.tendon.slope(1.08) == pytest.approx(20.0)
    assert pm.millard[pm.muscles.index("soleus_l")] is None  # the other side keeps OpenSim's defaults
    # only the strain given: stiffness fitted as OpenSim does (2 / (e_iso - e_zero) for the fibre)
    pm = plant(tmp_path, "muscle_curves = millard2012\nProperties { gastroc_l { fiber_strain_at_one_norm_force = 0.5 "
                         "} }", name="q.scone")
    c = pm.millard[pm.muscles.index("gastroc_l")]
    assert c.passive.value(1.5) == pytest.approx(1.0) and c.passive.slope(1.5) == pytest.approx(2.0 / 0.5)


def test_knee_ligament_properties(tmp_path):
    """Seed 001/004 knee ligament: 2 N m/deg and 0.2 N m/(deg/s) beyond 5-120 deg flexion."""
    pm = plant(tmp_path, "Properties { KneeLimit_r { damping = 0.2 upper_stiffness = 2 lower_limit = -120 } "
                         "KneeLimit_l { damping.factor = 0.4 } }")
    by_name = {x.name: x.params for x in pm.limit_forces}
    assert list(by_name["KneeLimit_r"]) == [-5.0, 2.0, -120.0, 2.0, 0.2, 0.01]
    assert by_name["KneeLimit_l"][4] == pytest.approx(0.5 * 0.4)


@pytest.mark.parametrize("block,message", [
    ("Properties { soleus_r { fiber_strain_at_one_norm_force = 0.5 } }", "need Millard's curves"),
    ("muscle_curves = millard2012\nProperties { soleus_r { fiber_strain_at_one_norm_force.factor = 0.5 } }",
     "takes a value, not a factor"),
    ("muscle_curves = millard2012\nProperties { soleus_r { fiber_strain_at_one_norm_force = -0.1 } }",
     "must exceed the strain at zero force"),
    ("Properties { KneeLimit_r { stifness = 3 } }", "unknown property 'stifness' of limit force KneeLimit_r"),
])
def test_bad_pathology_properties_are_located_errors(tmp_path, block, message):
    f = scenario_with(tmp_path, block)
    with pytest.raises(SconeError) as e:
        scone_py.evaluate(scone_py.load(f, ["CmaOptimizer.SimulationObjective.max_duration=0.01"]))
    assert message in e.value.message and e.value.loc is not None and e.value.loc.line >= 10


def test_optimised_muscle_properties_differ_per_simulation_of_a_batch(tmp_path):
    """Weakness and overactivity as optimisation parameters: a batch of two simulations gives each the result a
    simulation of its own gives."""
    import numpy as np

    from scone_py.simulation.batch import BatchSimulation

    f = scenario_with(tmp_path, "Properties { soleus_r { max_isometric_force.factor = 0.5~0.1<0.1,1> "
                                "minimum_activation = 0.02~0.01<0,0.2> } }", duration=0.3)
    names = [p["name"] for p in scone_py.parameters(scone_py.load(f))]
    assert "soleus_r.max_isometric_force.factor" in names and "soleus_r.minimum_activation" in names
    base = {p.name: p.mean for p in scone_py.load(f).params}
    points = [dict(base, **{"soleus_r.max_isometric_force.factor": 0.3, "soleus_r.minimum_activation": 0.1}),
              dict(base, **{"soleus_r.max_isometric_force.factor": 0.9, "soleus_r.minimum_activation": 0.01})]
    batch = BatchSimulation(f, points, record=100)
    P = batch.plant.muscle_table
    sol = batch.plant.model.muscles.index("soleus_r")
    assert P[0, sol, mus.FMAX] == pytest.approx(0.3 * SOLEUS_FMAX)
    assert P[1, sol, mus.FMAX] == pytest.approx(0.9 * SOLEUS_FMAX)
    batch.run()
    both = batch.fitness()
    assert np.all(batch.recorder.arrays(0)["soleus_r.activation"] >= 0.1 - 1e-12)
    for k, point in enumerate(points):
        alone = BatchSimulation(f, [point])
        alone.run()
        assert alone.fitness()[0] == both[k]
    assert both[0] != both[1]


def test_optimised_curve_properties_that_differ_in_a_batch_are_an_error(tmp_path):
    from scone_py.simulation.batch import BatchSimulation

    f = scenario_with(tmp_path, "muscle_curves = millard2012\nProperties { soleus_r { "
                                "fiber_strain_at_one_norm_force = 0.6~0.05<0.3,0.9> } }", duration=0.1)
    base = {p.name: p.mean for p in scone_py.load(f).params}
    points = [dict(base, **{"soleus_r.fiber_strain_at_one_norm_force": x}) for x in (0.5, 0.7)]
    with pytest.raises(SconeError, match="differ between the simulations of a batch"):
        BatchSimulation(f, points)
    BatchSimulation(f, [points[0], points[0]])  # equal values are one plant

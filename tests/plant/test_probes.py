"""The plant's probes (scone_py.plant.probes): integration-rate samples taken inside the step, against the Python
reference that steps one integration step at a time and samples from Python after each."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from scone_py.plant import plant as plant_module
from scone_py.simulation.batch import BatchSimulation

REPO = Path(__file__).resolve().parents[2]
# seeds 001/003's objective: GrfRateMeasure and HeadAccelerationMeasure, the two probed measures
STUDY = REPO / "scenarios" / "studies" / "afo_stiffness_pf_weakness"


def _probed(sim):
    return [m for m, *_ in sim._probed]


@pytest.mark.parametrize("use_callback", [True, False])
def test_probed_measures_equal_the_per_step_python_hooks_bit_for_bit(monkeypatch, use_callback):
    """The walking seed-001 baseline, two simulations (one with a perturbed parameter set), 0.5 s: the variation
    totals, the recorded coordinates and the fitness with the probes equal those of the Python hooks exactly, with
    the control callback and with the Python force loop."""
    from scone_py.core.parfile import read_par
    from scone_py.scenario.init import values_from_par
    from scone_py.scenario.load import load_scenario

    monkeypatch.setattr(plant_module, "USE_CALLBACK", use_callback)
    scenario = STUDY / "previous" / "pf_weakness_afo_v1.scone"
    sc = load_scenario(scenario)
    par = read_par(STUDY / "previous" / "pf_weakness_afo_v1.par")
    best = dict(zip(sc.params.names(), values_from_par(sc.params, par).values))
    other = {k: v * 1.01 if not k.endswith(".offset") else v for k, v in best.items()}
    runs = []
    for probes in (True, False):
        sim = BatchSimulation(scenario, [best, other], probes=probes)
        assert sim.plant.callback == use_callback
        assert bool(sim._probed) == probes and bool(sim.plant.substep_hooks) != probes
        sim.run(0.5)
        variation = [m.total.copy() for m in _probed(sim)] if probes else None
        runs.append((variation, sim.plant.qpos.copy(), sim.fitness()))
    (totals, qpos_probed, fit_probed), (_, qpos_hooks, fit_hooks) = runs
    assert len(totals) == 2 and all((t > 0).all() for t in totals)  # GRF rate and head acceleration both summed
    assert np.array_equal(qpos_probed, qpos_hooks)
    assert np.array_equal(fit_probed, fit_hooks)


def test_probe_samples_are_the_leg_grf_and_the_head_point_velocity():
    """After a step, the sample the plant takes of the present state equals what the simulation's own sensors give:
    each leg's GRF x, y [BW] (leg_grf_cop, from the same contact outputs) and the head point's velocity x, y (the
    Python body_point of MuJoCo's velocity stage)."""
    sim = BatchSimulation(STUDY / "pf_weakness_afo.scone", [{}, {}, {}])
    sim.run(0.3)
    pl = sim.plant
    n = sim.substeps
    pl.probe_count[:] = n  # the slot after the callback's samples, as in a step
    pl.sample_probes(np.ones(pl.nsim, dtype=bool))
    sample = pl.probe_out[:, n]
    columns = {type(m).__name__: (c, w) for m, c, w, _ in sim._probed}
    c, w = columns["GrfRateRT"]
    raw = sim._leg_contact()[2][..., :2].reshape(pl.nsim, -1) / sim.bw
    np.testing.assert_array_equal(sample[:, c:c + w], raw)
    head = next(m for m, *_ in sim._probed if type(m).__name__ == "HeadAccelerationRT")
    c, w = columns["HeadAccelerationRT"]
    _, vel, _ = sim.body_point(head.body, head.point)
    np.testing.assert_array_equal(sample[:, c:c + w], vel[:, :2])
    assert np.abs(sample).max() > 0


def test_a_full_probe_table_is_not_written_past_its_end():
    """The callback and sample_probes stop at the table's last sample: a step of more integration steps than the
    table holds leaves the counters at its size."""
    sim = BatchSimulation(STUDY / "pf_weakness_afo.scone", [{}])
    pl = sim.plant
    size = pl.probe_out.shape[1]
    pl.step(3 * size)
    assert (pl.probe_count == size).all()
    pl.sample_probes()
    assert (pl.probe_count == size).all()

"""scone-py's GrfRateMeasure and HeadAccelerationMeasure (seed 001's GRF-jerk and head-acceleration terms)."""
from __future__ import annotations

import shutil

import numpy as np
import pytest

from scone_py.measures.base import Inputs, walk
from scone_py.measures.body import GrfRateRT
from scone_py.scenario.load import load_scenario
from scone_py.simulation.batch import BatchSimulation
from tests.conftest import REPO, scenario_text


def test_total_variation_per_metre_on_a_synthetic_signal(tiny):
    comp = load_scenario(tiny(scenario_text(measure="GrfRateMeasure { min_distance = 0.5 }"))) \
        .optimizer.children[0].children[1]
    x0 = Inputs(0.0, np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]]), *([None] * 9))
    m = GrfRateRT(comp, 2, x0)
    on = np.array([True, True])
    # two legs (x, y) per simulation; |changes|: sim 0: (1 + 0.5) + (2 + 2) = 5.5; sim 1 stops after the 2nd step
    for k, (a, b) in enumerate([((0, 0, 0, 0), (0, 0, 0, 0)), ((1, 0, 2, 0), (1, 1, 1, 1)),
                                ((0.5, 0, 0, 0), (9, 9, 9, 9))]):
        m.substep(0.001 * (k + 1), np.array([a, b], dtype=float), np.array([True, k < 2]))
    m.update(Inputs(1.0, np.array([[2.0, 1.0, 0.0], [0.2, 1.0, 0.0]]), *([None] * 9)), on)
    # distances 2 m and 0.2 m (clamped to min_distance 0.5)
    assert m.raw(np.array([1.0, 1.0]), 1.0).tolist() == pytest.approx([5.5 / 2.0, 4.0 / 0.5])


@pytest.fixture(scope="module")
def gait_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("rate")
    shutil.copytree(REPO / "scenarios", tmp / "scenarios")
    sc = tmp / "scenarios" / "gait" / "H0918v3_RS2.scone"
    sc.write_text(sc.read_text().replace("max_duration = 20", "max_duration = 4").replace(
        "<< ../measures/gait_walk_1ms.scone >>",
        "CompositeMeasure { GrfRateMeasure { name = GrfRate } "
        "HeadAccelerationMeasure { name = Head body = torso offset = [ 0 0.6 0 ] } "
        "HeadAccelerationMeasure { name = Pelvis body = pelvis } }"))
    from scone_py.core.parfile import read_par
    from scone_py.scenario.init import values_from_par

    s = load_scenario(sc)
    v = dict(zip(s.params.names(), values_from_par(s.params, read_par(tmp / "scenarios/gait/init/H0918v3_RS2.par"))
                 .values))
    # at the 0.5 ms default step the toe contact force chatters from step to step (see docs/fidelity.md); at
    # 0.25 ms it has converged (0.125 ms gives the same total variation), which is what these tests need
    sim = BatchSimulation(sc, [v], record=100.0, integration_step=0.00025)
    sim.run()
    return sim


def test_grf_rate_on_the_shipped_gait_exceeds_its_100_hz_estimate(gait_run):
    sim = gait_run
    sim.fitness()
    grf_rate = next(m for m in walk(sim.measure) if m.name == "GrfRate")
    value = grf_rate.raw(sim.end_time, sim.max_duration)[0]
    ch = sim.recorder.arrays(0)
    bw = sim.bw
    tv = sum(np.abs(np.diff(ch[f"{leg}.grf_{d}"])).sum() / bw for leg in ("leg0_l", "leg1_r") for d in "xy")
    sampled = tv / (ch["com_x"][-1] - ch["com_x"][0])
    # the integration-rate total variation sees every change the 100 Hz samples see, and more
    assert value >= sampled * 0.999 and np.isfinite(value)
    # and not much more: the contact force is smooth at this step, so the 100 Hz samples miss little (measured
    # 10.51 against 9.38 BW per metre, 12 % more)
    assert value <= sampled * 1.25


def test_head_acceleration_of_the_pelvis_origin_is_the_variation_of_its_translation_velocities(gait_run):
    # the pelvis origin moves with the pelvis_tx / pelvis_ty slide joints, so its velocity is (pelvis_tx_u,
    # pelvis_ty_u): the integration-rate value bounds the 100 Hz estimate from the .sto channels from above
    sim = gait_run
    sim.fitness()
    head = next(m for m in walk(sim.measure) if m.name == "Head")
    pelvis = next(m for m in walk(sim.measure) if m.name == "Pelvis")
    h, p = head.raw(sim.end_time, 4.0)[0], pelvis.raw(sim.end_time, 4.0)[0]
    ch = sim.recorder.arrays(0)
    dist = ch["com_x"][-1] - ch["com_x"][0]
    sampled = (np.abs(np.diff(ch["pelvis_tx_u"])).sum() + np.abs(np.diff(ch["pelvis_ty_u"])).sum()) / dist
    assert p >= sampled * 0.999 and p < 3 * sampled
    assert np.isfinite(h) and h > 0 and h != p  # a point 0.6 m up the torso moves differently

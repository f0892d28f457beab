"""The Hunt-Crossley dissipation integrated semi-implicitly (``contact_damping = semi_implicit``, the default since
2026-12-15, a scone-py extension): the backward-Euler force of the damper b = 1.5 c f_H on the sphere's body, which
is more accurate at 0.5 ms and lets the plant step at 1 ms (docs/models.md)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from scone_py.model import contact as hc
from scone_py.scenario.init import par_point
from scone_py.scenario.load import load_scenario
from scone_py.simulation.batch import BatchSimulation
from tests.conftest import REPO, STABILITY_FIRST_RS2_PAR

R = 0.03
GAIT = REPO / "scenarios" / "gait"
MODEL = "CmaOptimizer.SimulationObjective.ModelMuJoCo."


def _row(dt_per_mass):
    """A plant row: parameters, effective stiffness, radius, the friction's and the damping's dt / m."""
    return np.concatenate([hc.derived_table([5e6, 1.0, 0.9, 0.6, 0.6, 0.15])[0], [R, 0.0, dt_per_mass]])


@pytest.mark.parametrize("depth", [0.002, 0.0148])
@pytest.mark.parametrize("vy", [-0.5, 0.0, 0.3])
def test_the_damping_term_is_divided_by_one_plus_b_dt_over_m(depth, vy):
    dtm = 0.001 / 1.25  # 1 ms on a 1.25 kg foot
    out = np.zeros(7)
    hc.sphere_force(0.0, R - depth, 0.0, 0.0, vy, 0.0, 0.0, 0.0, 0.0, R, _row(dtm), out)
    f_hertz = 4 / 3 * math.sqrt(R) * 5e6 * 2 ** -1.5 * depth ** 1.5
    b = 1.5 * 1.0 * f_hertz  # N s/m
    expected = f_hertz + b * -vy / (1 + b * dtm)
    assert out[1] == pytest.approx(max(expected, 0.0), rel=1e-12)
    explicit = np.zeros(7)
    hc.sphere_force(0.0, R - depth, 0.0, 0.0, vy, 0.0, 0.0, 0.0, 0.0, R, _row(0.0), explicit)
    assert explicit[1] == pytest.approx(max(f_hertz * (1 + 1.5 * -vy), 0.0), rel=1e-12)  # 0: the explicit law
    if vy == 0.0:
        assert out[1] == explicit[1]  # only the dissipation changes


def _stability_first_rs2(overrides):
    """The stability-first RS2 gait for 8 s: it walks 20 s at 1 ms with the semi-implicit damping, where the
    energy-efficient gaits shipped now fall after 3.4-3.6 s (docs/models.md)."""
    sc = GAIT / "H0918v3_RS2.scone"
    params = load_scenario(sc).params
    values = par_point(params, STABILITY_FIRST_RS2_PAR)
    sim = BatchSimulation(sc, [values], overrides=overrides)
    sim.run(8.0)
    return sim


def test_at_1_ms_the_stability_first_gait_walks_only_with_the_semi_implicit_damping():
    semi = _stability_first_rs2([MODEL + "contact_damping=semi_implicit", MODEL + "integration_step=0.001"])
    assert semi.plant.dt == 0.001 and semi.running[0] and semi.time >= 8.0 - 1e-9
    explicit = _stability_first_rs2([MODEL + "contact_damping=explicit", MODEL + "integration_step=0.001"])
    assert not explicit.running[0] and explicit.end_time[0] < 2.0  # falls (docs/models.md: 1.2 s)

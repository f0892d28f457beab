"""EffortMeasure Uchida2016 against the model as ../shared/reference/metabolics.md section 6.4 states it (SCONE's
EffortMeasure::GetUchida2016), computed muscle by muscle here."""
from __future__ import annotations

import math

import numpy as np
import pytest

from scone_py.measures.metabolics import NO_TERMS, uchida2016_power


def uchida_muscle(u, a, lnorm, f_iso, v, f_active, lopt, vmax, mass, r):
    """Metabolic rate [W] of one muscle: activation/maintenance, shortening/lengthening heat, work; the clamps."""
    S = 1.5
    A = u if u > a else (u + a) / 2
    if u == 0:
        f_st = 1.0
    else:
        slow, fast = r * math.sin(math.pi * u / 2), (1 - r) * (1 - math.cos(math.pi * u / 2))
        f_st = slow / (slow + fast)
    h_am = 128 * (1 - f_st) + 25
    am = S * A ** 0.6 * (h_am if lnorm <= 1 else 0.4 * h_am + 0.6 * h_am * f_iso)
    alpha_st, alpha_ft = 100 / (vmax / 2.5), 153 / vmax
    vbar = v / lopt
    if vbar <= 0:
        sh = S * A * A * (min(100.0, -alpha_st * vbar) * f_st - alpha_ft * vbar * (1 - f_st))
    else:
        sh = S * A * 4 * alpha_st * vbar
    if lnorm > 1:
        sh *= f_iso
    w = -max(f_active, 0.0) * v / mass
    if am + sh + w < 0:
        sh -= am + sh + w
    return (max(am + sh, 1.0) + w) * mass


def test_uchida2016_matches_the_published_model_on_every_branch():
    rng = np.random.default_rng(7)
    nsim, nm = 40, 6
    u = rng.uniform(0, 1, (nsim, nm))
    u[0, 0] = 0.0  # f_ST = 1 at zero excitation
    a = rng.uniform(0.01, 1, (nsim, nm))
    lnorm = rng.uniform(0.6, 1.5, (nsim, nm))
    f_iso = rng.uniform(0.2, 1.0, (nsim, nm))
    lopt = np.array([0.1, 0.05, 0.06, 0.09, 0.08, 0.1])
    vmax = np.full(nm, 10.0)
    v = rng.uniform(-12, 6, (nsim, nm)) * lopt  # fast shortening hits the 100 W/kg cap, lengthening too
    f_active = rng.uniform(-50, 3000, (nsim, nm))
    mass = np.array([1.0, 0.4, 0.3, 2.5, 1.2, 0.8])
    r = np.array([0.721, 0.759, 0.546, 0.484, 0.5, 0.55])  # seed 001 Appendix A slow-twitch ratios
    body_mass = 75.0
    per_sim = lambda x: np.ascontiguousarray(np.broadcast_to(x, (nsim, nm)))  # each simulation's muscle table
    got = uchida2016_power(u, a, lnorm, f_iso, v, f_active, per_sim(lopt), per_sim(vmax), per_sim(mass), r,
                      1.2 * body_mass, NO_TERMS)
    for s in range(nsim):
        expected = 1.2 * body_mass + sum(uchida_muscle(u[s, i], a[s, i], lnorm[s, i], f_iso[s, i], v[s, i],
                                                       f_active[s, i], lopt[i], vmax[i], mass[i], r[i])
                                         for i in range(nm))
        assert got[s] == pytest.approx(expected, rel=1e-12)


def test_a_resting_muscle_costs_its_heat_floor():
    """Zero excitation and activation, no motion: 1 W/kg per muscle plus the 1.2 W/kg basal rate."""
    z = np.zeros((1, 2))
    got = uchida2016_power(z, z, np.ones((1, 2)), np.ones((1, 2)), z, z, np.array([[0.1, 0.1]]),
                           np.array([[10.0, 10.0]]), np.array([[0.5, 2.0]]), np.array([0.5, 0.5]), 1.2 * 80, NO_TERMS)
    assert got[0] == pytest.approx(1.2 * 80 + 0.5 + 2.0)


def test_uchida2016_runs_in_a_scenario(tmp_path):
    import scone_py
    from tests.devices.conftest import PAR, scenario_with_measure

    f = scenario_with_measure(tmp_path, "CompositeMeasure {\n"
                                        " GaitMeasure { name = Gait weight = 100 min_velocity = 1 }\n"
                                        " EffortMeasure { name = Effort weight = 1.5 measure_type = Uchida2016 "
                                        "use_cost_of_transport = 1 }\n}")
    ev = scone_py.evaluate(f, par=PAR)
    effort = ev.measures["CompositeMeasure"]["children"]["Effort"]
    assert ev.error is None
    # the cost of transport from the recording: the metabolic_power channel (this measure's model) integrated from
    # the first control step, over body mass times the distance (at least the measure's min_distance of 1 m)
    import numpy as np

    ch = ev.channels
    t = ch["time"]
    m = t >= 0.005
    mass = float(np.sum(scone_py.api.plant_model(f).body_mass))
    distance = max(1.0, abs(ch["com_x"][-1] - ch["com_x"][0]))
    expected = np.trapezoid(ch["metabolic_power"][m], t[m]) / (mass * distance)
    assert effort["raw"] == pytest.approx(expected, rel=0.03)

"""The shipped optimised gaits walk: scenarios/gait/init/<scenario>.par on scenarios/gait/<scenario>.scone.

Each .par was produced by scone-py's own optimizer (how: docs/performance.md, "Shipped gaits"). Plausible-gait
bands are wide bands around healthy adults walking at self-selected speed: cadence about 100-120 steps/min and
stance about 60 % of the gait cycle (Perry & Burnfield, Gait Analysis, 2nd ed., 2010, ch. 1-2; Winter, The
Biomechanics and Motor Control of Human Gait, 2nd ed., 1991), stride length about 1.2-1.6 m at 1.1-1.4 m/s (the
same sources; shorter at the slower speeds these gaits walk).

Normal adult ranges of speed and cost of transport:
- comfortable walking speed 0.94-1.43 m/s: the range of the age- and sex-stratum means in Bohannon & Williams
  Andrews, "Normal walking speed: a descriptive meta-analysis", Physiotherapy 97 (2011) 182-189 (23111 adults;
  women aged 80-99 slowest at 94.3 cm/s, men aged 40-49 fastest at 143.4 cm/s);
- net cost of transport 1.6-3.8 J/(kg m): mean +- 2 SD over young and older adults in Das Gupta, Bobbert &
  Kistemaker, "The metabolic cost of walking in healthy young and older adults - a systematic review and meta
  analysis", Sci. Rep. 9 (2019) 8814, doi 10.1038/s41598-019-45602-4 (net 2.4 +- 0.4 young, 2.8 +- 0.5 older;
  gross 3.4 +- 0.4 and 3.8 +- 0.4). The model's counterpart of a measured net cost is the muscles' energy without the
  metabolic model's basal rate (``scone-py analyze``'s net cost of transport); seeds 001 and 003 compare their
  simulated muscle-only mCoT with measured net values the same way. The gross value depends on the basal rate the
  metabolic model assumes (Wang2012: 1.51 W/kg), so it is pinned below but not held to the measured gross range.
"""
from __future__ import annotations

from functools import cache

import pytest

import scone_py
from scone_py.analysis.gait import gait_parameters
from scone_py.analysis.inverse_dynamics import model_info
from scone_py.analysis.kinetics import cost_of_transport
from scone_py.simulation.batch import BatchSimulation
from tests.conftest import REPO, perturbed_values

GAITS = ["H0918v3_RS2", "H0918v3_GH2010", "H0918v3_RS2_efficient_robust", "H0918v3_GH2010_efficient_robust"]
#: every gait is checked over 20 s and without the objective's own noise copies (robustness_trials), which the
#: robust gaits' optimisations simulated over 10 s
WALK = ["CmaOptimizer.SimulationObjective.max_duration=20", "CmaOptimizer.SimulationObjective.robustness_trials=0"]
CADENCE = (85.0, 135.0)  # steps/min
STRIDE_LENGTH = (0.9, 1.7)  # m
DUTY_FACTOR = (0.55, 0.70)  # stance fraction of the stride
#: gross cost of transport [J/(kg m)] of each shipped gait as ``scone-py analyze`` reports it (Wang2012 with its basal
#: rate of 1.51 W/kg; measured on 2026-12-15 and, for RS2 and both GH2010 gaits, 2026-12-17): all are above the
#: measured gross range of normal adults (2.6-4.6, Das Gupta et al. 2019), while their net costs are inside the net
#: range
COST_OF_TRANSPORT = {"H0918v3_RS2": 5.084, "H0918v3_GH2010": 5.333, "H0918v3_RS2_efficient_robust": 5.088,
                     "H0918v3_GH2010_efficient_robust": 5.313}
NORMAL_SPEED = (0.94, 1.43)  # m/s, Bohannon & Williams Andrews 2011 (module docstring)
NORMAL_NET_COST_OF_TRANSPORT = (1.6, 3.8)  # J/(kg m), Das Gupta et al. 2019 (module docstring)


def files(name):
    return REPO / "scenarios" / "gait" / f"{name}.scone", REPO / "scenarios" / "gait" / "init" / f"{name}.par"


@cache
def body_info(name):
    """The gait's model facts (mass, ...) that the cost of transport divides by, built once per gait."""
    return model_info(files(name)[0], overrides=WALK)


@pytest.fixture(scope="module", params=GAITS)
def gait(request):
    scenario, par = files(request.param)
    sc = scone_py.load(scenario, overrides=WALK)
    return request.param, sc, par, scone_py.evaluate(sc, par=par)


def test_the_shipped_gait_walks_the_full_duration_at_the_measures_speed(gait):
    name, sc, par, ev = gait
    duration = float(sc.optimizer.children[0].values["max_duration"])
    assert duration == 20 and ev.sim_time == pytest.approx(duration) and not ev.fell and ev.error is None
    # the objective's own criterion: no fall and no step-speed shortfall beyond the GaitMeasure's threshold (its
    # speed is checked against measured adults below, not against a bound that follows from this one)
    assert ev.measures["CompositeMeasure"]["children"]["Gait"]["weighted"] == 0.0


def test_the_shipped_gait_has_a_plausible_cadence_stride_and_stance(gait):
    g = gait_parameters(gait[3].channels)
    assert g["strides"] >= 20
    assert CADENCE[0] <= g["cadence"] <= CADENCE[1]
    assert STRIDE_LENGTH[0] <= g["stride_length"] <= STRIDE_LENGTH[1]
    assert DUTY_FACTOR[0] <= g["duty_factor"] <= DUTY_FACTOR[1]


def test_the_shipped_gait_has_the_cost_of_transport_its_objective_gave_it(gait):
    """analyze's gross cost of transport against the objective's own Effort term (Wang2012, use_cost_of_transport)
    of the same simulation: analyze averages whole strides of the 100 Hz recording, the measure integrates every
    control step of the whole walk, start included; measured 0.6-0.9 % apart (RS2 5.084 / 5.119, GH2010
    5.333 / 5.287). Then a regression pin of analyze's value (COST_OF_TRANSPORT, 2026-12-15 / 17)."""
    name, sc, par, ev = gait
    cot = cost_of_transport(body_info(name), ev.channels)
    effort = ev.measures["CompositeMeasure"]["children"]["Effort"]
    assert effort["type"] == "EffortMeasure"
    assert cot == pytest.approx(effort["raw"], rel=0.015)
    assert cot == pytest.approx(COST_OF_TRANSPORT[name], rel=0.01)  # regression pin


def test_the_shipped_gait_walks_at_a_normal_adult_speed(gait):
    g = gait_parameters(gait[3].channels)
    assert NORMAL_SPEED[0] <= g["speed"] <= NORMAL_SPEED[1]


def test_the_shipped_gait_has_a_normal_adult_net_cost_of_transport(gait):
    name, sc, par, ev = gait
    net = cost_of_transport(body_info(name), ev.channels, net=True)
    assert NORMAL_NET_COST_OF_TRANSPORT[0] <= net <= NORMAL_NET_COST_OF_TRANSPORT[1], f"net {net:.2f} J/(kg m)"


def perturbed_runs(scenario, par, trials=5, noise=0.005):
    sim = BatchSimulation(scenario, perturbed_values(scenario, par, trials, noise), nthread=2, overrides=WALK)
    sim.run()
    return sim.end_time, float(sim.max_duration)


@pytest.mark.parametrize("name", GAITS)
def test_the_shipped_gait_survives_half_a_percent_parameter_noise(name):
    end, duration = perturbed_runs(*files(name))
    assert (end >= duration - 1e-9).sum() >= 4, f"walked the full {duration:g} s in {end.tolist()}"

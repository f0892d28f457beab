"""Measure scoring on synthetic trajectories, expected values computed by hand from SCONE's rules
(scone/measures/Measure.cpp, RangePenalty.h, GaitMeasure.cpp, EffortMeasure.cpp)."""
from __future__ import annotations

import numpy as np
import pytest

from scone_py.measures.base import Inputs, MeasureRT, RangePenalty, default_name
from scone_py.measures.body import MuscleRT
from scone_py.measures.gait import BalanceRT, GaitRT
from scone_py.measures.metabolics import EffortRT
from scone_py.model import muscles as mus
from scone_py.scenario.load import load_scenario
from tests.conftest import scenario_text


def rp(mode="average", lo=-1.0, hi=1.0, a=1.0, s=0.0, n=1):
    return RangePenalty({"min": lo, "max": hi, "abs_penalty": a, "squared_penalty": s, "mode": mode}, n)


def feed(pen, samples):
    for t, v in samples:
        pen.add(t, np.array([v]), np.array([True]))
    return pen.result()[0]


SAMPLES = [(0.1, 0.0), (0.2, 2.0), (0.3, 3.0), (0.5, -1.5)]  # penalties 0, 1, 2, 0.5 with |v| - 1 beyond +-1


def test_range_penalty_modes_and_trapezoidal_integration():
    # trapezoid: 0.1*(0+1)/2 + 0.1*(1+2)/2 + 0.2*(2+0.5)/2 = 0.05 + 0.15 + 0.25 = 0.45
    assert feed(rp("sum"), SAMPLES) == pytest.approx(0.45)
    assert feed(rp("average"), SAMPLES) == pytest.approx(0.45 / 0.4)  # over [first, last] sample
    assert feed(rp("highest"), SAMPLES) == pytest.approx(2.0)
    assert feed(rp("lowest"), SAMPLES) == pytest.approx(0.0)
    assert feed(rp("average"), SAMPLES[2:3]) == pytest.approx(2.0)  # a single sample is its own average
    # squared penalty: e^2
    assert feed(rp("highest", a=0.0, s=1.0), SAMPLES) == pytest.approx(4.0)


class Fixed(MeasureRT):
    def __init__(self, comp, raw):
        super().__init__(comp, 1)
        self._raw = raw

    def raw(self, end_time, duration):
        return np.array([self._raw])


class Comp:
    type_name = "Test"

    def __init__(self, **values):
        self.values = dict(name="t", start_time=0.0, stop_time=0.0, weight=2.0, threshold=None,
                           threshold_transition=0.0, result_offset=0.0, minimize=True, soft_threshold=None,
                           disabled=False, scale_weight_by_relative_duration=False)
        self.values.update(values)

    @property
    def settings(self):  # a block's typed settings (scone_py.scenario.registry.Component.settings)
        from types import SimpleNamespace

        return SimpleNamespace(**self.values)


@pytest.mark.parametrize("raw,expected", [(0.04, 0.0), (0.05, 0.0), (0.3, 2 * 0.3 * (0.3 - 0.05) / 0.5),
                                          (0.6, 2 * 0.6)])
def test_threshold_and_transition(raw, expected):
    m = Fixed(Comp(threshold=0.05, threshold_transition=0.5), raw)
    assert m.weighted(np.array([1.0]), 1.0)[0] == pytest.approx(expected)


def test_soft_threshold_and_offset():
    assert Fixed(Comp(soft_threshold=0.2), 0.5).weighted(np.array([1.0]), 1.0)[0] == pytest.approx(2 * 0.3)
    assert Fixed(Comp(soft_threshold=0.2), 0.1).weighted(np.array([1.0]), 1.0)[0] == 0.0
    assert Fixed(Comp(threshold=1.0, minimize=False), 0.5).weighted(np.array([1.0]), 1.0)[0] == 1.0


def inputs(t, com_x, com_y, loads, foot_x, nmus=2):
    return Inputs(t, np.array([[com_x, com_y, 0.0]]), np.array([loads], dtype=float),
                     np.array([[[foot_x[0], 0, 0], [foot_x[1], 0, 0]]], dtype=float), np.zeros((1, 3)),
                     np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, nmus)), np.zeros((1, nmus)),
                     np.zeros((1, nmus, mus.N_OUT)))


def gait_measure(tiny, **kw):
    text = scenario_text(measure="GaitMeasure { min_velocity = 1.0 " +
                         " ".join(f"{k} = {v}" for k, v in kw.items()) + " }")
    comp = load_scenario(tiny(text)).optimizer.children[0].children[1]
    return comp


def test_gait_measure_steps_and_result(tiny):
    comp = gait_measure(tiny, initiation_steps=0)
    x0 = inputs(0.0, 0.0, 1.0, (1.0, 0.0), (0.0, 0.0))
    g = GaitRT(comp, 1, x0)
    run = np.array([True])
    g.update(inputs(0.01, 0.0, 1.0, (1.0, 0.0), (0.0, 0.0)), run)  # first update initialises the contacts
    # new contact of leg 1 at t = 0.5 after moving 0.6 m: step of 0.6 m in 0.5 s (1.2 m/s, within range)
    g.update(inputs(0.5, 0.6, 1.0, (1.0, 1.0), (0.6, 0.6)), run)
    # new contact of leg 0 at t = 1.0 after another 0.3 m (0.6 m/s: 0.4 below min_velocity)
    g.update(inputs(0.6, 0.7, 1.0, (0.0, 1.0), (0.7, 0.7)), run)
    g.update(inputs(1.0, 0.9, 1.0, (1.0, 1.0), (0.9, 0.9)), run)
    g.finish(inputs(1.0, 0.9, 1.0, (1.0, 1.0), (0.9, 0.9)), np.array([True]))
    # steps: (0.5 s, 0.6 m) -> nv 1; (0.5 s, 0.3 m) -> v 0.6, penalty -0.4, nv = 1 - 0.4 / 1 = 0.6; final pseudo
    # step (0 s, 0 m) adds nothing; no fall. raw = 1 - (0.5 * 1 + 0.5 * 0.6) / 1.0 = 0.2
    assert g.raw(np.array([1.0]), 1.0)[0] == pytest.approx(0.2)


def test_gait_measure_fall_adds_the_remaining_time(tiny):
    comp = gait_measure(tiny, initiation_steps=0, termination_height=0.85)
    g = GaitRT(comp, 1, inputs(0.0, 0.0, 1.0, (1.0, 0.0), (0.0, 0.0)))
    run = np.array([True])
    g.update(inputs(0.01, 0.0, 1.0, (1.0, 0.0), (0.0, 0.0)), run)
    g.update(inputs(0.5, 0.6, 1.0, (1.0, 1.0), (0.6, 0.6)), run)
    term = g.update(inputs(0.6, 0.6, 0.8, (1.0, 1.0), (0.6, 0.6)), run)  # COM below 0.85 of its initial height
    assert term[0]
    g.finish(inputs(0.6, 0.6, 0.8, (1.0, 1.0), (0.6, 0.6)), np.array([True]))
    # steps (0.5, 0.6 m) nv 1 and the final (0.1 s, 0 m) nv = 1 - 1 = 0; plus 10 - 0.6 s of remaining time
    assert g.raw(np.array([0.6]), 10.0)[0] == pytest.approx(1 - 0.5 / (0.6 + 9.4))


def test_cost_of_transport_divides_by_mass_and_distance(tiny):
    text = scenario_text(measure="EffortMeasure { measure_type = Constant use_cost_of_transport = 1 }")
    comp = load_scenario(tiny(text)).optimizer.children[0].children[1]
    params = np.array([[[1000, 0.1, 0.2, 0, 10, 0.01]] * 4], dtype=float)  # one simulation's muscle table
    e = EffortRT(comp, 1, inputs(0.0, 0.0, 1.0, (1, 1), (0, 0), 4), params, ["a", "b", "c", "d"], 70.0)
    run = np.array([True])
    for t in (0.1, 0.2, 0.3):
        e.update(inputs(t, 0.0, 1.0, (1, 1), (0, 0), 4), run)
    e.finish(inputs(0.3, 2.5, 1.0, (1, 1), (0, 0), 4), np.array([True]))
    # effort = body mass (Constant); integral over [0.1, 0.3] = 70 * 0.2; distance 2.5 m
    assert e.raw(np.array([0.3]), 1.0)[0] == pytest.approx(70 * 0.2 / (70 * 2.5))


def measure_comp(tiny, text):
    return load_scenario(tiny(scenario_text(measure=text))).optimizer.children[0].children[1]


def test_muscle_measure_penalises_activation_and_normalised_force(tiny):
    comp = measure_comp(tiny, "MuscleMeasure { muscle = soleus_r activation { max = 0.5 abs_penalty = 1 } "
                              "force { max = 0.2 abs_penalty = 10 mode = highest } }")
    assert default_name(comp) == "soleus_r"
    muscles = ["soleus_r", "tib_ant_r", "soleus_l", "tib_ant_l"]
    params = np.zeros((1, 4, 8))  # one simulation's muscle table: FMAX, LOPT, ... (scone_py.model.muscles)
    params[0, 0, mus.FMAX] = 3549.0
    m = MuscleRT(comp, 1, muscles, params)
    run = np.array([True])
    for t, a, f in ((0.1, 0.4, 0.0), (0.2, 0.7, 709.8), (0.3, 0.7, 354.9)):
        x = inputs(t, 0, 1, (1, 0), (0, 0), nmus=4)
        x.activation[0, 0] = a
        x.muscle_out[0, 0, mus.OUT_TENDON_FORCE] = f
        m.update(x, run)
    # activation (average): penalties 0, 0.2, 0.2 -> trapezoid (0.1*0.1 + 0.1*0.2) / 0.2 = 0.15
    # force (highest): 709.8 N = 0.2 Fmax -> 0; so raw = 0.15
    assert m.raw(np.array([0.3]), 1.0)[0] == pytest.approx(0.15)
    x = inputs(0.4, 0, 1, (1, 0), (0, 0), nmus=4)
    x.muscle_out[0, 0, mus.OUT_TENDON_FORCE] = 0.3 * 3549.0  # 0.1 above the max -> 10 * 0.1 = 1
    m.update(x, run)
    # activation is 0 again at t = 0.4: trapezoids over [0.1, 0.4]
    act = (0.5 * (0 + 0.2) * 0.1 + 0.5 * (0.2 + 0.2) * 0.1 + 0.5 * (0.2 + 0.0) * 0.1) / 0.3
    assert m.raw(np.array([0.4]), 1.0)[0] == pytest.approx(act + 1.0)


def test_balance_measure_terminates_on_a_com_drop_and_scores_the_remaining_time(tiny):
    comp = measure_comp(tiny, "BalanceMeasure { termination_height = 0.8 }")
    b = BalanceRT(comp, 2, Inputs(0.0, np.array([[0, 1.0, 0], [0, 1.0, 0]]), *([None] * 9)))
    run = np.array([True, True])
    x = Inputs(2.5, np.array([[0, 0.9, 0], [0, 0.75, 0]]), *([None] * 9))
    assert b.update(x, run).tolist() == [False, True]
    assert b.raw(np.array([10.0, 2.5]), 10.0).tolist() == pytest.approx([0.0, 0.75])

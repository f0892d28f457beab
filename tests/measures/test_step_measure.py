"""StepMeasure (SCONE's StepMeasure.cpp and GaitCycle.cpp): gait cycles from vertical GRF and centre of pressure."""
from __future__ import annotations

import shutil

import numpy as np
import pytest

from scone_py.measures.base import sample_penalty
from scone_py.measures.gait import extract_gait_cycles
from tests.conftest import REPO


def walking(stride=1.0, stance=0.6, stride_length=1.2, duration=6.0, dt=0.005, bump_at=None):
    """Two legs in antiphase; the centre of pressure sits at the foot, which moves one stride per swing."""
    t = np.arange(0, duration, dt)
    grf = np.zeros((t.size, 2))
    cop = np.zeros((t.size, 2, 3))
    for leg, phase in ((0, 0.0), (1, 0.5)):
        cyc = (t / stride + phase) % 1.0
        grf[:, leg] = np.where(cyc < stance, 1.0, 0.0)
        n_stride = np.floor(t / stride + phase)
        cop[:, leg, 0] = n_stride * stride_length
    if bump_at is not None:  # a 50 ms touch of leg 0 in mid swing
        grf[(t >= bump_at) & (t < bump_at + 0.05), 0] = 0.5
    return t, grf, cop


def test_cycles_of_a_regular_gait_have_the_stride_length_and_duration():
    t, grf, cop = walking()
    cycles = extract_gait_cycles(t, grf, cop, threshold=0.01, min_stance=0.2)
    # leg 0 starts loaded: its first cycle starts at the first touch-down after a flight (t = 1.0)
    assert cycles[0].begin == pytest.approx(0.5) and cycles[0].leg == 1
    assert [c.begin for c in cycles] == sorted(c.begin for c in cycles)
    for c in cycles:
        assert c.duration() == pytest.approx(1.0, abs=0.006)
        assert c.length() == pytest.approx(1.2)
        assert c.velocity() == pytest.approx(1.2, rel=0.01)
        assert c.swing - c.begin == pytest.approx(0.6, abs=0.006)


def test_stride_width_is_the_other_foots_distance_from_the_strides_line():
    """GaitCycle::width: the other leg's latest earlier touch-down's distance from the line through this stride's
    two touch-downs. Feet 0.2 m apart sideways (z = -0.1 and +0.1): every cycle that has an opposite has width 0.2;
    SCONE's search never reaches the first cycle (its loop stops at j > 0), so the second cycle has none (zero
    position, distance from the origin to its line)."""
    t, grf, cop = walking()
    cop[:, 0, 2], cop[:, 1, 2] = -0.1, 0.1
    cycles = extract_gait_cycles(t, grf, cop, threshold=0.01, min_stance=0.2)
    assert len(cycles) >= 8
    assert cycles[1].opposite_end_pos.tolist() == [0.0, 0.0, 0.0]
    assert cycles[1].width() == pytest.approx(0.1)  # the origin to the line z = -0.1 of leg 0
    for c in cycles[2:]:
        assert c.width() == pytest.approx(0.2)
        assert c.opposite_end_pos[2] == pytest.approx(-0.1 if c.leg == 1 else 0.1)


def test_a_stance_shorter_than_min_stance_extends_the_previous_cycle():
    t, grf, cop = walking(bump_at=2.8)  # leg 0 swings from 2.6 to 3.0 s
    cycles = [c for c in extract_gait_cycles(t, grf, cop, 0.01, 0.2) if c.leg == 0]
    # the cycle starting at 2.0 ends at the bump's touch-down, then the bump (50 ms) is merged: it ends at 3.0
    c = next(c for c in cycles if abs(c.begin - 2.0) < 1e-9)
    assert c.end == pytest.approx(3.0)
    assert not any(abs(c.begin - 2.8) < 1e-6 for c in cycles)


def test_sample_penalties_follow_the_range_penalty_modes():
    rp = {"min": 0.8, "max": 1.3, "abs_penalty": 1.0, "squared_penalty": 0.0, "mode": "average"}
    assert sample_penalty(rp, [1.0, 1.5, 0.5]) == pytest.approx((0 + 0.2 + 0.3) / 3)
    assert sample_penalty(dict(rp, mode="sum"), [1.5, 0.5]) == pytest.approx(0.5)
    assert sample_penalty(dict(rp, mode="highest"), [1.5, 0.5]) == pytest.approx(0.3)
    assert sample_penalty(rp, []) == 0.0


def test_seed_002_objective_runs_on_the_shipped_gait(tmp_path):
    # seed 002's objective (verbatim in scenarios/measures) on the shipped RS2 gait: its stride-duration range
    # (0.2-0.5 s) is exceeded by the gait's ~1.1 s strides, so the StepLength raw result is about stride time - 0.5
    import json

    from scone_py.cli import main

    shutil.copytree(REPO / "scenarios", tmp_path / "scenarios")
    sc = tmp_path / "scenarios" / "gait" / "H0918v3_RS2.scone"
    sc.write_text(sc.read_text().replace("<< ../measures/gait_walk_1ms.scone >>",
                                         "<< ../measures/seed002_equinus_objective.scone >>"))
    par = tmp_path / "scenarios" / "gait" / "init" / "H0918v3_RS2.par"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["evaluate", str(par), "--scenario", str(sc), "--json", "-r", str(tmp_path)]) == 0
    out = json.loads(buf.getvalue())
    step = out["measures"]["CompositeMeasure"]["children"]["StepLength"]
    # independently: scone-py's gait analysis of the same simulation gives the median stride time
    import scone_py
    from scone_py.analysis.gait import gait_parameters

    g = gait_parameters(scone_py.evaluate(sc, par=par).channels)
    expected = max(g["stride_time"] - 0.5, 0.0)  # stride length is inside 0.8-1.3 m for this gait
    assert 0.8 <= g["stride_length"] <= 1.3
    assert step["raw"] == pytest.approx(expected, abs=0.05) and step["weighted"] == pytest.approx(0.1 * step["raw"])

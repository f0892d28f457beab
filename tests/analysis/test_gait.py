"""Spatio-temporal gait parameters from channels, on synthetic signals with known answers."""
from __future__ import annotations

import numpy as np
import pytest

from scone_py.analysis.gait import gait_parameters, heel_strikes


def synthetic(stride=1.2, duty=0.6, speed=1.25, duration=12.0, chatter=False):
    t = np.round(np.arange(0, duration + 1e-9, 0.01), 10)
    ch = {"time": t, "com_x": speed * t}
    for leg, phase in (("leg0_l", 0.0), ("leg1_r", 0.5)):
        cycle = ((t / stride + phase) % 1.0)
        grf = np.where(cycle < duty, 1.0, 0.0)
        if chatter:  # a 30 ms unloaded dip late in every stance, as the toe bounces at push-off
            grf[(cycle > duty - 0.1) & (cycle < duty - 0.1 + 0.03 / stride)] = 0.0
        ch[f"{leg}.grf_norm_y"] = grf
    return ch


def test_stride_cadence_length_duty_factor_of_a_regular_gait():
    g = gait_parameters(synthetic())
    assert g["stride_time"] == pytest.approx(1.2, abs=0.011)
    assert g["cadence"] == pytest.approx(100.0, rel=0.01)  # 2 steps per 1.2 s stride
    assert g["stride_length"] == pytest.approx(1.5, rel=0.01)  # 1.25 m/s * 1.2 s
    assert g["duty_factor"] == pytest.approx(0.6, abs=0.01)
    assert g["strides"] >= 2 * 7


def test_step_width_of_a_3d_recording():
    """Feet placed 0.18 m apart sideways (cop_z -0.09 left, +0.09 right): step width 0.18 m; a planar recording
    (no cop_z) has none."""
    ch = synthetic()
    assert "step_width" not in gait_parameters(ch)
    ch["leg0_l.cop_z"] = np.full(ch["time"].size, -0.09)
    ch["leg1_r.cop_z"] = np.full(ch["time"].size, 0.09)
    assert gait_parameters(ch)["step_width"] == pytest.approx(0.18)


def test_contact_chatter_shorter_than_min_swing_is_not_a_new_step():
    clean, noisy = gait_parameters(synthetic()), gait_parameters(synthetic(chatter=True))
    assert noisy["stride_time"] == pytest.approx(clean["stride_time"], abs=0.011)
    assert noisy["strides"] == clean["strides"]
    t = np.arange(0, 1, 0.01)
    strikes, _ = heel_strikes(t, np.where((t > 0.2) & (t < 0.3), 0.0, 1.0), min_swing=0.05)
    assert strikes.tolist() == pytest.approx([0.3])  # a 0.1 s gap is a swing when min_swing is 0.05 s


def test_no_strides_without_contacts():
    ch = synthetic()
    for k in ch:
        if k.endswith("grf_norm_y"):
            ch[k] = np.zeros_like(ch[k])
    assert gait_parameters(ch) == {"strides": 0}

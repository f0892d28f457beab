"""Seed features on a synthetic recording whose curves are written down here, so each feature is known by hand."""
from __future__ import annotations

import numpy as np
import pytest

from scone_py.analysis.features import side_features

MASS = 100.0  # kg


def recording():
    """Strides of 1 s, stance 0-59 % (toe off at 60 %), the legs half a stride apart; right-leg curves over the
    stride phase p in [0, 1):
    ankle angle 10 sin(2 pi p) deg; ankle moment -100 sin(pi p / 0.6) N m in stance (0 in swing), of which the device
    gives a fifth; knee flexion 10 + 10 sin(2 pi p) deg (knee_angle is minus the flexion); knee moment
    -40 exp(-((p - 0.42) / 0.03)^2) N m; vertical GRF rising at 10 BW/s from initial contact to 1 BW."""
    t = np.round(np.arange(0, 12.0001, 0.01), 10)
    ch = {"time": t, "com_x": 1.2 * t}
    for leg, shift in (("leg0_l", 0.5), ("leg1_r", 0.0)):
        p = np.round((t + shift) % 1.0, 6)
        stance = p < 0.595
        ch[f"{leg}.grf_norm_y"] = np.where(stance, np.minimum(1.0, 10.0 * (p + 0.01)), 0.0)
    p = np.round(t % 1.0, 6)
    stance = p < 0.595
    rad = np.pi / 180
    ch["ankle_angle_r"] = 10 * rad * np.sin(2 * np.pi * p)
    ch["ankle_angle_r_u"] = 10 * rad * 2 * np.pi * np.cos(2 * np.pi * p)
    moment = np.where(stance, -100 * np.sin(np.pi * p / 0.6), 0.0)
    ch["ankle_angle_r.id_moment"] = moment
    ch["ankle_angle_r.device_moment"] = 0.2 * moment
    ch["ankle_angle_r.id_power"] = moment * ch["ankle_angle_r_u"]
    ch["knee_angle_r"] = -rad * (10 + 10 * np.sin(2 * np.pi * p))
    ch["knee_angle_r.id_moment"] = -40 * np.exp(-((p - 0.42) / 0.03) ** 2)
    return ch


def test_features_of_the_synthetic_right_leg():
    f = side_features(recording(), "leg1_r", MASS)
    assert f["stance_percent"] == pytest.approx(60.0)
    assert f["peak_ankle_dorsiflexion"] == pytest.approx(10.0, rel=1e-6)  # sin peaks at p = 0.25
    assert f["peak_ankle_moment"] == pytest.approx(1.0, rel=2e-3)  # 100 N m / 100 kg at p = 0.3
    assert f["peak_biological_ankle_moment"] == pytest.approx(0.8, rel=2e-3)
    assert f["peak_afo_ankle_moment"] == pytest.approx(0.2, rel=2e-3)
    # power = M omega: the ankle plantarflexes (omega < 0) while the moment is negative from p = 0.25 to 0.6
    p = np.linspace(0, 1, 101)
    power = np.where(p < 0.595, -100 * np.sin(np.pi * p / 0.6), 0) * (10 * np.pi / 180 * 2 * np.pi
                                                                      * np.cos(2 * np.pi * p))
    assert f["peak_ankle_power"] == pytest.approx(power.max() / MASS, rel=1e-6)
    assert f["peak_afo_ankle_power"] == pytest.approx(0.2 * power.max() / MASS, rel=1e-6)
    assert f["peak_biological_ankle_power"] == pytest.approx(0.8 * power.max() / MASS, rel=1e-6)
    # knee flexion 10 + 10 sin(2 pi p): least in stance at toe off, p = 0.6 (4.12 deg); most in the first half of
    # stance at p = 0.25 (20 deg)
    assert f["peak_knee_extension_stance"] == pytest.approx(10 + 10 * np.sin(1.2 * np.pi), rel=1e-6)
    assert f["peak_knee_flexion_stance"] == pytest.approx(20.0, rel=1e-6)
    assert f["peak_knee_flexion_moment_35_50"] == pytest.approx(0.4, rel=1e-3)  # 40 N m at p = 0.42
    assert f["loading_rate"] == pytest.approx(10.0, rel=1e-6)  # BW/s


def test_without_a_device_the_afo_features_are_zero_and_biological_equals_total():
    ch = recording()
    del ch["ankle_angle_r.device_moment"]
    f = side_features(ch, "leg1_r", MASS)
    assert f["peak_afo_ankle_moment"] == 0.0
    assert f["peak_biological_ankle_moment"] == f["peak_ankle_moment"]


def test_knee_flexion_moment_in_stance_and_in_the_35_50_window():
    """Seed 001's peak internal knee flexion moment in stance looks over the whole stance (0-60 % here); seed 004's
    external knee extension moment only at 35-50 %: a 40 N m peak at 20 % of the cycle is the first, not the
    second."""
    ch = recording()
    p = np.round(ch["time"] % 1.0, 6)
    ch["knee_angle_r.id_moment"] = -40 * np.exp(-((p - 0.2) / 0.03) ** 2)
    f = side_features(ch, "leg1_r", MASS)
    assert f["peak_knee_flexion_moment_stance"] == pytest.approx(0.4, rel=1e-3)
    assert f["peak_knee_flexion_moment_35_50"] < 1e-3
    ch["knee_angle_r.id_moment"] = -40 * np.exp(-((p - 0.8) / 0.03) ** 2)  # in swing: not in stance
    assert side_features(ch, "leg1_r", MASS)["peak_knee_flexion_moment_stance"] < 1e-3


def test_a_recording_of_one_sample_has_no_features_and_no_error():
    """A simulation that ended at its first sample (a sweep level whose gait falls at once): every feature that needs
    a stride or a rate is None, not an error."""
    one = {k: np.asarray(v)[:1] for k, v in recording().items()}
    out = side_features(one, "leg1_r", MASS)
    assert out["loading_rate"] is None and out["stance_percent"] is None
    assert "peak_knee_extension_stance" not in out

"""Device channels of an evaluate run: the recorded moment obeys the device law at every recorded frame."""
from __future__ import annotations

import math

import numpy as np
import pytest

import scone_py
from tests.devices.conftest import PAR
from tests.devices.test_laws import TABLE_1, coordinate_limit_force, eq1

DEVICES = """LinearAfo { stiffness = 3 lower_limit = -4.5 upper_limit = 2 damping = 0.001 transition = 0.01 }
ViscoelasticAfo { name = pp side = right size = L }
ExponentialAfo { name = neg side = left preset = AFO1 }
RangeOfMotionLimit { side = left min = -15 max = 5 stiffness = 2 damping = 0.2 transition = 0.5 }"""


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    from tests.devices.conftest import scenario_with

    f = scenario_with(tmp_path_factory.mktemp("afo"), DEVICES, duration=1.5)
    return scone_py.evaluate(f, par=PAR)


def viscoelastic(theta, w, size):
    """Eq. 1 beyond +-5 deg/s; inside, the documented blend: stiffness linear in w between its values at -5 and
    +5 deg/s, damping term of the side of w at 5 deg/s scaled by |w| / 5."""
    neg, pos = TABLE_1[size]
    if w <= -5:
        return -eq1(theta, w, *neg)
    if w >= 5:
        return -eq1(theta, w, *pos)
    k = lambda a, b: -a * math.log(5.0) - b
    t = (w + 5.0) / 10.0
    a, b, c, d = neg if w < 0 else pos
    return -(((1 - t) * k(*neg[:2]) + t * k(*pos[:2])) * theta + c * 5.0 ** d * abs(w) / 5.0)


def test_moment_channels_follow_the_device_laws_at_every_frame(run):
    ch = run.channels
    assert run.sim_time == pytest.approx(1.5)
    deg = 180 / math.pi
    checked = 0
    for side in ("l", "r"):
        q, qd = ch[f"ankle_angle_{side}"] * deg, ch[f"ankle_angle_{side}_u"] * deg
        laws = {f"afo_{side}": lambda a, w: coordinate_limit_force(a, w, 2.0, 3.0, -4.5, 3.0, 0.001, 0.01)}
        if side == "r":
            laws["pp_r"] = lambda a, w: viscoelastic(a, w, "L")
        else:
            laws["neg_l"] = lambda a, w: 2.465 * math.exp(0.079 * (a + 14.045))
            laws["rom_limit_l"] = lambda a, w: coordinate_limit_force(a, w, 5.0, 2.0, -15.0, 2.0, 0.2, 0.5)
        for name, law in laws.items():
            moment = ch[f"{name}.moment"]
            for k in range(moment.size):
                expected = law(q[k], qd[k])
                assert abs(moment[k] - expected) <= 1e-6 + 1e-6 * abs(expected), (name, k)
                checked += 1
            # power is moment times angular velocity
            assert np.allclose(ch[f"{name}.power"], moment * ch[f"ankle_angle_{side}_u"], rtol=1e-12, atol=1e-12)
    # the exponential AFO is conservative: its work is minus the change of its potential, (c1 / c2) exp(...) in
    # N m per degree times the degrees-to-radians factor
    theta = ch["ankle_angle_l"] * deg
    potential_drop = 2.465 / 0.079 * (np.exp(0.079 * (theta + 14.045)) - np.exp(0.079 * (theta[0] + 14.045))) / deg
    assert np.abs(potential_drop).max() > 0.5
    assert np.abs(ch["neg_l.work"] - potential_drop).max() < 1e-4
    # the viscoelastic AFO dissipates: over the run it takes energy out of the walk
    assert ch["pp_r.work"][-1] < 0
    assert checked > 400
    assert np.any(np.abs(ch["ankle_angle_r_u"] * deg) < 5)  # frames inside the blend band were checked too
    # the devices act: the linear AFO's moment is non-zero somewhere, and zero inside its neutral range
    afo = ch["afo_r.moment"]
    inside = (ch["ankle_angle_r"] * deg > -4.4) & (ch["ankle_angle_r"] * deg < 1.9)
    assert np.abs(afo).max() > 1.0 and np.all(afo[inside] == 0.0)


def test_limit_torque_channels_exclude_the_devices(run):
    """The knee's limit-torque channel holds the knee ligament only; devices have their own channels."""
    ch = run.channels
    assert "ankle_angle_r.limit_torque" not in ch and "knee_angle_r.limit_torque" in ch


def test_the_sto_of_evaluate_has_the_device_channels(tmp_path):
    from scone_py.analysis.storage import read_sto
    from scone_py.cli import main
    from tests.devices.conftest import scenario_with

    f = scenario_with(tmp_path, "LinearAfo { stiffness = 3 lower_limit = -4.5 upper_limit = 2 }", duration=0.3)
    assert main(["evaluate", str(PAR), "--scenario", str(f), "-r", str(tmp_path / "out")]) == 0
    data = read_sto(tmp_path / "out" / (PAR.name + ".sto"))
    data = data if isinstance(data, dict) else data.channels
    for side in "lr":
        for c in ("moment", "power", "work"):
            assert f"afo_{side}.{c}" in data
        q = data[f"ankle_angle_{side}"] * 180 / math.pi
        qd = data[f"ankle_angle_{side}_u"] * 180 / math.pi
        expected = np.array([coordinate_limit_force(a, w, 2.0, 3.0, -4.5, 3.0, 0.001, 0.01) for a, w in zip(q, qd)])
        assert np.allclose(data[f"afo_{side}.moment"], expected, rtol=1e-6, atol=1e-5)  # 8 significant digits

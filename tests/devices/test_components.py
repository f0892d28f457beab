"""Device blocks in a scenario: parameters, located errors, and the segment masses and inertias they change."""
from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

import scone_py
from scone_py.core.errors import SconeError
from scone_py.plant.compile import compile_model
from scone_py.scenario.load import load_scenario


def model_of(path, overrides=None):
    return compile_model(load_scenario(path, overrides=overrides).model)[0]


def test_device_properties_are_optimisation_parameters_named_after_the_device(write_scenario):
    f = write_scenario("LinearAfo { stiffness = 4~0.5<0,7> lower_limit = -4.5 upper_limit = 2 }\n"
                       "ExponentialAfo { name = neg symmetric = 0 c1 = 2~0.1<0,5> c2 = 0.08 }")
    names = [p["name"] for p in scone_py.parameters(scone_py.load(f))]
    assert "afo.stiffness" in names and "neg_l.c1" in names and "neg_r.c1" in names
    # after the initial-state offsets, before the controller's parameters
    assert names.index("afo.stiffness") == 7 and names.index("neg_l.c1") == 8
    ev = scone_py.evaluate(scone_py.load(f, ["CmaOptimizer.SimulationObjective.max_duration=0.05"]),
                           values={"afo.stiffness": 6.5})
    assert ev.error is None


BAD = [
    ("LinearAfo { side = middle }", "'side' must be one of left, right, both", "side"),
    ("LinearAfo { dof = ankel_angle }", "no coordinate 'ankel_angle_l'", "dof"),
    ("AddedMass { body = tibai mass = 0.2 }", "no body 'tibai_l'", "body"),
    ("LinearAfo { transition = -0.01 }", "transition must be positive", "transition"),
    ("LinearAfo { lower_limit = 5 upper_limit = 2 }", "lower_limit (5 deg) is above upper_limit", "lower_limit"),
    ("AddedMass { body = tibia mass = -1 }", "mass must be positive", "mass"),
    ("PointToPointAfo { muscle = solues preset = thesis }", "no muscle 'solues_l'", "muscle"),
    ("ExponentialAfo { c2 = 0.1 }", "needs 'c1' or a preset", "ExponentialAfo"),
    ("ViscoelasticAfo { size = XL }", "'size' must be one of", "size"),
    ("LinearAfo { stiffnes = 3 }", "unknown key 'stiffnes' in LinearAfo", "stiffnes"),
    ("AddedMass { body = tibia mass = 0.5~0.1<0,1> }", "'mass' cannot be optimised: every simulation", "mass"),
    ("mass_scale = 1.1~0.1<1,2>", "'mass_scale' cannot be optimised: every simulation", "mass_scale"),
]


@pytest.mark.parametrize("block,message,key", BAD)
def test_bad_device_input_is_a_located_error(write_scenario, block, message, key):
    f = write_scenario(block)
    with pytest.raises(SconeError) as e:
        scone_py.load(f)
    assert message in e.value.message
    lines = f.read_text().splitlines()
    loc = e.value.loc
    assert loc is not None and Path(loc.file).name == f.name
    line = lines[loc.line - 1]
    # the location is the key, or the value given to it
    assert line[loc.column - 1:].startswith(key) or line[:loc.column - 1].rstrip().endswith(f"{key} ="), (line, loc)


def test_bad_device_input_through_the_command_line_has_no_traceback(write_scenario, capsys):
    from scone_py.cli import main

    f = write_scenario("LinearAfo { side = middle }")
    assert main(["check", str(f)]) == 2
    err = capsys.readouterr().err
    assert f"{f.name}:" in err and "Traceback" not in err


def test_added_masses_merge_into_the_segments_by_the_parallel_axis_theorem(write_scenario):
    """Seed 001/003: 0.2 kg calf casing on the tibia, 0.5 kg footplate and shoe on the calcaneus; here the casing
    sits 0.1 m below the tibia's centre of mass with its own inertia."""
    base = model_of(write_scenario("", name="bare.scone")).mj
    f = write_scenario("AddedMass { body = tibia mass = 0.2 position = [0 -0.2867 0] inertia = [0.001 0.0002 0.001] }"
                       "\nAddedMass { body = calcn side = right mass = 0.5 }")
    m = model_of(f).mj
    tib, cal_r, cal_l = (mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in ("tibia_r", "calcn_r", "calcn_l"))
    # tibia: 3.7075 kg at y = -0.1867 with diag inertia (0.0504, 0.0051, 0.0511) in H0918v3
    M = 3.7075 + 0.2
    y = (3.7075 * -0.1867 + 0.2 * -0.2867) / M
    d1, d2 = -0.1867 - y, -0.2867 - y
    assert m.body_mass[tib] == pytest.approx(M) and m.body_ipos[tib] == pytest.approx([0, y, 0])
    expected = [0.0504 + 3.7075 * d1 ** 2 + 0.001 + 0.2 * d2 ** 2, 0.0051 + 0.0002,
                0.0511 + 3.7075 * d1 ** 2 + 0.001 + 0.2 * d2 ** 2]
    assert m.body_inertia[tib] == pytest.approx(expected, rel=1e-12)
    assert m.body_iquat[tib] == pytest.approx([1, 0, 0, 0])
    # calcaneus, right only, part at its centre of mass: mass adds, centre and inertia stay
    assert m.body_mass[cal_r] == pytest.approx(1.25 + 0.5) and m.body_mass[cal_l] == pytest.approx(1.25)
    assert m.body_ipos[cal_r] == pytest.approx(base.body_ipos[cal_r])
    assert m.body_inertia[cal_r] == pytest.approx(base.body_inertia[cal_r])
    # whole-body quantities follow
    assert m.body_subtreemass[0] == pytest.approx(base.body_subtreemass[0] + 0.2 * 2 + 0.5)


def test_an_off_axis_part_gives_a_rotated_principal_frame():
    from scone_py.devices.compile import merged_inertia

    mass, com, inertia, quat = merged_inertia(1.0, [0, 0, 0], [0.01, 0.01, 0.01], [1, 0, 0, 0], 1.0, [0.1, 0.1, 0],
                                              [0, 0, 0])
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, quat)
    R = R.reshape(3, 3)
    I = R @ np.diag(inertia) @ R.T
    # by hand about the new centre (0.05, 0.05, 0): each mass at distance (+-0.05, +-0.05)
    d = np.array([0.05, 0.05, 0.0])
    by_hand = 0.01 * np.eye(3) + 2 * (d @ d * np.eye(3) - np.outer(d, d))
    assert mass == 2.0 and com == pytest.approx([0.05, 0.05, 0]) and I == pytest.approx(by_hand, abs=1e-15)


def test_mass_scale_scales_every_segment(write_scenario):
    """Seed 004's body-mass conditions (+10 %, +30 %)."""
    base = model_of(write_scenario("", name="bare.scone")).mj
    f = write_scenario("")
    for factor in (1.1, 1.3):
        m = model_of(f, [f"CmaOptimizer.SimulationObjective.ModelMuJoCo.mass_scale={factor}"]).mj
        assert np.allclose(m.body_mass, base.body_mass * factor, rtol=1e-15)
        assert np.allclose(m.body_inertia, base.body_inertia * factor, rtol=1e-15)
        assert np.array_equal(m.body_ipos, base.body_ipos)
        assert sum(m.body_mass) == pytest.approx(sum(base.body_mass) * factor)


def test_device_curve_command_writes_csv(write_scenario, tmp_path):
    from scone_py.cli import main

    f = write_scenario("ExponentialAfo { side = right preset = AFO3 }")
    out = tmp_path / "curve.csv"
    assert main(["device-curve", str(f), "--angles=-10:10:10", "--velocities", "0,30", "-o", str(out)]) == 0
    rows = out.read_text().splitlines()
    assert rows[0] == "device,angle_deg,velocity_deg_s,moment_Nm,force_N" and len(rows) == 1 + 3 * 2
    device, angle, vel, moment, _ = rows[-1].split(",")
    assert device == "afo_r" and float(angle) == 10 and float(vel) == 30
    assert float(moment) == pytest.approx(7.351 * np.exp(0.089 * (10 - 6.617)), rel=1e-9)


def test_vector_properties_of_devices_count_as_read(write_scenario):
    """A position written as an array is used: no 'unused property' warnings."""
    f = write_scenario("AddedMass { body = tibia side = right mass = 0.5 position = [0 -0.35 0] }\n"
                       "PointToPointAfo { side = right a = 1 b = 1 length = distance body1 = tibia point1 = [0 -0.1 0] "
                       "body2 = calcn point2 = [0.1 0 0] }")
    sc = scone_py.load(f)
    assert [w for w in sc.warnings if "unused" in str(w)] == []
    ev = scone_py.evaluate(scone_py.load(f, ["CmaOptimizer.SimulationObjective.max_duration=0.05"]))
    # tension e^d with d the distance between the two explicit points (about 0.4 m on the shank and heel)
    assert ev.error is None and np.all((ev.channels["afo_r.force"] > 1.2) & (ev.channels["afo_r.force"] < 1.8))

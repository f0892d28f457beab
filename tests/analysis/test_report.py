"""scone-py analyze: norm files, curve comparison, and the shipped gait against SCONE Studio's norms."""
from __future__ import annotations

import json

import numpy as np
import pytest

from scone_py.analysis.norms import read_norms
from scone_py.analysis.report import compare
from scone_py.cli import main
from scone_py.core.errors import SconeError
from tests.conftest import REPO, SHARED

NORMS = SHARED / "scone" / "gaitanalysis" / "default.zml"


@pytest.fixture
def norms():
    if not NORMS.is_file():
        pytest.skip(f"SCONE Studio's norms not found at {NORMS}")
    return read_norms(NORMS)


def test_scone_studio_norms_are_read_with_their_offsets_and_factors(norms):
    assert [n.title for n in norms] == ["Pelvic tilt", "Hip angle", "Knee angle", "Ankle angle", "GRF"]
    assert all(n.mean.shape == (101,) for n in norms)
    ankle = norms[3]
    assert ankle.mean[0] == pytest.approx(-22.3 + 20)  # norm_offset = 20 is added
    assert norms[2].multiply == pytest.approx(-57.3) and norms[2].left_channel == "knee_angle_l"
    assert norms[4].right_channel == "leg1_r.grf_norm_y"


def test_compare_gives_zero_error_for_the_norm_and_one_sd_for_a_shift_of_one_sd():
    x = np.linspace(0, 2 * np.pi, 101)
    mean = np.sin(x)
    same = compare(mean, mean, mean - 0.2, mean + 0.2)
    assert same["rmse"] == 0 and same["correlation"] == pytest.approx(1.0)
    shifted = compare(mean + 0.2, mean, mean - 0.2, mean + 0.2)
    assert shifted["rmse_sd"] == pytest.approx(1.0) and shifted["correlation"] == pytest.approx(1.0)
    assert compare(-mean, mean, mean - 1, mean + 1)["correlation"] == pytest.approx(-1.0)


def test_a_missing_norms_file_is_a_clear_error(tmp_path):
    with pytest.raises(SconeError, match="norms file"):
        read_norms(tmp_path / "none.zml")


def test_the_shipped_gait_follows_the_norms_and_is_plotted(norms, tmp_path, capsys):
    par = REPO / "scenarios" / "gait" / "init" / "H0918v3_RS2.par"
    scenario = REPO / "scenarios" / "gait" / "H0918v3_RS2.scone"
    assert main(["analyze", str(par), "--scenario", str(scenario), "--norms", str(NORMS), "--plots",
                 str(tmp_path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    curves = out["curves"]
    # measured 2026-12-17: knee r 0.99, hip r 0.95, ankle r 0.94, GRF r 0.92 (its heel-strike peak is early)
    assert curves["Knee angle"]["correlation"] > 0.93 and curves["GRF"]["correlation"] > 0.8
    assert curves["Hip angle"]["correlation"] > 0.8 and curves["Ankle angle"]["correlation"] > 0.6
    png = tmp_path / "H0918v3_RS2.par.gait.png"
    assert str(png) in out["plots"] and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_analyze_reads_a_storage_file_as_well(tmp_path, capsys):
    par = REPO / "scenarios" / "gait" / "init" / "H0918v3_RS2.par"
    scenario = REPO / "scenarios" / "gait" / "H0918v3_RS2.scone"
    assert main(["evaluate", str(par), "--scenario", str(scenario), "-r", str(tmp_path)]) == 0
    capsys.readouterr()
    assert main(["analyze", str(tmp_path / "H0918v3_RS2.par.sto"), "--json"]) == 0
    g = json.loads(capsys.readouterr().out)["gait"]
    assert g["strides"] >= 20 and 1.0 <= g["speed"] <= 1.2  # 1.12 m/s (2026-12-17), the objective's floor is 1


def test_device_moment_power_and_work_per_stride():
    """analyze() reports each device over the strides of its side's leg: the seed 000 M orthosis on the right ankle
    of the shipped gait absorbs energy every stride (a viscoelastic, dissipating device)."""
    import scone_py
    from scone_py.analysis.gait import strides
    from scone_py.analysis.report import analyze
    from tests.conftest import REPO

    sc = scone_py.load(REPO / "scenarios" / "studies" / "viscoelastic_afo" / "afo.scone",
                       ["CmaOptimizer.SimulationObjective.max_duration=6"])
    ch = scone_py.evaluate(sc, par=REPO / "scenarios" / "gait" / "init" / "H0918v3_RS2.par").channels
    d = analyze(ch)["devices"]["afo_r"]
    leg = [k.split(".")[0] for k in ch if k.endswith("_r.grf_norm_y")][0]
    cycles = strides(ch, leg)
    t, p = ch["time"], ch["afo_r.power"]
    negative = [np.trapezoid(np.minimum(p[a:b + 1], 0), t[a:b + 1]) for a, b in cycles]
    assert d["strides"] == len(cycles) >= 2
    assert d["negative_work"] == pytest.approx(np.median(negative)) and d["negative_work"] < -1.0
    assert 0 <= d["positive_work"] < 0.1 * -d["negative_work"]
    assert len(d["moment"]) == 101 and abs(d["peak_moment"]) > 2.0

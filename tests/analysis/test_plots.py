"""Figures: each PNG is written, and its axes carry units and a legend (checked on the figure before it is saved)."""
from __future__ import annotations

import numpy as np
import pytest

from scone_py.analysis import plots
from scone_py.analysis.norms import load_norms, read_csv_norms
from scone_py.core.errors import SconeError

pytest.importorskip("matplotlib")

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def figures(monkeypatch):
    """Every figure saved by scone_py.analysis.plots, with its axes, still open for inspection."""
    saved = []
    real = plots.save

    def keep(fig, path):
        saved.append([(ax.get_xlabel(), ax.get_ylabel(), ax.get_legend() is not None) for ax in fig.axes])
        return real(fig, path)

    monkeypatch.setattr(plots, "save", keep)
    return saved


#: axis labels of dimensionless quantities
DIMENSIONLESS = {"generation", "fitness (best; dotted: median)", "muscle", "model"}


def assert_labelled(axes):
    for x, y, _ in axes:
        for label in (x, y):
            assert label in DIMENSIONLESS or ("(" in label and label.endswith(")")), label  # a unit in brackets
    assert any(legend for _, _, legend in axes)


def test_sweep_trend_and_history_figures(tmp_path, figures):
    x = np.array([1, 2, 3, 1, 2, 3.0])
    y = (x - 2.1) ** 2 + 3
    fit = {"degree": 2, "coefficients": np.polyfit(x, y, 2).tolist(), "r2": 1.0, "optimum": 2.1}
    out = plots.sweep_trends(x, y, tmp_path / "trend.png", "stiffness (N m/deg)", "cost of transport (J/(kg m))",
                             fit, np.array([1, 1, 1, 2, 2, 2]))
    assert out.read_bytes()[:8] == PNG
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "history.txt").write_text("generation\tbest_fitness\tmedian_fitness\n0\t3\t4\n1\t2\t3.5\n")
    assert plots.optimization_history([tmp_path / "run"], tmp_path / "h.png").read_bytes()[:8] == PNG
    assert len(figures) == 2
    for axes in figures:
        assert_labelled(axes)


def test_fit_panels_and_paired_bars(tmp_path, figures):
    """Seed 004's Figure 2 (a quantity per panel with its cubic fit, its target and where the fit reaches it) and
    Figures 3 and 4 (the paper's value and scone-py's per model; a missing value draws no bar)."""
    x = np.linspace(0, 8.7, 11)
    panels = [{"x": x, "y": 5 + 0.02 * (x - 4) ** 2, "ylabel": "energy cost (J/(kg m))",
               "coefficients": np.polyfit(x, 5 + 0.02 * (x - 4) ** 2, 3), "r2": 1.0, "at": 4.0},
              {"x": x, "y": 25 - 2 * x, "ylabel": "max ankle angle (deg)", "target": 17.2, "at": 3.9}]
    out = plots.fit_panels(panels, tmp_path / "fig2.png", "AFO stiffness (N m/deg)", "80 %")
    assert out.read_bytes()[:8] == PNG
    out = plots.paired_bars(["40 %", "80 %"], {"paper": [2.4, 3.8], "scone-py": [None, 4.1]}, tmp_path / "fig3.png",
                            "optimal stiffness (N m/deg)")
    assert out.read_bytes()[:8] == PNG
    assert [len(axes) for axes in figures] == [2, 1]
    for axes in figures:
        assert_labelled(axes)
    assert all(legend for _, _, legend in figures[0])


def test_csv_norms_are_read_and_resampled_to_every_percent(tmp_path):
    f = tmp_path / "norms.csv"
    f.write_text("percent,ankle_angle_{side}*57.2958 mean,ankle_angle_{side}*57.2958 sd,"
                 "leg*_{side}.grf_norm_y mean,leg*_{side}.grf_norm_y sd\n"
                 "0,0,2,0,0.1\n50,10,4,1,0.1\n100,0,2,0,0.1\n")
    ankle, grf = load_norms(f)
    assert (ankle.left_channel, ankle.right_channel, ankle.multiply) == ("ankle_angle_l", "ankle_angle_r", 57.2958)
    assert ankle.mean[25] == pytest.approx(5.0) and ankle.high[25] - ankle.mean[25] == pytest.approx(3.0)
    assert grf.right_channel == "leg*_r.grf_norm_y" and grf.multiply == 1.0


@pytest.mark.parametrize("text, message", [
    ("pct,a mean,a sd\n0,1,1\n", "first column"),
    ("percent,a mean\n0,1\n100,1\n", "no 'a sd'"),
    ("percent,a mean,a sd\n0,1,x\n100,1,1\n", "not a number"),
])
def test_malformed_csv_norms_are_clear_errors(tmp_path, text, message):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(SconeError, match=message):
        read_csv_norms(f)


def test_analysis_figures_of_a_gait_with_an_afo(tmp_path, figures, capsys):
    """scone-py analyze --plots on seed 001/003's AFO gait: joint curves with the norm bands, muscle energy per
    phase, and the AFO's moment-angle loops with the static device-curve lines."""
    import json

    from scone_py.cli import main
    from tests.conftest import REPO, SHARED

    study = REPO / "scenarios" / "studies" / "afo_stiffness_pf_weakness"
    scenario, par = study / "previous" / "pf_weakness_afo_v1.scone", study / "previous" / "pf_weakness_afo_v1.par"
    curve = tmp_path / "afo.csv"
    assert main(["device-curve", str(scenario), "--device", "afo_r", "--velocities", "0", "-o", str(curve)]) == 0
    args = ["analyze", str(par), "--scenario", str(scenario), "--plots", str(tmp_path), "--device-curve",
            str(curve), "--json", "CmaOptimizer.SimulationObjective.max_duration=6"]
    norms = SHARED / "scone" / "gaitanalysis" / "default.zml"
    if norms.is_file():
        args += ["--norms", str(norms)]
    capsys.readouterr()
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    names = sorted(p.rsplit(".", 2)[-2] for p in out["plots"])
    assert {"joints", "muscle_energy", "devices"} <= set(names)
    for p in out["plots"]:
        assert open(p, "rb").read(8) == PNG
    for axes in figures:
        assert_labelled(axes)
    assert out["features"]["r"]["peak_afo_ankle_moment"] > 0.0  # the AFO resists dorsiflexion in stance

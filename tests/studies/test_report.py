"""scone_py.studies.report: a chained sweep's rows per round, the seeds' spread (001 Figure 3.12) and fits over a
sub-range of the swept values (001 fits the ankle moment and power over 1-7 N m/deg)."""
from __future__ import annotations

import json
import math

import pytest

from scone_py.analysis.fits import fit_rows
from scone_py.studies import report
from scone_py.studies.report import read_rows_csv, round_rows, seed_spread, write_rows_csv
from scone_py.studies.sweep import load_spec, run_sweep
from tests.conftest import write
from tests.studies.test_sweep import TINY


def rows_of(table):
    """(stiffness, seed, round, fitness, cot) tuples as dict rows."""
    return [{"stiffness": s, "seed": k, "round": r, "fitness": f, "cost_of_transport": c}
            for s, k, r, f, c in table]


def test_seed_spread_is_mean_sd_min_per_value_and_round():
    rows = rows_of([(0, 1, 1, 9.0, 4.0), (0, 2, 1, 8.0, 5.0), (0, 3, 1, 7.0, 6.0),  # sd 1
                    (1, 1, 1, 9.0, 3.0), (1, 2, 1, 8.0, 3.0),  # sd 0
                    (0, 1, 2, 7.0, 4.5), (1, 1, 2, 7.0, 3.5)])  # one seed each: no sd
    out = seed_spread(rows, "stiffness")
    (v0, v1) = out[1]["values"]
    assert (v0["mean"], v0["sd"], v0["min"], v0["n"]) == (5.0, 1.0, 4.0, 3)
    assert (v1["mean"], v1["sd"], v1["n"]) == (3.0, 0.0, 2)
    assert out[1]["mean_sd"] == 0.5
    assert out[2]["mean_sd"] is None and out[2]["values"][0]["sd"] is None
    # a seed whose best simulation fell has no gait: left out of the spread
    fallen = rows + [{"stiffness": 1, "seed": 3, "round": 1, "fitness": 1e8, "cost_of_transport": 40.0, "fell": True}]
    assert seed_spread(fallen, "stiffness") == out


def test_fit_rows_takes_the_best_run_per_value_inside_the_range():
    # CoT = (x - 4)^2 + 3 on the best run of each stiffness; the worse seed lies far off the parabola
    table = [(x, 1, 2, 1.0, (x - 4) ** 2 + 3) for x in range(8)] + [(x, 2, 2, 2.0, 50.0) for x in range(8)]
    rows = rows_of(table)
    f = fit_rows(rows, "stiffness", "cost_of_transport", 2)
    assert f["optimum"] == pytest.approx(4.0) and f["minimum"] == pytest.approx(3.0) and f["r2"] == pytest.approx(1)
    assert f["n"] == 8 and f["seeds"] == [1] * 8
    # a line over 1-7 only: stiffness 0's point (an outlier here) is left out
    rows = rows_of([(0, 1, 2, 1.0, 10.0)] + [(x, 1, 2, 1.0, 2.0 - 0.5 * x) for x in range(1, 8)])
    f = fit_rows(rows, "stiffness", "cost_of_transport", 1, x_min=1)
    assert f["slope"] == pytest.approx(-0.5) and f["n"] == 7 and f["points"][0] == [1.0, 1.5]
    assert fit_rows(rows, "stiffness", "cost_of_transport", 1)["r2"] < 0.9  # with the outlier


def test_rows_csv_round_trip(tmp_path):
    rows = [{"run": "a", "stiffness": 1.0, "seed": 2, "round": 1, "fitness": 8.5, "r.peak": None, "par": "x.par"}]
    write_rows_csv(rows, tmp_path / "rows.csv", ["run", "stiffness"])
    back = read_rows_csv(tmp_path / "rows.csv")
    assert back == [{"run": "a", "stiffness": 1.0, "seed": 2.0, "round": 1.0, "fitness": 8.5, "r.peak": None,
                     "par": "x.par"}]


def test_round_rows_of_a_chained_sweep(tmp_path, monkeypatch):
    """The tiny sweep (one stiffness, two seeds, two rounds of 2 generations, best_of_seeds): four rows; each round-2
    row is the run's final summary (the same fitness as summary.json); a second report re-simulates nothing."""
    text = (TINY.replace("values = [2 4 6]", "values = [4]").replace("rounds = 2", "rounds = 2 chain = best_of_seeds"))
    spec = load_spec(write(tmp_path / "tiny.scone", text))
    folder = tmp_path / "out"
    run_sweep(spec, folder, cores=1, log=lambda m: None)
    rows = round_rows(spec, folder)
    assert [(r["seed"], r["round"]) for r in rows] == [(1, 1), (1, 2), (2, 1), (2, 2)]
    for r in rows:
        assert r["generations"] == 2 and math.isfinite(r["fitness"]) and r["par"].endswith(".par")
        assert "cost_of_transport" in r and "measure.Effort" in r
        assert r["sim_time"] == pytest.approx(0.5) and r["fell"] is False  # the tiny runs stand their 0.5 s
        if r["round"] == 2:
            summary = json.loads((folder / "runs" / r["run"] / "summary.json").read_text())
            assert r["fitness"] == summary["fitness"] and summary["par"].endswith(r["par"])

    def no_simulation(*a, **k):
        raise AssertionError("re-simulated a cached round")

    monkeypatch.setattr(report, "evaluate_row", no_simulation)
    assert round_rows(spec, folder) == rows
    import scone_py  # other sources (a changed scone-py) make every row again

    monkeypatch.setitem(scone_py.NUMBA_CACHE, "digest", "other sources")
    with pytest.raises(AssertionError, match="re-simulated a cached round"):
        round_rows(spec, folder)

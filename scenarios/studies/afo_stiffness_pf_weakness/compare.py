"""Seeds 001/003's result from stiffness_sweep.sweep, beside the thesis's numbers.

Per stiffness, seed and round the best .par of every finished round is simulated (scone_py.studies.report, cached in
the sweep folder) and written to comparison/rounds.csv. From that table alone (so a test can re-derive it):

* per round, per stiffness the run with the best fitness; the quadratic fit of the cost of transport against
  stiffness over 0-7 N m/deg, its optimum and minimum (001 Table 3.1); the line of the walking speed;
* lines of the four features of 001 Tables 3.2 / 3.3: peak dorsiflexion angle and peak knee extension in stance
  over 0-7 N m/deg, peak total ankle power over 1-7 (001: the ankle moment and power series are fitted without 0,
  where the AFO's share is zero), peak internal knee flexion moment in stance over 0-7;
* the spread of the cost of transport over the seeds per round (001 Figure 3.12).

The side-by-side table goes into docs/studies/afo_stiffness_pf_weakness.md between its table markers, the numbers
into comparison/comparison.json, the figures into comparison/. Run from anywhere after (or during) the sweep:
python scenarios/studies/afo_stiffness_pf_weakness/compare.py [--no-figures]
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SWEEP = HERE / "stiffness_sweep.sweep"
RESULTS = HERE / "comparison"
DOC = HERE.parents[2] / "docs" / "studies" / "afo_stiffness_pf_weakness.md"
BEGIN, END = "<!-- compare.py: table begin -->", "<!-- compare.py: table end -->"
X = "stiffness"

#: (row key, what, unit, summary column, sign, x_min): sign -1 turns scone-py's feature into the thesis's convention
#: (scone-py's peak_knee_extension_stance is the least knee flexion in stance; the thesis's peak knee extension angle
#: is extension-positive, Table 3.3, whose sign the text confirms: the knee extends more with stiffness)
FEATURES = [
    ("dorsiflexion", "peak dorsiflexion angle", "deg", "r.peak_ankle_dorsiflexion", 1.0, None),
    ("ankle_power", "peak total ankle power", "W/kg", "r.peak_ankle_power", 1.0, 1.0),
    ("knee_extension", "peak knee extension angle in stance", "deg", "r.peak_knee_extension_stance", -1.0, None),
    ("knee_flexion_moment", "peak internal knee flexion moment in stance", "N m/kg",
     "r.peak_knee_flexion_moment_stance", 1.0, None),
]

#: the thesis's (001) numbers: Table 3.1 (simulation column), Table 3.3 (simulation column; Table 3.2 prints the two
#: knee slopes with the other sign), section 3.4 / Figure 3.12 (mean SD over the seeds per round)
THESIS = {
    "optimum": 4.086, "r2": 0.835, "minimum": 3.812, "coefficients": [0.029, -0.237, 4.296],
    "speed_slope": 0.000, "speed_r2": 0.041,
    "dorsiflexion": (-1.417, 0.956), "ankle_power": (-0.166, 0.836), "knee_extension": (0.574, 0.817),
    "knee_flexion_moment": (0.069, 0.610),
    "mean_sd": {1: 0.209, 2: 0.094},
}


def load_rows(evaluate: bool = True) -> list[dict]:
    """The per-round rows: simulated from the sweep folder (``evaluate``) or read from comparison/rounds.csv."""
    from scone_py.studies.report import read_rows_csv, round_rows, write_rows_csv
    from scone_py.studies.sweep import load_spec

    if not evaluate:
        return read_rows_csv(RESULTS / "rounds.csv")
    rows = round_rows(load_spec(SWEEP), log=print)
    RESULTS.mkdir(exist_ok=True)
    write_rows_csv(rows, RESULTS / "rounds.csv", ["run", X, "seed", "round", "generations", "fitness",
                                                 "cost_of_transport", "speed"])
    return read_rows_csv(RESULTS / "rounds.csv")  # the numbers exactly as the table stores them


def analysis(rows: list[dict]) -> dict:
    """Fits and spread of every round, from the rows alone."""
    from scone_py.analysis.fits import fit_rows
    from scone_py.studies.report import seed_spread, walking

    out: dict = {"rounds": {}, "spread": {str(k): v for k, v in seed_spread(rows, X).items()}}
    for k in sorted({int(r["round"]) for r in rows}):
        finished = [r for r in rows if int(r["round"]) == k]
        sel = walking(finished)  # a run whose best simulation fell found no gait: not a point of the fits
        res = {"runs": len(finished), "walking": len(sel), "stiffnesses": sorted({r[X] for r in sel}),
               "cot": fit_rows(sel, X, "cost_of_transport", 2), "speed": fit_rows(sel, X, "speed", 1)}
        for key, _what, _unit, column, sign, x_min in FEATURES:
            flipped = [{**r, column: sign * r[column] if r.get(column) is not None else None} for r in sel]
            res[key] = fit_rows(flipped, X, column, 1, x_min=x_min)
        best = [p[1] for p in res["speed"]["points"]]
        res["mean_speed"] = sum(best) / len(best) if best else None
        out["rounds"][str(k)] = res
    return out


def _num(value, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.{digits}f}"


def table(result: dict) -> str:
    """The markdown table: the thesis against scone-py's round 2 (the result) and round 1."""
    rounds = result["rounds"]

    def cell(k: str, get) -> str:
        r = rounds.get(k)
        return get(r) if r is not None else "not run yet"

    def fitted(key: str, field: str, digits: int = 3):
        return lambda r: _num(r[key].get(field), digits) if r[key].get("coefficients") is not None else "-"

    lines = ["| quantity | thesis (001) | scone-py round 2 | scone-py round 1 |", "|---|---|---|---|"]

    def add(what: str, paper: str, get) -> None:
        lines.append(f"| {what} | {paper} | {cell('2', get)} | {cell('1', get)} |")

    add("stiffnesses with a walking result (of 8); runs walking / finished", "8; 5 seeds",
        lambda r: f"{len(r['stiffnesses'])}; {r['walking']} / {r['runs']}")
    add("CoT-optimal stiffness (N m/deg)", _num(THESIS["optimum"]), fitted("cot", "optimum"))
    add("minimal CoT of the fit (J/(kg m))", _num(THESIS["minimum"]), fitted("cot", "minimum"))
    add("R^2 of the quadratic fit", _num(THESIS["r2"]), fitted("cot", "r2"))
    add("quadratic fit, coefficients (x^2, x, 1)", ", ".join(_num(c) for c in THESIS["coefficients"]),
        lambda r: ", ".join(_num(c) for c in r["cot"]["coefficients"]) if r["cot"].get("coefficients") else "-")
    add("walking speed, mean of the best runs (m/s)", "-", lambda r: _num(r["mean_speed"]))
    add("walking speed, slope (m/s per N m/deg)", _num(THESIS["speed_slope"]), fitted("speed", "slope"))
    add("walking speed, R^2", _num(THESIS["speed_r2"]), fitted("speed", "r2"))
    for key, what, unit, _column, _sign, x_min in FEATURES:
        span = "1-7" if x_min else "0-7"
        add(f"slope of {what} ({unit} per N m/deg, fitted over {span})", _num(THESIS[key][0]),
            fitted(key, "slope"))
        add(f"R^2 of {what}", _num(THESIS[key][1]), fitted(key, "r2"))
    for k in ("1", "2"):
        sd = result["spread"].get(k, {}).get("mean_sd")
        lines.append(f"| mean SD of the CoT over the seeds, round {k} (J/(kg m)) | {_num(THESIS['mean_sd'][int(k)])} "
                     f"| {_num(sd) if k == '2' else ''} | {_num(sd) if k == '1' else ''} |")
    return "\n".join(lines) + "\n"


def figures(rows: list[dict], result: dict) -> list[Path]:
    """CoT against stiffness with its fit, the four feature lines, the seeds' spread and the joint curves of each
    stiffness's best final run against the norms (if SCONE Studio's norms are in ../shared)."""
    import numpy as np

    from scone_py.analysis import plots
    from scone_py.analysis.fits import best_per_value
    from scone_py.analysis.inverse_dynamics import model_info
    from scone_py.analysis.norms import load_norms
    from scone_py.analysis.report import analyze
    from scone_py.api import evaluate
    from scone_py.studies.report import walking
    from scone_py.studies.sweep import load_spec, results_folder, sweep_folder

    out = []
    last = max(result["rounds"], key=int) if result["rounds"] else None
    if last is None:
        return out
    final = result["rounds"][last]
    seeds = lambda sel: np.array([r["seed"] for r in sel])  # noqa: E731
    sel = walking([r for r in rows if str(int(r["round"])) == last])
    out.append(plots.sweep_trends(np.array([r[X] for r in sel]), np.array([r["cost_of_transport"] for r in sel]),
                                  RESULTS / "cot_vs_stiffness.png", "AFO stiffness (N m/deg)",
                                  "cost of transport (J/(kg m))", final["cot"], seeds(sel),
                                  f"round {last}: every run, fit of the best per stiffness"))
    for key, what, unit, _column, _sign, _x_min in FEATURES:
        f = final[key]
        pts = np.array(f["points"]) if f["points"] else np.zeros((0, 2))
        if len(pts):
            out.append(plots.sweep_trends(pts[:, 0], pts[:, 1], RESULTS / f"{key}_vs_stiffness.png",
                                          "AFO stiffness (N m/deg)", f"{what} ({unit})",
                                          f if f.get("coefficients") else None, None, f"round {last}, best runs"))
    spread = {int(k): v for k, v in result["spread"].items()}
    out.append(plots.seed_spread_plot(spread, X, RESULTS / "cot_spread_per_round.png", "AFO stiffness (N m/deg)",
                                      "cost of transport (J/(kg m))", "the seeds per round (001 Figure 3.12)"))
    norms_file = HERE.parents[3] / "shared" / "scone" / "gaitanalysis" / "default.zml"
    norms = load_norms(norms_file) if norms_file.is_file() else []
    spec = load_spec(SWEEP)
    curves = []
    for r in best_per_value(sel, X):
        found = results_folder(sweep_folder(spec, None) / "runs" / r["run"] / f"round{last}")
        config = found / "config.scone"
        ev = evaluate(config, par=found / r["par"])
        info = model_info(config)
        curves.append((f"{r[X]:g} N m/deg", analyze(ev.channels, norms, info)))
    if curves:
        out.append(plots.curves_by_value(curves, RESULTS / "joint_curves_by_stiffness.png", info.mass, norms,
                                         f"best run per stiffness, round {last}" + ("" if norms else " (no norms)"),
                                         "AFO stiffness"))
    return out


def write_doc(text: str) -> None:
    from scone_py.studies.report import replace_marked

    replace_marked(DOC, BEGIN, END, text)


def main(argv: list[str]) -> None:
    rows = load_rows(evaluate=True)
    result = analysis(rows)
    (RESULTS / "comparison.json").write_text(json.dumps(result, indent=1) + "\n")
    text = table(result)
    write_doc(text)
    print(text)
    if "--no-figures" not in argv:
        for p in figures(rows, result):
            print("wrote", p)


if __name__ == "__main__":
    main(sys.argv[1:])

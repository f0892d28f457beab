"""Seed 004's headline from the weakness sweeps, beside the paper's Table 3.

Per model (40, 60, 80, 90 % plantar-flexor weakness, and 40 and 90 % at the speed set to 1.2 m/s) every finished run
of its sweep file is simulated from its best .par (scone_py.studies.report, cached in the sweep folder) and written
to comparison/<sweep>.csv. From those tables alone (so a test can re-derive them):

* per AFO stiffness the walking run with the best fitness; the cubic fit of the energy cost (the sweep's first Fit,
  ``cost_of_transport``) against stiffness over the simulated stiffnesses, its minimum in 0-8.7 N m/deg (004: the
  optimal stiffness) and the reduction of the energy cost from the fit at 0 to that minimum;
* the walking speed of the best run at the simulated stiffness nearest the optimum;
* for each of the sweep's other Fits (a feature with its normative target) the least stiffness in 0-8.7 at which its
  cubic fit reaches the target (004: the minimum AFO stiffness that normalises it; 0 where the fit is already past
  the target at 0, as 004's Table 3 gives for 40 % weakness).

A fit needs four stiffnesses; the paper's has eleven, and the table says how many each model has so far. The
side-by-side table goes into docs/studies/pathophysiology_afo.md between its markers. Run (during or after the
sweeps): python scenarios/studies/pathophysiology_afo/compare_weakness.py
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "comparison"
DOC = HERE.parents[2] / "docs" / "studies" / "pathophysiology_afo.md"
BEGIN, END = "<!-- compare_weakness.py: table begin -->", "<!-- compare_weakness.py: table end -->"
X = "stiffness"
#: the stiffness range of 004's fits [N m/deg]
SPAN = (0.0, 8.7)

#: per model: its label, sweep file, and 004's Table 3 row (optimal stiffness, energy cost reduction, speed at the
#: optimum, minimum stiffness normalising the ankle angle, ankle moment, knee angle, knee moment); the text of
#: 004's Results gives 3.7 (not 3.8) for the baseline's optimum and 0.89 (not 0.88) for 90 %'s reduction: the table
#: is what the comparison uses
MODELS = [
    ("40 %", "weakness_40.sweep", (2.4, 0.29, 1.05, 0.0, 0.0, 0.0, 0.0)),
    ("60 %", "weakness_60.sweep", (3.5, 0.78, 0.99, 1.7, 1.1, 1.8, 1.7)),
    ("80 % (baseline)", "weakness_80.sweep", (3.8, 0.80, 0.94, 2.7, 2.2, 2.1, 1.9)),
    ("90 %", "weakness_90.sweep", (5.2, 0.88, 1.01, 3.1, 2.8, 2.2, 2.6)),
    ("40 % at 1.2 m/s", "weakness_40_1.2ms.sweep", (2.9, 0.46, 1.2, 0.0, 0.0, 0.0, 0.0)),
    ("90 % at 1.2 m/s", "weakness_90_1.2ms.sweep", (3.8, 1.29, 1.2, 3.0, 2.8, 2.8, 2.5)),
]
#: the sweep files' feature Fits, in Table 3's order (ankle angle, ankle moment, knee angle, knee moment)
FEATURES = ("r.peak_ankle_dorsiflexion", "r.peak_ankle_moment", "r.peak_knee_extension_stance",
            "r.peak_knee_flexion_moment_35_50")
NAMES = ("ankle angle", "ankle moment", "knee angle", "knee moment")


def csv_path(sweep: str) -> Path:
    return RESULTS / (Path(sweep).stem + ".csv")


def load_rows(sweep: str, evaluate: bool = True) -> list[dict]:
    """A model's rows: simulated from its sweep folder (``evaluate``) or read from comparison/<sweep>.csv."""
    from scone_py.studies.report import read_rows_csv, round_rows, write_rows_csv
    from scone_py.studies.sweep import load_spec

    path = csv_path(sweep)
    if evaluate:
        rows = round_rows(load_spec(HERE / sweep), log=print)
        RESULTS.mkdir(exist_ok=True)
        write_rows_csv(rows, path, ["run", X, "seed", "round", "generations", "fitness", "cost_of_transport",
                                    "speed"])
    return read_rows_csv(path) if path.is_file() else []


def targets(sweep: str) -> dict[str, float]:
    """The normative target of each feature Fit of the sweep file."""
    from scone_py.studies.sweep import load_spec

    return {f["y"]: f["target"] for f in load_spec(HERE / sweep).fits if f.get("target") is not None}


def model_result(rows: list[dict], goal: dict[str, float]) -> dict:
    """Fits of one model from its rows alone."""
    import numpy as np

    from scone_py.analysis.fits import best_per_value, crossings, fit_rows, minimum_in_range
    from scone_py.studies.report import walking

    sel = walking(rows)
    best = best_per_value(sel, X)
    out = {"runs": len(rows), "walking": len(sel), "stiffnesses": sorted({r[X] for r in best})}
    if len(best) < 4:
        return out
    cot = fit_rows(sel, X, "cost_of_transport", 3)
    c = np.array(cot["coefficients"])
    opt = minimum_in_range(c, *SPAN)
    out["optimum"] = opt
    out["reduction"] = float(np.polyval(c, 0.0) - np.polyval(c, opt))
    nearest = min(best, key=lambda r: abs(r[X] - opt))
    out["speed"] = nearest["speed"]
    for feature in FEATURES:
        f = fit_rows(sel, X, feature, 3)
        coef = np.array(f["coefficients"])
        target = goal[feature]
        if (np.polyval(coef, 0.0) - target) * np.sign(np.polyval(coef, SPAN[1]) - np.polyval(coef, 0.0)) >= 0:
            out[feature] = 0.0  # already at or past the normative value without AFO
        else:
            found = crossings(coef, target, *SPAN)
            out[feature] = min(found) if found else None
    return out


def _num(value, digits: int = 1) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.{digits}f}"


def table(results: dict[str, dict]) -> str:
    """The markdown table: 004's Table 3 against scone-py, model by model."""
    lines = ["| model | stiffnesses with a walking run (of 11); runs walking / finished | optimal stiffness (N m/deg) "
             "| energy cost reduction (J/(kg m)) | speed at the optimum (m/s) | "
             + " | ".join(f"stiffness normalising the {n} (N m/deg)" for n in NAMES) + " |",
             "|---|---|---|---|---|" + "---|" * len(NAMES)]
    for label, sweep, paper in MODELS:
        r = results[sweep]
        if not r["runs"]:
            lines.append(f"| {label} | not run yet | {paper[0]:.1f} / - | {paper[1]:.2f} / - | {paper[2]:.2f} / - | "
                         + " | ".join(f"{p:.1f} / -" for p in paper[3:]) + " |")
            continue
        ours = [r.get("optimum"), r.get("reduction"), r.get("speed")] + [r.get(f) for f in FEATURES]
        cells = [f"{paper[0]:.1f} / {_num(ours[0])}", f"{paper[1]:.2f} / {_num(ours[1], 2)}",
                 f"{paper[2]:.2f} / {_num(ours[2], 2)}"] + [f"{p:.1f} / {_num(o)}" for p, o in zip(paper[3:], ours[3:])]
        lines.append(f"| {label} | {len(r['stiffnesses'])}; {r['walking']} / {r['runs']} | " + " | ".join(cells)
                     + " |")
    lines.append("")
    lines.append("Each cell: 004's Table 3 / scone-py; \"-\" where a fit needs more stiffnesses than have finished "
                 "(four at least; the paper fits eleven).")
    return "\n".join(lines) + "\n"


def analysis(evaluate: bool) -> dict[str, dict]:
    out = {}
    for _label, sweep, _paper in MODELS:
        out[sweep] = model_result(load_rows(sweep, evaluate), targets(sweep))
    return out


def write_doc(text: str) -> None:
    from scone_py.studies.report import replace_marked

    replace_marked(DOC, BEGIN, END, text)


def main(argv: list[str]) -> None:
    text = table(analysis(evaluate="--from-csv" not in argv))
    write_doc(text)
    print(text)


if __name__ == "__main__":
    main(sys.argv[1:])

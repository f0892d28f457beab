"""Seed 004's models from their sweeps, beside the paper's Table 3.

Per model (the headline: 40, 60, 80, 90 % plantar-flexor weakness, and 40 and 90 % at the speed set to 1.2 m/s;
then Table 3's other rows: passive plantar-flexor stiffness, body mass, the speeds set) every finished run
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
side-by-side table goes into docs/studies/pathophysiology_afo.md between its markers, with the means over the models
(004: over its 16 models, the optimal stiffness 4.3 +- 0.8 N m/deg and its differences to the normalising
stiffnesses), and the figures (004's Figures 2-4) into comparison/. Run (during or after the sweeps):
python scenarios/studies/pathophysiology_afo/compare_weakness.py [--from-csv] [--no-figures]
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
#: the stiffness range of 004's fits [N m/deg]; where no optimum appears by 8.7, 004 extended the range to 12.2
SPAN = (0.0, 8.7)
EXTENDED = 12.2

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
#: the other factors of 004 (Table 3's other rows), each on the 80 % model; their sweeps run after the headline.
#: 004's Results text gives 4.5 N m/deg for 20 % passive stiffness (Table 3: 4.6); the table is what is used
OTHER_MODELS = [
    ("passive stiffness 20 %", "passive_20.sweep", (4.6, 1.14, 0.95, 3.0, 2.8, 2.3, 2.7)),
    ("passive stiffness 50 %", "passive_50.sweep", (4.4, 1.09, 0.94, 2.8, 2.5, 2.6, 2.4)),
    ("passive stiffness 150 %", "passive_150.sweep", (4.2, 0.59, 0.99, 2.6, 2.1, 2.8, 2.9)),
    ("passive stiffness 200 %", "passive_200.sweep", (3.5, 0.67, 0.94, 2.4, 1.3, 2.7, 2.4)),
    ("body mass +10 %", "mass_110.sweep", (4.4, 0.74, 0.94, 3.0, 2.7, 2.5, 2.5)),
    ("body mass +30 %", "mass_130.sweep", (4.3, 0.70, 0.88, 3.3, 3.0, 1.9, 2.7)),
    ("speed set at 0.75 m/s", "weakness_80_0.75ms.sweep", (3.0, 0.41, 0.75, 2.9, 2.6, 2.4, 3.1)),
    ("speed set at 1.0 m/s", "weakness_80_1.0ms.sweep", (4.3, 0.65, 1.00, 2.6, 2.1, 2.4, 2.4)),
    ("speed set at 1.2 m/s", "weakness_80_1.2ms.sweep", (4.6, 1.03, 1.20, 2.6, 2.3, 1.8, 2.4)),
    ("passive stiffness 20 % at 1.2 m/s", "passive_20_1.2ms.sweep", (4.4, 1.63, 1.2, 2.8, 2.7, 2.4, 2.4)),
    ("passive stiffness 200 % at 1.2 m/s", "passive_200_1.2ms.sweep", (4.8, 0.30, 1.2, 2.0, 2.4, 2.0, 1.9)),
    ("body mass +30 % at 1.2 m/s", "mass_130_1.2ms.sweep", (7.1, 1.51, 1.2, 3.4, 3.4, 0.4, 2.7)),
]
ALL_MODELS = MODELS + OTHER_MODELS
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
    # the fits' range: 0-8.7, or 0-12.2 once the extension's stiffnesses have run (004's rule)
    hi = EXTENDED if max(out["stiffnesses"]) > SPAN[1] else SPAN[1]
    opt = minimum_in_range(c, SPAN[0], hi)
    out["optimum"] = opt
    out["span"] = (SPAN[0], hi)
    #: 004: "for the combinations that showed no optimum until 8.7 Nm/degree, we extended ... to 12.2"
    out["at_edge"] = bool(opt >= hi - 1e-9)
    out["reduction"] = float(np.polyval(c, 0.0) - np.polyval(c, opt))
    nearest = min(best, key=lambda r: abs(r[X] - opt))
    out["speed"] = nearest["speed"]
    out["fits"] = {"cost_of_transport": cot}
    for feature in FEATURES:
        f = fit_rows(sel, X, feature, 3)
        out["fits"][feature] = f
        coef = np.array(f["coefficients"])
        target = goal[feature]
        if (np.polyval(coef, 0.0) - target) * np.sign(np.polyval(coef, hi) - np.polyval(coef, 0.0)) >= 0:
            out[feature] = 0.0  # already at or past the normative value without AFO
        else:
            found = crossings(coef, target, SPAN[0], hi)
            out[feature] = min(found) if found else None
    return out


#: 004's Results over all its 16 models: the optimal stiffness's mean and SD, and per feature (Table 3's order) the
#: mean and SD of the optimal stiffness minus the stiffness that normalises the feature [N m/deg]
PAPER_OVERALL = {"optimum": (4.3, 0.8), "differences": ((1.9, 0.9), (1.6, 1.0), (2.4, 1.4), (1.1, 0.9))}


def overall(results: dict[str, dict]) -> dict:
    """Over the models with an optimum: the mean and SD (n - 1) of the optimal stiffness, and per feature the mean
    and SD of the optimum minus the normalising stiffness over the models that have both (004's comparison of the
    two, which it tests with t-tests, each model one subject)."""
    import numpy as np

    def mean_sd(values: list[float]) -> tuple:
        if not values:
            return (None, None, 0)
        sd = float(np.std(values, ddof=1)) if len(values) > 1 else None
        return (float(np.mean(values)), sd, len(values))

    with_optimum = [r for r in results.values() if r.get("optimum") is not None]
    diffs = [mean_sd([r["optimum"] - r[f] for r in with_optimum if r.get(f) is not None]) for f in FEATURES]
    return {"optimum": mean_sd([r["optimum"] for r in with_optimum]), "differences": diffs}


def _mean_sd(value: tuple, digits: int = 1) -> str:
    mean, sd, n = value
    if mean is None:
        return "-"
    return f"{mean:.{digits}f}" + (f" ± {sd:.{digits}f}" if sd is not None else "") + f" (n = {n})"


def _num(value, digits: int = 1) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.{digits}f}"


def table(results: dict[str, dict]) -> str:
    """The markdown table: 004's Table 3 against scone-py, model by model."""
    lines = ["| model | stiffnesses with a walking run (of 11); runs walking / finished | optimal stiffness (N m/deg) "
             "| energy cost reduction (J/(kg m)) | speed at the optimum (m/s) | "
             + " | ".join(f"stiffness normalising the {n} (N m/deg)" for n in NAMES)
             + " | R of the energy cost's cubic fit (004: above 0.7 is good) |",
             "|---|---|---|---|---|" + "---|" * len(NAMES) + "---|"]
    for label, sweep, paper in ALL_MODELS:
        r = results[sweep]
        if not r["runs"]:
            lines.append(f"| {label} | not run yet | {paper[0]:.1f} / - | {paper[1]:.2f} / - | {paper[2]:.2f} / - | "
                         + " | ".join(f"{p:.1f} / -" for p in paper[3:]) + " | - |")
            continue
        ours = [r.get("optimum"), r.get("reduction"), r.get("speed")] + [r.get(f) for f in FEATURES]
        edge = ""
        if r.get("at_edge"):
            edge = " (the range's edge: extend to 12.2)" if r["span"][1] < EXTENDED else " (the range's edge)"
        cells = [f"{paper[0]:.1f} / {_num(ours[0])}{edge}", f"{paper[1]:.2f} / {_num(ours[1], 2)}",
                 f"{paper[2]:.2f} / {_num(ours[2], 2)}"] + [f"{p:.1f} / {_num(o)}" for p, o in zip(paper[3:], ours[3:])]
        r2 = r.get("fits", {}).get("cost_of_transport", {}).get("r2")
        fit_r = _num(math.sqrt(r2), 2) if r2 is not None and r2 >= 0 else "-"
        lines.append(f"| {label} | {len(r['stiffnesses'])}; {r['walking']} / {r['runs']} | " + " | ".join(cells)
                     + f" | {fit_r} |")
    lines.append("")
    lines.append("Each cell: 004's Table 3 / scone-py; \"-\" where a fit needs more stiffnesses than have finished "
                 "(four at least; the paper fits eleven).")
    both = overall(results)
    lines += ["",
              "| over the models (004: its 16 models; scone-py: the models above with an optimum) | 004 | scone-py |",
              "|---|---|---|",
              f"| optimal stiffness, mean ± SD (N m/deg) | {PAPER_OVERALL['optimum'][0]:.1f} ± "
              f"{PAPER_OVERALL['optimum'][1]:.1f} | {_mean_sd(both['optimum'])} |"]
    for name, paper, ours in zip(NAMES, PAPER_OVERALL["differences"], both["differences"]):
        lines.append(f"| optimal stiffness minus the stiffness normalising the {name}, mean ± SD (N m/deg) | "
                     f"{paper[0]:.1f} ± {paper[1]:.1f} | {_mean_sd(ours)} |")
    return "\n".join(lines) + "\n"


#: the y label of each fitted quantity in the figures
YLABELS = {"cost_of_transport": "energy cost (J/(kg m))", "r.peak_ankle_dorsiflexion": "max ankle angle (deg)",
           "r.peak_ankle_moment": "max ankle moment (N m/kg)", "r.peak_knee_extension_stance": "min knee angle (deg)",
           "r.peak_knee_flexion_moment_35_50": "min external knee moment (N m/kg)"}


def figures(results: dict[str, dict]) -> list[Path]:
    """004's Figure 2 per model with an optimum (the energy cost and the four features against stiffness: the best
    run per stiffness, the cubic fit, the optimum and the normative values), and Figures 3 and 4 across the models
    (004's Table 3 against scone-py: optimal stiffness, energy cost reduction, the four normalising stiffnesses),
    into comparison/."""
    from scone_py.analysis import plots

    out = []
    for label, sweep, _paper in ALL_MODELS:
        r = results[sweep]
        if r.get("optimum") is None:
            continue
        goal = targets(sweep)
        panels = []
        for key, fit in r["fits"].items():
            pts = fit["points"]
            at = r["optimum"] if key == "cost_of_transport" else r.get(key)
            panels.append({"x": [p[0] for p in pts], "y": [p[1] for p in pts], "ylabel": YLABELS[key],
                           "coefficients": fit["coefficients"], "r2": fit.get("r2"), "target": goal.get(key),
                           "at": at})
        out.append(plots.fit_panels(panels, RESULTS / f"{Path(sweep).stem}_fits.png", "AFO stiffness (N m/deg)",
                                    f"{label} (004 Figure 2)"))
    labels = [label for label, _, _ in ALL_MODELS]

    def bars(name: str, index: int, key: str, ylabel: str, figure: str) -> None:
        ours = [results[sweep].get(key) for _, sweep, _ in ALL_MODELS]
        if any(v is not None for v in ours):
            paper = [p[index] for _, _, p in ALL_MODELS]
            out.append(plots.paired_bars(labels, {"004 Table 3": paper, "scone-py": ours}, RESULTS / f"{name}.png",
                                         ylabel, f"004 {figure}"))

    bars("optimal_stiffness", 0, "optimum", "optimal AFO stiffness (N m/deg)", "Figure 3")
    bars("energy_cost_reduction", 1, "reduction", "energy cost reduction (J/(kg m))", "Figure 3")
    for k, (feature, name) in enumerate(zip(FEATURES, NAMES)):
        bars(f"normalising_{name.replace(' ', '_')}", 3 + k, feature, f"stiffness normalising the {name} (N m/deg)",
             "Figure 4")
    return out


def analysis(evaluate: bool) -> dict[str, dict]:
    out = {}
    for _label, sweep, _paper in ALL_MODELS:
        out[sweep] = model_result(load_rows(sweep, evaluate), targets(sweep))
    return out


def write_doc(text: str) -> None:
    from scone_py.studies.report import replace_marked

    replace_marked(DOC, BEGIN, END, text)


def main(argv: list[str]) -> None:
    results = analysis(evaluate="--from-csv" not in argv)
    text = table(results)
    write_doc(text)
    print(text)
    if "--no-figures" not in argv:
        for p in figures(results):
            print("wrote", p)


if __name__ == "__main__":
    main(sys.argv[1:])

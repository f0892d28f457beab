"""Seed 001's controlled run of the knee: the same round-1 sweep on the hinge knee and on the thesis's spline knee.

stiffness_sweep.sweep runs on H0918v3, whose knees are hinges; the thesis's gait10dof18musc-based model has spline
knees. stiffness_spline_knee.sweep removes that one difference: the study's model with gait10dof18musc's spline
knees (../../models/H0918v3_spline_knee.xml), every stiffness from that model's own ORG (init/org_spline_knee.par),
round 1 of seed 1 with the settings of stiffness_sweep.sweep's round 1. Its counterpart is stiffness_sweep.sweep's
round 1 of seed 1 (comparison/rounds.csv): the same scenario, seed and settings from the hinge model's ORG.

Per series (from the rows alone, as compare.py fits the sweep): the quadratic fit of the cost of transport against
stiffness and its optimum, the lines of the four features of 001 Table 3.3, and the lines of the muscle groups'
shares of the cost of transport (muscle_costs.py's groups, each walking run's best .par simulated again, its
recorded fitness checked). The spline-knee rows go into comparison/spline_knee_rounds.csv, both series' muscle
costs into comparison/controlled_knee_muscles.csv, the table into docs/studies/afo_stiffness_pf_weakness.md between
its markers (a test re-derives it from the two CSVs). Run during or after the sweep:
python scenarios/studies/afo_stiffness_pf_weakness/controlled_knee.py [--table-only]
"""
from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import compare  # noqa: E402  (the hinge sweep's rows, its fits, the docs)
import muscle_costs  # noqa: E402  (the muscle groups and their shares of the cost of transport)

SWEEP = HERE / "stiffness_spline_knee.sweep"
ROWS_CSV = compare.RESULTS / "spline_knee_rounds.csv"
MUSCLES_CSV = compare.RESULTS / "controlled_knee_muscles.csv"
BEGIN, END = "<!-- controlled_knee.py: table begin -->", "<!-- controlled_knee.py: table end -->"
#: the seed and round of the hinge sweep that the controlled run repeats
SEED, ROUND = 1, 1
#: the muscle groups the thesis names in its explanation of the optimum (001 section 3.4), then the net cost
MUSCLE_COLUMNS = ("vasti", "hamstrings", "iliopsoas", "glut_max", "soleus", "net_cost_of_transport")
SERIES = ("hinge", "spline_knee")
LABELS = {"hinge": "hinge knee (stiffness_sweep.sweep)", "spline_knee": "spline knee (stiffness_spline_knee.sweep)"}


def hinge_rows() -> list[dict]:
    """stiffness_sweep.sweep's round 1 of seed 1, as comparison/rounds.csv has it."""
    return [r for r in compare.load_rows(evaluate=False) if int(r["round"]) == ROUND and int(r["seed"]) == SEED]


def spline_rows(evaluate: bool = True) -> list[dict]:
    """stiffness_spline_knee.sweep's finished runs: simulated from its folder (``evaluate``) or read from the CSV."""
    from scone_py.studies.report import read_rows_csv, round_rows, write_rows_csv
    from scone_py.studies.sweep import load_spec

    if evaluate:
        rows = round_rows(load_spec(SWEEP), log=print)
        compare.RESULTS.mkdir(exist_ok=True)
        write_rows_csv(sorted(rows, key=lambda r: r[compare.X]), ROWS_CSV,
                       ["run", compare.X, "seed", "round", "generations", "fitness", "cost_of_transport", "speed"])
    return read_rows_csv(ROWS_CSV) if ROWS_CSV.is_file() else []


def _folder(series: str) -> Path:
    from scone_py.studies.sweep import load_spec, sweep_folder

    return sweep_folder(load_spec(compare.SWEEP if series == "hinge" else SWEEP), None)


def simulate_muscles(rows: dict[str, list[dict]], log=print) -> list[dict]:
    """Each walking run's muscle groups' shares of the cost of transport, both series, into MUSCLES_CSV."""
    from scone_py.core.environment import refit_agrees
    from scone_py.studies.report import walking, write_rows_csv
    from scone_py.studies.sweep import results_folder, run_environments

    out = []
    for name in SERIES:
        folder = _folder(name)
        for r in sorted(walking(rows[name]), key=lambda r: r[compare.X]):
            found = results_folder(folder / "runs" / r["run"] / f"round{ROUND}")
            log(f"{name}: {r['run']}")
            fitness, costs = muscle_costs._run(found, r["par"], r[compare.X])
            if not refit_agrees(r["fitness"], fitness, run_environments(found.parent.parent))[0]:
                raise SystemExit(f"{name} {r['run']}: fitness {fitness!r}, recorded {r['fitness']!r}")
            out.append({"series": name, "run": r["run"], "stiffness": r[compare.X], "fitness": fitness, **costs})
    write_rows_csv(out, MUSCLES_CSV, ["series", "run", "stiffness", "fitness", "net_cost_of_transport"])
    return out


def load_muscles() -> list[dict]:
    from scone_py.studies.report import read_rows_csv

    return read_rows_csv(MUSCLES_CSV, text=("series", "run")) if MUSCLES_CSV.is_file() else []


def analysis(rows: dict[str, list[dict]], muscles: list[dict]) -> dict[str, dict]:
    """Per series: compare.py's fits of its rows, and the line of each muscle group's cost against stiffness."""
    from scone_py.analysis.fits import fit_rows

    out = {}
    for name in SERIES:
        fits = compare.analysis(rows[name])["rounds"].get(str(ROUND)) if rows[name] else None
        mine = [m for m in muscles if m["series"] == name]
        groups = {g: fit_rows(mine, "stiffness", g, 1, use="all") for g in MUSCLE_COLUMNS} if mine else {}
        out[name] = {"fits": fits, "muscles": groups, "muscle_runs": len(mine)}
    return out


def table(result: dict[str, dict]) -> str:
    """Markdown: the thesis, the hinge series and the spline-knee series side by side."""
    head = ["quantity", "thesis (001)", *(f"{LABELS[s]}, round {ROUND} seed {SEED}" for s in SERIES)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def add(what: str, paper: str, get) -> None:
        cells = [get(result[s]) if result[s]["fits"] is not None else "not run yet" for s in SERIES]
        lines.append(f"| {what} | {paper} | " + " | ".join(cells) + " |")

    def fitted(key: str, field: str):
        return lambda r: (compare._num(r["fits"][key].get(field))
                          if r["fits"][key].get("coefficients") is not None else "-")

    add("stiffnesses run; walking", "8; 8", lambda r: f"{r['fits']['runs']}; {r['fits']['walking']}")
    add("CoT-optimal stiffness (N m/deg)", compare._num(compare.THESIS["optimum"]), fitted("cot", "optimum"))
    add("minimal CoT of the fit (J/(kg m))", compare._num(compare.THESIS["minimum"]), fitted("cot", "minimum"))
    add("R^2 of the quadratic fit", compare._num(compare.THESIS["r2"]), fitted("cot", "r2"))
    add("quadratic fit, coefficients (x^2, x, 1)", ", ".join(compare._num(c) for c in compare.THESIS["coefficients"]),
        lambda r: (", ".join(compare._num(c) for c in r["fits"]["cot"]["coefficients"])
                   if r["fits"]["cot"].get("coefficients") else "-"))
    add("walking speed, mean (m/s)", "-", lambda r: compare._num(r["fits"]["mean_speed"]))
    for key, what, unit, _column, _sign, x_min in compare.FEATURES:
        span = "1-7" if x_min else "0-7"
        paper = f"{compare._num(compare.THESIS[key][0])} ({compare._num(compare.THESIS[key][1], 2)})"
        add(f"{what}: slope ({unit} per N m/deg, over {span}) (R^2)", paper,
            lambda r, key=key: (f"{compare._num(r['fits'][key]['slope'])} ({compare._num(r['fits'][key]['r2'], 2)})"
                                if r["fits"][key].get("coefficients") is not None else "-"))
    for g in MUSCLE_COLUMNS:
        label = "all muscles (net)" if g == "net_cost_of_transport" else muscle_costs.LABELS[g]
        paper = muscle_costs.THESIS.get(g, "optimum at 4.09" if g == "net_cost_of_transport" else "")
        add(f"{label}: cost of transport, slope (J/(kg m) per N m/deg) (R^2)", paper,
            lambda r, g=g: (f"{r['muscles'][g]['slope']:+.3f} ({r['muscles'][g]['r2']:.2f})"
                            if r["muscles"].get(g, {}).get("coefficients") is not None else "-"))
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> None:
    from scone_py.studies.report import replace_marked

    if "--table-only" in argv:
        rows = {"hinge": hinge_rows(), "spline_knee": spline_rows(evaluate=False)}
        muscles = load_muscles()
    else:
        rows = {"hinge": hinge_rows(), "spline_knee": spline_rows(evaluate=True)}
        muscles = simulate_muscles(rows)
    text = table(analysis(rows, muscles))
    replace_marked(compare.DOC, BEGIN, END, text)
    print(text)


if __name__ == "__main__":
    main(sys.argv[1:])

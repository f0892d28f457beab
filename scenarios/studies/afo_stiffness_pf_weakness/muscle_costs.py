"""Seed 001's mechanism: each muscle group's share of the cost of transport against AFO stiffness (001 Figure 3.6).

The thesis explains its CoT optimum by the muscles (001 section 3.4, Figure 3.6): the vasti's metabolic cost falls
with stiffness (the main contributor: a larger external knee extension moment), the hamstrings' and iliopsoas's
rise slightly (what turns the total up at high stiffness), and the calf muscles' does not change substantially; "the
trends of vasti, hamstrings and iliopsoas muscles metabolic energy cost is changing more than 0.01 J/(kgm) by 1
Nm/deg". scone-py's sweep puts the optimum at the range's edge (7 N m/deg), so the question is which of these
trends its gaits have.

Two series, both from committed runs, without optimising:

* the sweep's: the best round-2 gait of each stiffness (comparison/rounds.csv), simulated again (its recorded
  fitness is checked), as the thesis's Figure 3.6 compares its optimised gaits;
* the fixed controller's (fixed_controller.py): each best round-2 gait that walks the 10 s at four or more
  stiffnesses, simulated at those stiffnesses with its controller as it is: the muscles' response to stiffness
  within one gait.

Per run and muscle group (both sides summed) the energy of its ``metabolic_power`` over the analysed strides per kg
and metre of the centre of mass (``scone_py.analysis.kinetics.muscle_summary``; the groups sum to the net cost of
transport). Per series and group the line against stiffness (slope, R^2). The numbers go into
comparison/muscle_costs.csv, the table into docs/studies/afo_stiffness_pf_weakness.md between its markers (a test
re-derives it from the CSV), the figure into comparison/muscle_costs.png. Run after the sweep:
python scenarios/studies/afo_stiffness_pf_weakness/muscle_costs.py [--table-only]
"""
from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import compare  # noqa: E402  (the study's rows, results folder and docs)
import fixed_controller  # noqa: E402  (the best round-2 gaits and the stiffnesses at which they walk)

CSV = compare.RESULTS / "muscle_costs.csv"
FIGURE = compare.RESULTS / "muscle_costs.png"
BEGIN, END = "<!-- muscle_costs.py: table begin -->", "<!-- muscle_costs.py: table end -->"
#: the model's muscle groups (H0918v3, both sides), in 001's order
GROUPS = ("tib_ant", "soleus", "gastroc", "vasti", "rect_fem", "bifemsh", "hamstrings", "iliopsoas", "glut_max")
LABELS = {"tib_ant": "TA", "soleus": "SOL", "gastroc": "GAS", "vasti": "VAS", "rect_fem": "RF", "bifemsh": "BFSH",
          "hamstrings": "HAMS", "iliopsoas": "ILIO", "glut_max": "GMAX"}
#: 001 section 3.4 / Figure 3.6, in words: the direction of each group's cost with stiffness where the thesis names it
THESIS = {"vasti": "falls (the main contributor)", "hamstrings": "rises slightly", "iliopsoas": "rises slightly",
          "soleus": "no substantial change", "gastroc": "no substantial change"}
#: a gait enters the fixed-controller series if it walks the 10 s at this many stiffnesses or more
MIN_STIFFNESSES = 4
FIRST = ["series", "gait", "gait_stiffness", "stiffness", "fitness", "net_cost_of_transport"]


def group_costs(channels: dict, info) -> dict[str, float]:
    """Each muscle group's share of the cost of transport [J/(kg m)], both sides summed, and the net cost."""
    from scone_py.analysis.kinetics import cost_of_transport, muscle_summary

    shares = {m: s["cost_of_transport"] for m, s in muscle_summary(info, channels).items()}
    out = {g: sum(v for m, v in shares.items() if m.rsplit("_", 1)[0] == g) for g in GROUPS}
    out["net_cost_of_transport"] = cost_of_transport(info, channels, net=True)
    return out


def _run(found: Path, par: str, stiffness: float) -> tuple[float, dict]:
    from scone_py.analysis.inverse_dynamics import model_info
    from scone_py.api import evaluate

    ev = evaluate(found / "config.scone", par=found / par, overrides=[f"{fixed_controller.STIFFNESS}={stiffness}"])
    return ev.fitness, group_costs(ev.channels, model_info(found / "config.scone"))


def simulate(log=print) -> list[dict]:
    """Both series into comparison/muscle_costs.csv."""
    from scone_py.core.environment import refit_agrees
    from scone_py.studies.report import write_rows_csv
    from scone_py.studies.sweep import load_spec, results_folder, run_environments, sweep_folder

    folder = sweep_folder(load_spec(compare.SWEEP), None)
    gaits = fixed_controller.best_round2(compare.load_rows(evaluate=False))
    fixed = fixed_controller.load()
    out = []
    for k, g in sorted(gaits.items()):
        found = results_folder(folder / "runs" / g["run"] / "round2")
        log(f"best round-2 gait of stiffness {k:g} ({g['run']})")
        fitness, costs = _run(found, g["par"], k)
        if not refit_agrees(g["fitness"], fitness, run_environments(found.parent.parent))[0]:
            raise SystemExit(f"{g['run']}: fitness {fitness!r}, recorded {g['fitness']!r}")
        out.append({"series": "sweep", "gait": g["run"], "gait_stiffness": k, "stiffness": k, "fitness": fitness,
                    **costs})
        walks = [r["stiffness"] for r in fixed if r["gait_stiffness"] == k and not r["fell"]]
        if len(walks) < MIN_STIFFNESSES:
            continue
        for s in walks:
            log(f"  the same gait at {s:g} N m/deg")
            fitness, costs = _run(found, g["par"], s)
            out.append({"series": "fixed", "gait": g["run"], "gait_stiffness": k, "stiffness": s,
                        "fitness": fitness, **costs})
    write_rows_csv(out, CSV, FIRST)
    return out


def load() -> list[dict]:
    from scone_py.studies.report import read_rows_csv

    return read_rows_csv(CSV, text=("series", "gait"))


def series(rows: list[dict]) -> list[tuple[str, list[dict]]]:
    """(label, rows) of the sweep's series, then of each fixed-controller gait."""
    out = [("the sweep: best round-2 gait per stiffness", [r for r in rows if r["series"] == "sweep"])]
    for k in sorted({r["gait_stiffness"] for r in rows if r["series"] == "fixed"}):
        mine = [r for r in rows if r["series"] == "fixed" and r["gait_stiffness"] == k]
        out.append((f"the stiffness-{k:g} gait held fixed ({mine[0]['gait']})", mine))
    return out


def lines(rows: list[dict]) -> dict[str, dict]:
    """Per group (and the net cost), the line of its cost against stiffness."""
    from scone_py.analysis.fits import fit_rows

    return {g: fit_rows(rows, "stiffness", g, 1, use="all") for g in GROUPS + ("net_cost_of_transport",)}


def table(rows: list[dict]) -> str:
    """Markdown: per series the slope (R^2) of each group's cost of transport against stiffness, the thesis's
    direction beside them."""
    head = ["series", *[LABELS[g] for g in GROUPS], "net"]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for label, mine in series(rows):
        fits = lines(mine)
        cells = [f"{fits[g]['slope']:+.3f} ({fits[g]['r2']:.2f})" if fits[g].get("coefficients") is not None else "-"
                 for g in GROUPS + ("net_cost_of_transport",)]
        out.append(f"| {label}, {len(mine)} runs | " + " | ".join(cells) + " |")
    out.append("| the thesis (001 section 3.4, Figure 3.6) | "
               + " | ".join(THESIS.get(g, "") for g in GROUPS) + " | optimum at 4.09 |")
    out.append("")
    out.append("Each cell: the slope of the group's cost of transport against AFO stiffness, J/(kg m) per N m/deg "
               "(R^2), both sides summed, over the series' runs; `net`: all muscles (no basal rate).")
    mean = {g: sum(r[g] for r in series(rows)[0][1]) / max(1, len(series(rows)[0][1])) for g in GROUPS}
    out.append("The groups' mean shares in the sweep's series (J/(kg m)): "
               + ", ".join(f"{LABELS[g]} {mean[g]:.3f}" for g in GROUPS) + ".")
    return "\n".join(out) + "\n"


def figure(rows: list[dict]) -> Path:
    """Each group's cost of transport against stiffness, the sweep's series (001 Figure 3.6's layout)."""
    from scone_py.analysis import plots

    mine = series(rows)[0][1]
    fits = lines(mine)
    panels = [{"x": [r["stiffness"] for r in mine], "y": [r[g] for r in mine],
               "ylabel": f"{LABELS[g]} cost of transport (J/(kg m))", "coefficients": fits[g].get("coefficients"),
               "r2": fits[g].get("r2")} for g in GROUPS]
    return plots.fit_panels(panels, FIGURE, "AFO stiffness (N m/deg)",
                            "each muscle group's share, best round-2 gait per stiffness (001 Figure 3.6)")


def main() -> None:
    from scone_py.studies.report import replace_marked

    if "--table-only" not in sys.argv:
        simulate()
    rows = load()
    replace_marked(compare.DOC, BEGIN, END, table(rows))
    print(table(rows))
    print("wrote", figure(rows))


if __name__ == "__main__":
    main()

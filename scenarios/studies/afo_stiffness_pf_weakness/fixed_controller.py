"""Seed 001's AFO stiffness with the controller held fixed: how each optimised gait responds to another stiffness.

The sweep (stiffness_sweep.sweep) re-optimises the controller at every stiffness, so its feature lines mix two
things: what a stiffer AFO does to the same gait (mechanics and the reflexes' response to it) and how the optimiser
adapts the gait. Here the best round-2 gait of each stiffness (comparison/rounds.csv) is simulated, without
re-optimising, with the AFO at every stiffness of the sweep (0-7 N m/deg); the diagonal is the sweep's own
result, which must give its recorded fitness. Per gait, the lines of the peak dorsiflexion and the peak knee
extension in stance (the thesis's sign: extension positive) against stiffness, over the stiffnesses at which it
walks the full 10 s. If the fixed gaits' knee extends more with stiffness (the thesis's sign) while the
re-optimised series does not, the sweep's opposite knee slope is the optimiser's adaptation, not the plant's
response.

The table goes into docs/studies/afo_stiffness_pf_weakness.md between its markers, the numbers into
comparison/fixed_controller.csv (a test re-derives the table from it). Run from anywhere after the sweep:
python scenarios/studies/afo_stiffness_pf_weakness/fixed_controller.py [--table-only]
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import compare  # noqa: E402  (the study's own table: rows, feature columns, the docs' path)

CSV = compare.RESULTS / "fixed_controller.csv"
BEGIN, END = "<!-- fixed_controller.py: table begin -->", "<!-- fixed_controller.py: table end -->"
STIFFNESS = "CmaOptimizer.SimulationObjective.ModelMuJoCo.LinearAfo.stiffness"
FIRST = ["gait", "gait_stiffness", "stiffness", "fitness", "sim_time", "fell", "cost_of_transport"]
DORSIFLEXION, KNEE = "r.peak_ankle_dorsiflexion", "r.peak_knee_extension_stance"
ANKLE_POWER, KNEE_MOMENT = "r.peak_ankle_power", "r.peak_knee_flexion_moment_stance"


def best_round2(rows: list[dict]) -> dict[float, dict]:
    """Per stiffness, the round-2 row with the best (lowest) fitness."""
    from scone_py.analysis.fits import best_per_value

    return {r[compare.X]: r for r in best_per_value([r for r in rows if int(r["round"]) == 2], compare.X)}


def simulate(log=print) -> list[dict]:
    """Every best round-2 gait at every stiffness of the sweep, a row each, into comparison/fixed_controller.csv."""
    from scone_py.core.environment import refit_agrees
    from scone_py.studies.report import write_rows_csv
    from scone_py.studies.sweep import evaluate_row, load_spec, results_folder, run_environments, sweep_folder

    folder = sweep_folder(load_spec(compare.SWEEP), None)
    gaits = best_round2(compare.load_rows(evaluate=False))
    out = []
    for k, g in sorted(gaits.items()):
        found = results_folder(folder / "runs" / g["run"] / "round2")
        for s in sorted(gaits):
            log(f"gait of stiffness {k:g} ({g['run']}) with the AFO at {s:g} N m/deg")
            row = evaluate_row(found / "config.scone", found / g["par"], overrides=[f"{STIFFNESS}={s}"])
            if s == k and not refit_agrees(g["fitness"], row["fitness"], run_environments(found.parent.parent))[0]:
                raise SystemExit(f"{g['run']}: fitness {row['fitness']!r}, recorded {g['fitness']!r}")
            out.append({"gait": g["run"], "gait_stiffness": k, "stiffness": s, **row})
    write_rows_csv(out, CSV, FIRST)
    return out


def load() -> list[dict]:
    from scone_py.studies.report import read_rows_csv

    return read_rows_csv(CSV, text=("gait",))


def lines(rows: list[dict]) -> list[dict]:
    """Per gait, the lines of the cost of transport, the dorsiflexion and the knee extension over the stiffnesses at
    which it walks the 10 s."""
    from scone_py.analysis.fits import fit_rows

    out = []
    for k in sorted({r["gait_stiffness"] for r in rows}):
        mine = [r for r in rows if r["gait_stiffness"] == k]
        walks = [r for r in mine if not r["fell"]]
        flipped = [{**r, KNEE: -r[KNEE]} for r in walks]  # the thesis's sign: extension positive
        out.append({"gait_stiffness": k, "gait": mine[0]["gait"], "walks": [r["stiffness"] for r in walks],
                    "of": len(mine), "cot": fit_rows(walks, "stiffness", "cost_of_transport", 1),
                    "dorsiflexion": fit_rows(walks, "stiffness", DORSIFLEXION, 1),
                    "knee_extension": fit_rows(flipped, "stiffness", KNEE, 1),
                    # the thesis fits the ankle power over 1-7 N m/deg (compare.FEATURES' x_min)
                    "ankle_power": fit_rows(walks, "stiffness", ANKLE_POWER, 1, x_min=1.0),
                    "knee_flexion_moment": fit_rows(walks, "stiffness", KNEE_MOMENT, 1)})
    return out


def _num(value, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.{digits}f}"


def table(rows: list[dict]) -> str:
    """Markdown: per gait, where it walks and its two lines; then the sweep's own (re-optimised) lines."""
    out = ["| gait (best round 2 at) | walks 10 s at (N m/deg) | CoT: slope (J/(kg m) per N m/deg), R^2 "
           "| peak dorsiflexion: slope (deg per N m/deg), R^2 "
           "| peak knee extension in stance: slope (deg per N m/deg), R^2 "
           "| peak total ankle power: slope (W/kg per N m/deg, over 1-7), R^2 "
           "| peak internal knee flexion moment in stance: slope (N m/kg per N m/deg), R^2 |",
           "|---|---|---|---|---|---|---|"]

    def fitted(f: dict) -> str:
        return f"{_num(f.get('slope'))}, {_num(f.get('r2'))}" if f.get("coefficients") is not None else "-"

    for g in lines(rows):
        walks = " ".join(f"{s:g}" for s in g["walks"]) or "none"
        out.append(f"| {g['gait_stiffness']:g} N m/deg ({g['gait']}) | {walks} ({len(g['walks'])} of {g['of']}) "
                   f"| {fitted(g['cot'])} | {fitted(g['dorsiflexion'])} | {fitted(g['knee_extension'])} "
                   f"| {fitted(g['ankle_power'])} | {fitted(g['knee_flexion_moment'])} |")
    sweep = compare.analysis(compare.load_rows(evaluate=False))["rounds"]["2"]
    out.append(f"| the sweep, re-optimised at each stiffness (round 2) | | (quadratic: optimum "
               f"{_num(sweep['cot'].get('optimum'))}) | {fitted(sweep['dorsiflexion'])} "
               f"| {fitted(sweep['knee_extension'])} | {fitted(sweep['ankle_power'])} "
               f"| {fitted(sweep['knee_flexion_moment'])} |")
    thesis = compare.THESIS
    out.append(f"| the thesis (001 Tables 3.1, 3.3) | | (quadratic: optimum {_num(thesis['optimum'])}) | "
               + " | ".join(f"{_num(thesis[k][0])}, {_num(thesis[k][1])}"
                            for k in ("dorsiflexion", "knee_extension", "ankle_power", "knee_flexion_moment"))
               + " |")
    return "\n".join(out) + "\n"


def main() -> None:
    from scone_py.studies.report import replace_marked

    if "--table-only" not in sys.argv:
        simulate()
    replace_marked(compare.DOC, BEGIN, END, table(load()))
    print(table(load()))


if __name__ == "__main__":
    main()

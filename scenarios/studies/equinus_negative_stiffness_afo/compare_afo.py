"""Seed 002's AFO runs on each case's deepest walking level (afo_mild_case1.sweep, afo_mild_case2.sweep), beside the
thesis's AFO results (section 3.3).

Per case: the level's own gait without an AFO (the chain's run that the AFO runs start from), then each AFO run
(the moment law AFO1 and the point-to-point force of the thesis, each on or off; both off leaves the AFO's masses
and hinge, the control of its springs), then the controlled runs of the AFO's parts (afo_mild_parts_case1/2.sweep:
the hinge's dorsiflexion stop at 20 deg or out of reach, the AFO's masses or none, no spring). Each run's best
.par is simulated again (it must give its recorded fitness: to the last bit in the numeric environment it was made
in, to scone_py.core.environment.REFIT_TOLERANCE elsewhere). Columns: whether it walks the 10 s, the fitness, the
speed; the right ankle over the mean gait cycle (deg, dorsiflexion positive): the largest plantarflexion, the
largest dorsiflexion, the range of motion and the angle at initial contact; the peak of each AFO part's mean
moment over the right stride (N m, dorsiflexing positive); and the thesis's validation metrics against SCONE
Studio's norms (RMSE in units of the norm's SD and the normalised cross-correlation, both legs' mean curve:
scone_py.analysis.report) for the hip, knee and ankle
angles and the vertical GRF.

Writes compare_afo.csv, and from that CSV alone (so a test can re-derive them) the two tables of
docs/studies/equinus_negative_stiffness_afo.md between its markers, and a figure per case. Run after the sweeps:
python compare_afo.py
"""
from __future__ import annotations

import functools
import json
from pathlib import Path

HERE = Path(__file__).resolve().parent
CSV = HERE / "compare_afo.csv"
DOC = HERE.parents[2] / "docs" / "studies" / "equinus_negative_stiffness_afo.md"
BEGIN, END = "<!-- compare_afo.py: table begin -->", "<!-- compare_afo.py: table end -->"
#: per case: its label, its sweeps in order (the AFO runs from the level's gait, the controlled runs of the AFO's
#: parts, the masses reached in thirds, the springs from the last of those), the chain run its AFO runs start from
#: (sweep stem, run id), the level
CASES = (("case1", ("afo_mild_case1", "afo_mild_parts_case1", "afo_mass_chain_case1", "afo_springs_case1"),
          ("case1_fine", "gas_l0=0.0374_seed1"), "GAS optimal fibre length 0.0374 m"),
         ("case2", ("afo_mild_case2", "afo_mild_parts_case2", "afo_mass_chain_case2",
                    "afo_mass_chain_case2_hinge_first", "afo_springs_case2"),
          ("case2_fine_seeds", "seed2"), "TA 1184.25 N, GAS / SOL a_min 0.0833 / 0.0417"))
#: an AFO run's label from its varied values (the moment law's c1, the force law's a)
CONDITIONS = {(0.0, 0.0): "masses and hinge", (2.465, 0.0): "moment (AFO1)", (0.0, 6.131e-5): "force (thesis)",
              (2.465, 6.131e-5): "moment and force"}
#: a controlled run's label from its varied values (the hinge's dorsiflexion stop [deg], the AFO's two masses [kg]),
#: both springs off
PARTS = {(20.0, "0.5;0.2"): "parts: stop at 20 deg, 0.7 kg", (20.0, "1e-6;1e-6"): "parts: stop at 20 deg, no masses",
         (60.0, "0.5;0.2"): "parts: no stop, 0.7 kg", (60.0, "1e-6;1e-6"): "parts: no stop, no masses"}
#: a mass chain level's label from its varied value (the two masses [kg]), hinge on, springs off
MASSES = {"0.1667;0.0667": "masses 1/3 (chained)", "0.3333;0.1333": "masses 2/3 (chained)",
          "0.5;0.2": "masses 3/3 (chained)"}
#: what a row's ankle changes are taken against besides the gait without an AFO: the spring runs from the chained
#: masses against the chain's last level (the last walking row with the full masses), the others against the
#: masses and hinge alone from the level's gait
def label(stem: str, values: dict) -> str:
    """The condition of a run, from its sweep and its varied values."""
    if stem.startswith("afo_mass_chain"):
        return MASSES[str(values["afo_masses"])] + (", from the hinge-adapted gait" if "hinge_first" in stem else "")
    if "afo_moment_c1" in values:
        what = CONDITIONS[(float(values["afo_moment_c1"]), float(values["afo_force_a"]))]
        if not stem.startswith("afo_springs"):
            return what
        return "chained masses, then no spring (the control)" if what == "masses and hinge" else \
            f"chained masses, then {what}"
    return PARTS[(float(values["afo_hinge_max"]), str(values["afo_masses"]))]


#: the thesis's AFO results (section 3.3, the point-to-point AFO; its runs walked less than 5 s): per case, the change
#: of the largest plantarflexion, of the largest dorsiflexion and of the ankle's range of motion [deg]
THESIS = {"case1": (-3.2, +5.4, +2.2), "case2": (-19.2, -15.6, -34.8)}
DEVICES = ("afo_moment_r", "afo_force_r", "afo_hinge_r")
CURVES_USED = ("Hip angle", "Knee angle", "Ankle angle", "GRF")
TEXT = ("case", "condition", "run", "sweep")
ANKLE = ("max_plantarflexion", "max_dorsiflexion", "ankle_rom", "ankle_at_initial_contact")

#: per case, (label, analyze result) for the figures (filled by evaluate_all)
CURVES: dict = {}


@functools.cache
def norms() -> list:
    """SCONE Studio's norms from ../shared (none where they are absent)."""
    from scone_py.analysis.norms import load_norms

    path = HERE.parents[3] / "shared" / "scone" / "gaitanalysis" / "default.zml"
    return load_norms(path) if path.is_file() else []


def condition(scenario: Path, par: Path, curves: list, label: str) -> dict:
    """The gait, the right ankle, the AFO's moments and the validation metrics of one .par on its scenario."""
    from scone_py.analysis.inverse_dynamics import model_info
    from scone_py.analysis.report import analyze
    from scone_py.api import evaluate

    ev = evaluate(scenario, par=par)
    a = analyze(ev.channels, norms(), model_info(scenario))
    if a.get("joints") and not ev.fell:  # the figures show gaits, not a fall's few strides
        curves.append((label, a))
    row = {"fitness": ev.fitness, "sim_time": ev.sim_time, "walks": not ev.fell, "speed": ev.speed}
    ankle = a.get("joints", {}).get("ankle_angle_r")
    if ankle is not None:
        angle = ankle["angle"]
        row.update(max_plantarflexion=-min(angle), max_dorsiflexion=max(angle), ankle_rom=max(angle) - min(angle),
                   ankle_at_initial_contact=angle[0])
    for name in DEVICES:
        device = a["devices"].get(name, {})
        if "peak_moment" in device:
            row[f"{name}.peak_moment"] = device["peak_moment"]
    for title in CURVES_USED:
        curve = a["curves"].get(title, {})
        if "rmse_sd" in curve:
            key = title.lower().replace(" ", "_")
            row[f"{key}.rmse_sd"], row[f"{key}.ncc"] = curve["rmse_sd"], curve["correlation"]
    return row


def _checked(folder: Path, run_id: str, row: dict) -> dict:
    from scone_py.studies.report import checked_row
    from scone_py.studies.sweep import run_environments

    recorded = json.loads((folder / "runs" / run_id / "summary.json").read_text())["fitness"]
    return checked_row(run_id, row, recorded, run_environments(folder / "runs" / run_id))


def evaluate_all() -> list[dict]:
    from scone_py.studies.sweep import best_par, load_spec, results_folder, sweep_folder

    rows = []
    for case, stems, (start_stem, start_run), _ in CASES:
        curves = CURVES[case] = []
        start = sweep_folder(load_spec(HERE / f"{start_stem}.sweep"), None)
        found = results_folder(start / "runs" / start_run / "round1")
        row = condition(found / "config.scone", best_par(found), curves, "no AFO")
        rows.append({"case": case, "condition": "no AFO", "run": f"{start_stem}_sweep/runs/{start_run}",
                     "sweep": start_stem,
                     **_checked(start, start_run, row)})
        for stem in stems:
            if not (HERE / f"{stem}.sweep").is_file():  # a stage not set up yet
                continue
            spec = load_spec(HERE / f"{stem}.sweep")
            folder = sweep_folder(spec, None)
            for run in spec.runs():
                found = results_folder(folder / "runs" / run.id / "round1")
                if found is None or not (folder / "runs" / run.id / "summary.json").is_file():
                    continue
                what = label(stem, run.values)
                shown = curves if "parts" not in stem else []  # the figure: the AFO runs, not their controls
                row = condition(found / "config.scone", best_par(found), shown, what)
                rows.append({"case": case, "condition": what, "run": f"{stem}_sweep/runs/{run.id}", "sweep": stem,
                             **_checked(folder, run.id, row)})
    return rows


def write_csv(rows: list[dict]) -> None:
    from scone_py.studies.report import write_rows_csv

    write_rows_csv(rows, CSV, list(TEXT))


def read_csv() -> list[dict]:
    from scone_py.studies.report import read_rows_csv

    return read_rows_csv(CSV, TEXT)


def _num(v, digits: int = 1) -> str:
    return "-" if v in ("", None) else f"{v:.{digits}f}"


def table(rows: list[dict]) -> str:
    """Two tables (a row that falls shows only its fall: the few strides before it are not a gait, though the CSV
    keeps their numbers): per case and condition the gait, the right ankle (with the change against the case's gait
    without an AFO and, after a semicolon, against the row's control where it walks: the AFO's masses and hinge
    alone, or for the spring runs after the chained masses that chain's last level) and the AFO's peak moments, then
    the thesis's changes; and the validation metrics against the norms."""
    lines = ["| case | condition | walks 10 s | fitness | speed [m/s] | max plantarflexion [deg] | max dorsiflexion "
             "[deg] | ankle ROM [deg] | ankle at initial contact [deg] | AFO moment law, peak [N m] | AFO force law, "
             "peak [N m] | AFO hinge, peak [N m] |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    def ankle(r: dict, key: str, base: dict | None, control: dict | None) -> str:
        if r.get(key) in ("", None) or not r["walks"]:  # a fall's few strides are not a gait (the CSV has them)
            return "-"
        if r is base:
            return _num(r[key])
        against = [f"{r[key] - ref[key]:+.1f}" for ref in (base, control) if ref is not None and ref is not r]
        return f"{_num(r[key])} ({'; '.join(against)})" if against else _num(r[key])

    for case, _, _, level in CASES:
        mine = [r for r in rows if r["case"] == case]
        base = next((r for r in mine if r["condition"] == "no AFO" and r["walks"]), None)
        chained = [c for c in mine if c["condition"].startswith(MASSES["0.5;0.2"]) and c["walks"]]
        for r in mine:
            control = (chained[-1] if chained else None) if r["sweep"].startswith("afo_springs") else \
                next((c for c in mine if c["condition"] == "masses and hinge" and c["walks"]), None)
            sim = "yes" if r["walks"] else f"no ({r['sim_time']:.2f} s)"
            label = f"{r['condition']} ({level})" if r["condition"] == "no AFO" else r["condition"]
            lines.append(f"| {case} | {label} | {sim} | {r['fitness']:.3f} | {r['speed']:.3f} | "
                         + " | ".join(ankle(r, k, base, control) for k in ANKLE) + " | "
                         + " | ".join(_num(r.get(f"{d}.peak_moment") if r["walks"] else None, 2) for d in DEVICES)
                         + " |")
        pf, df, rom = THESIS[case]
        lines.append(f"| {case} | the thesis's point-to-point AFO on its {case.replace('case', 'Case ')} (walked < 5 "
                     f"s) | no | | | ({pf:+.1f}) | ({df:+.1f}) | ({rom:+.1f}) | | | | |")
    lines += ["", "| case | condition | " + " | ".join(f"{t} RMSE [SD] | {t} NCC" for t in CURVES_USED) + " |",
              "|---|---|" + "---|---|" * len(CURVES_USED)]
    for r in rows:
        cells = []
        for title in CURVES_USED:
            key = title.lower().replace(" ", "_")
            cells += [_num(r.get(f"{key}.rmse_sd") if r["walks"] else None, 2),
                      _num(r.get(f"{key}.ncc") if r["walks"] else None, 2)]
        lines.append(f"| {r['case']} | {r['condition']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_doc(text: str) -> None:
    from scone_py.studies.report import replace_marked

    replace_marked(DOC, BEGIN, END, text)


def figures() -> list[Path]:
    """Per case the right leg's joint angles, moments and powers and the vertical GRF over the gait cycle, the
    case's gait without an AFO and each AFO run (SCONE Studio's norms where they have the channel): 002 Figure 3.9."""
    from scone_py.analysis import plots
    from scone_py.analysis.inverse_dynamics import model_info

    mass = model_info(HERE / "afo_on_case.scone").mass
    out = []
    for case, _, _, level in CASES:
        curves = CURVES.get(case, [])
        if len(curves) > 1:
            out.append(plots.curves_by_value(curves, HERE / f"afo_mild_{case}.png", mass, norms(),
                                             f"{case} ({level}): without an AFO and with each AFO", "condition"))
    return out


def main() -> None:
    """The CSV from the runs, then the tables and figures (the tables from the CSV alone)."""
    write_csv(evaluate_all())
    write_doc(text := table(read_csv()))
    print(text + "".join(f"wrote {path}\n" for path in figures()))


if __name__ == "__main__":
    main()

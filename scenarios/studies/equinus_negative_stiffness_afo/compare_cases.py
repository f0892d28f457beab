"""Seed 002's alteration chains, level by level, from case1_gas_shortening.sweep and
case2_ta_weakness_overactivity.sweep, and their finer continuations case1_fine.sweep and case2_fine.sweep: per level
the best .par simulated again (it must give its recorded fitness: to the last bit in the numeric environment the
level was made in, to scone_py.core.environment.REFIT_TOLERANCE elsewhere) and, with the unimpaired gait for
reference, whether it walks the scenario's 10 s, its speed, and the right ankle over the mean gait cycle (deg,
dorsiflexion positive): the largest plantarflexion, the largest dorsiflexion, the range of motion and the angle at
initial contact (a plantarflexed ankle there is 002's toe strike, its equinus feature).

Writes compare_cases.csv, and from that CSV alone (so a test can re-derive it) the table of
docs/studies/equinus_negative_stiffness_afo.md between its markers. Run after (or during) the sweeps:
python compare_cases.py
"""
from __future__ import annotations

import functools
import json
from pathlib import Path

HERE = Path(__file__).resolve().parent
CSV = HERE / "compare_cases.csv"
DOC = HERE.parents[2] / "docs" / "studies" / "equinus_negative_stiffness_afo.md"
BEGIN, END = "<!-- compare_cases.py: table begin -->", "<!-- compare_cases.py: table end -->"
CHAINS = (("case1", "case1_gas_shortening", "right GAS optimal fibre length [m]"),
          ("case2", "case2_ta_weakness_overactivity", "right TA force [N]; GAS, SOL minimum activation"),
          # the same chains in steps of a third, from their last walking level (stopped where a level falls)
          ("case1 fine", "case1_fine", "right GAS optimal fibre length [m], steps of a third"),
          ("case2 fine", "case2_fine", "right TA force [N]; GAS, SOL minimum activation, steps of a third"),
          # Case 2's finer chain from its seed-2 gait, two seeds a level, each level from the better one
          ("case2 best", "case2_fine_best", "right TA force [N]; GAS, SOL minimum activation, best of two seeds"))
#: the controlled reference: the unimpaired model optimised as a level is (asymmetric controller, 300 generations)
REFERENCE = (("reference", "unimpaired_asymmetric", "the unimpaired model, asymmetric controller"),
             # the controlled runs of a chain's first failing level, with 1500 generations instead of 300
             ("case1 long", "case1_step3_long", "Case 1's third level, 1500 generations"),
             ("case2 long", "case2_step2_long", "Case 2's second step, 1500 generations"),
             # the first falling level of each finer chain again, with other random seeds
             ("case1 fine seeds", "case1_fine_seeds", "Case 1's finer chain at 0.0357 m, seeds 2 and 3"),
             ("case2 fine seeds", "case2_fine_seeds", "Case 2's finer chain at its second level, seeds 2 and 3"),
             # Case 2's three alterations one at a time at its failing level; Case 1's failing level with seeds 4, 5
             ("case2 alone", "case2_single", "one of Case 2's alterations at TA -30 %, the others at -25 %"),
             ("case1 more seeds", "case1_more_seeds", "Case 1's finer chain at 0.0357 m, seeds 4 and 5"),
             # both Cases' failing levels, each time without one constraint of the objective (controlled runs)
             ("case2 without", "case2_constraints", "Case 2 at TA -30 % without the speed floor or the stride range"),
             ("case1 without", "case1_constraints", "Case 1 at 0.0357 m without the speed floor or the stride range"),
             # Case 2's failing level with the right gastrocnemius at 0.85 of its force (evidence, not a setting)
             ("case2 weaker GAS", "case2_gas_force", "Case 2 at TA -30 % with the right GAS force x 0.85"))
TEXT = ("chain", "level", "run")


#: per chain, (label, analyze result) of the unimpaired gait and each level, for the figures (filled by evaluate_all)
CURVES: dict = {}


@functools.cache
def norms() -> list:
    """SCONE Studio's norms from ../shared (none where they are absent)."""
    from scone_py.analysis.norms import load_norms

    path = HERE.parents[3] / "shared" / "scone" / "gaitanalysis" / "default.zml"
    return load_norms(path) if path.is_file() else []


def condition(scenario: Path, par: Path, curves: list | None = None, label: str = "") -> dict:
    from scone_py.analysis.inverse_dynamics import model_info
    from scone_py.analysis.report import analyze
    from scone_py.api import evaluate

    ev = evaluate(scenario, par=par)
    a = analyze(ev.channels, norms(), model_info(scenario))
    if curves is not None and a.get("joints"):
        curves.append((label, a))
    row = {"fitness": ev.fitness, "sim_time": ev.sim_time, "walks": not ev.fell, "speed": ev.speed,
           "stride_length": a["gait"].get("stride_length")}
    ankle = a.get("joints", {}).get("ankle_angle_r")
    if ankle is not None:
        angle = ankle["angle"]
        row.update(max_plantarflexion=-min(angle), max_dorsiflexion=max(angle), ankle_rom=max(angle) - min(angle),
                   ankle_at_initial_contact=angle[0])
    return row


def evaluate_all() -> list[dict]:
    from scone_py.studies.report import checked_row
    from scone_py.studies.sweep import best_par, load_spec, results_folder, run_environments, sweep_folder

    unimpaired: list = []
    rows = [{"chain": "unimpaired", "level": "", "run": "",
             **condition(HERE / "unimpaired.scone", HERE / "init" / "unimpaired.par", unimpaired, "unimpaired")}]
    for chain, stem, _ in REFERENCE + CHAINS:
        spec = load_spec(HERE / f"{stem}.sweep")
        folder = sweep_folder(spec, None)
        # each chain's figure: the unimpaired gait, the reference (when it has run), then the levels
        CURVES[chain] = list(unimpaired) if chain in ("reference", "case1 long", "case2 long", "case1 fine seeds",
                                                      "case2 fine seeds") \
            else list(CURVES.get("reference", unimpaired))
        for run in spec.runs():
            found = results_folder(folder / "runs" / run.id / "round1")
            summary = folder / "runs" / run.id / "summary.json"
            if found is None or not summary.is_file():
                continue
            label = str(next(iter(run.values.values()), "")).replace(";", " / ") or chain
            if spec.file.stem.endswith(("_long", "_seeds", "_constraints", "_gas_force")):
                label = chain
            if len(spec.seeds) > 1:
                label += f" (seed {run.seed})"
            row = condition(found / "config.scone", best_par(found), CURVES[chain], label)
            # the level's result is its recorded fitness; the re-evaluation must give it (exactly in the numeric
            # environment it was made in; scone_py.core.environment)
            row = checked_row(run.id, row, json.loads(summary.read_text())["fitness"],
                              run_environments(folder / "runs" / run.id))
            # a chain's level is its varied value; a controlled run's, the alterations its sweep file sets (and, for
            # a varied objective setting, "name=value" after them)
            altered = ";".join(o.split("=", 1)[1] for o in spec.overrides if ".Properties." in o)
            level = next(iter(run.values.values()), "")
            if level and not any(".Properties." in prop for _, prop, _ in spec.varied):
                # objective settings: each property's last two keys and its value
                props = spec.varied[0][1].split(";")
                level = altered + ";" + ", ".join(f"{'.'.join(k.split('.')[-2:])}={v}"
                                                  for k, v in zip(props, str(level).split(";")))
            level = level or altered
            rows.append({"chain": chain, "level": str(level), "run": run.id, **row})
    return rows


def write_csv(rows: list[dict]) -> None:
    from scone_py.studies.report import write_rows_csv

    write_rows_csv(rows, CSV, list(TEXT))


def read_csv() -> list[dict]:
    from scone_py.studies.report import read_rows_csv

    return read_rows_csv(CSV, TEXT)


def _deg(v) -> str:
    return "-" if v in ("", None) else f"{v:.1f}"


def table(rows: list[dict]) -> str:
    """Per chain and level (the unimpaired gait first): the gait and the right ankle, with the change of each ankle
    number against the unimpaired gait and, after a semicolon, against the controlled reference (when it walks)."""
    base = next(r for r in rows if r["chain"] == "unimpaired")
    ref = next((r for r in rows if r["chain"] == "reference" and r.get("walks")), None)
    lines = ["| chain | level | walks 10 s | fitness | speed [m/s] | max plantarflexion [deg] | max dorsiflexion [deg] "
             "| ankle ROM [deg] | ankle at initial contact [deg] |", "|---|---|---|---|---|---|---|---|---|"]

    def ankle(r: dict, key: str) -> str:
        if r.get(key) in ("", None):
            return "-"
        if r is base:
            return _deg(r[key])
        against = f"{r[key] - base[key]:+.1f}"
        if ref is not None and r is not ref and r["chain"] not in ("reference",):
            against += f"; {r[key] - ref[key]:+.1f}"
        return f"{_deg(r[key])} ({against})"

    for r in rows:
        sim = "yes" if r["walks"] else f"no ({r['sim_time']:.2f} s)"
        level = r["level"].replace(";", " / ") if r["level"] else "-"
        lines.append(f"| {r['chain']} | {level} | {sim} | {r['fitness']:.3f} | {r['speed']:.3f} | "
                     + " | ".join(ankle(r, k) for k in ("max_plantarflexion", "max_dorsiflexion", "ankle_rom",
                                                           "ankle_at_initial_contact")) + " |")
    return "\n".join(lines) + "\n"


def write_doc(text: str) -> None:
    from scone_py.studies.report import replace_marked

    replace_marked(DOC, BEGIN, END, text)


def figures() -> list[Path]:
    """Per chain the right leg's joint angles, moments and powers and the vertical GRF over the gait cycle, the
    unimpaired gait and every level (SCONE Studio's norms where they have the channel): 002 Figures 3.3-3.6."""
    from scone_py.analysis import plots
    from scone_py.analysis.inverse_dynamics import model_info

    mass = model_info(HERE / "unimpaired.scone").mass
    out = []
    for chain, _, what in CHAINS:
        curves = CURVES.get(chain, [])
        if len(curves) > 1:
            out.append(plots.curves_by_value(curves, HERE / f"{chain.replace(' ', '_')}_levels.png", mass, norms(),
                                             f"{chain}: the unimpaired gait and each level ({what})", "level"))
    return out


def main() -> None:
    write_csv(evaluate_all())
    text = table(read_csv())
    write_doc(text)
    print(text)
    for path in figures():
        print("wrote", path)


if __name__ == "__main__":
    main()

"""Seed 002 on the thesis's own model (Human0914; the study README, "The thesis's own model"), level by level: SCONE
1.x's Tutorial 4a gait the runs start from, step 1's continuation levels (unimpaired_f0914.sweep: the ankle velocity
limits' weight 0.001, 0.01, then the thesis's 0.1) and the Case 1 and Case 2 chains on altered_f0914.scone
(case1_f0914.sweep, case2_f0914.sweep), each finished level's best .par simulated again as compare_cases.py does
(it must give its recorded fitness). The ankle numbers are the right ankle's mean gait cycle (deg, dorsiflexion
positive); the changes in brackets are against step 1's last finished level, the thesis's unimpaired gait on its
own model (its objective verbatim). A second table has the thesis's validation metrics of each walking gait against
SCONE Studio's norms (RMSE in the norms' SDs and the normalised cross-correlation of the hip, knee and ankle angles
and the vertical GRF over the gait cycle; compare_afo.py computes them), beside 002's Table 3.1 for its unimpaired
gait (against Bovi et al. 2011's data; SCONE's norms have no joint moments).

Writes compare_f0914.csv, and from that CSV alone (a test re-derives it) the table between this script's markers in
docs/studies/equinus_negative_stiffness_afo.md. Run after (or during) the sweeps: python compare_f0914.py
"""
from __future__ import annotations

import importlib.util
import json
from pathlib import Path

HERE = Path(__file__).resolve().parent
CSV = HERE / "compare_f0914.csv"
DOC = HERE.parents[2] / "docs" / "studies" / "equinus_negative_stiffness_afo.md"
BEGIN, END = "<!-- compare_f0914.py: table begin -->", "<!-- compare_f0914.py: table end -->"
#: (chain, sweep file stem, what its level is), in the order the runs are made
CHAINS = (("step 1", "unimpaired_f0914", "the ankle DofMeasure's weight"),
          ("case1", "case1_f0914", "right GAS optimal fibre length [m]"),
          ("case2", "case2_f0914", "right TA force [N]; GAS, SOL minimum activation"),
          # the controlled chains: each level with the scenario's own stds around its start (init use_std = 0)
          ("case1 wide", "case1_f0914_wide", "right GAS optimal fibre length [m]"),
          ("case2 wide", "case2_f0914_wide", "right TA force [N]; GAS, SOL minimum activation"),
          ("case1 wide seeds", "case1_f0914_wide_seeds", "the seed, at Case 1's first level (0.081 m)"),
          # and at 17 x the previous level's final stds (the first level at the H0914v3 chains' first width)
          ("case1 mid", "case1_f0914_mid", "right GAS optimal fibre length [m]"),
          ("case2 mid", "case2_f0914_mid", "right TA force [N]; GAS, SOL minimum activation"),
          # every level at std 0.025 x |start value| (init use_std = 0): Case 1 in thirds of the step, and Case 2's
          # steps 3 and 4 from the _mid chain's step-2 gait
          ("case1 fine", "case1_f0914_fine", "right GAS optimal fibre length [m]"),
          ("case2 steps 3-4", "case2_f0914_steps34", "right TA force [N]; GAS, SOL minimum activation"))
START = ("SCONE 1.x gait", HERE / "unimpaired_f0914.scone", HERE / "init" / "f0914_gait10.par")
TEXT = ("chain", "level", "run")
ANKLE = ("max_plantarflexion", "max_dorsiflexion", "ankle_rom", "ankle_at_initial_contact")


#: 002 Table 3.1, the unimpaired gait against Bovi et al. 2011: (RMSE [SD], NCC) per curve this table has
THESIS_TABLE_3_1 = {"Hip angle": (0.02, 0.99), "Knee angle": (0.72, 0.95), "Ankle angle": (1.23, 0.33),
                    "GRF": (0.19, 0.98)}


def _afo_script():
    """compare_afo.py beside this file: its evaluation of a gait (the right ankle and the validation metrics)."""
    spec = importlib.util.spec_from_file_location("seed002_compare_afo", HERE / "compare_afo.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def evaluate_all() -> list[dict]:
    from scone_py.studies.report import checked_row
    from scone_py.studies.sweep import best_par, load_spec, results_folder, run_environments, sweep_folder

    afo = _afo_script()
    name, scenario, par = START
    rows = [{"chain": name, "level": "", "run": "", **afo.condition(scenario, par, [], name)}]
    for chain, stem, _ in CHAINS:
        if not (HERE / f"{stem}.sweep").is_file():
            continue
        spec = load_spec(HERE / f"{stem}.sweep")
        folder = sweep_folder(spec, None)
        for run in spec.runs():
            found = results_folder(folder / "runs" / run.id / "round1")
            summary = folder / "runs" / run.id / "summary.json"
            if found is None or not summary.is_file():
                continue
            row = afo.condition(found / "config.scone", best_par(found), [], run.id)
            row = checked_row(run.id, row, json.loads(summary.read_text())["fitness"],
                              run_environments(folder / "runs" / run.id))
            level = str(next(iter(run.values.values()), f"seed {run.seed}"))  # a sweep of seeds: the seed
            rows.append({"chain": chain, "level": level, "run": run.id, **row})
    return rows


def write_csv(rows: list[dict]) -> None:
    from scone_py.studies.report import write_rows_csv

    write_rows_csv(rows, CSV, list(TEXT))


def read_csv() -> list[dict]:
    from scone_py.studies.report import read_rows_csv

    return read_rows_csv(CSV, TEXT)


def unimpaired(rows: list[dict]) -> dict | None:
    """Step 1's last finished level when it walks: the unimpaired gait the chains are compared with."""
    step1 = [r for r in rows if r["chain"] == "step 1"]
    return step1[-1] if step1 and step1[-1]["walks"] else None


def table(rows: list[dict]) -> str:
    """Per chain and level (SCONE's gait first): the gait and the right ankle, with the change of each ankle number
    against the unimpaired gait (step 1's last level) in brackets."""
    base = unimpaired(rows)
    lines = ["| chain | level | walks 10 s | fitness | speed [m/s] | max plantarflexion [deg] | max dorsiflexion [deg] "
             "| ankle ROM [deg] | ankle at initial contact [deg] |", "|---|---|---|---|---|---|---|---|---|"]

    def ankle(r: dict, key: str) -> str:
        if r.get(key) in ("", None):
            return "-"
        text = f"{r[key]:.1f}"
        if base is not None and r is not base and r["chain"] != "step 1":
            text += f" ({r[key] - base[key]:+.1f})"
        return text

    for r in rows:
        sim = "yes" if r["walks"] else f"no ({r['sim_time']:.2f} s)"
        level = r["level"].replace(";", " / ") if r["level"] else "-"
        lines.append(f"| {r['chain']} | {level} | {sim} | {r['fitness']:.3f} | {r['speed']:.3f} | "
                     + " | ".join(ankle(r, k) for k in ANKLE) + " |")
    titles = list(THESIS_TABLE_3_1)
    lines += ["", "| chain | level | " + " | ".join(f"{t} RMSE [SD] | {t} NCC" for t in titles) + " |",
              "|---|---|" + "---|---|" * len(titles),
              "| 002 Table 3.1 (the thesis's unimpaired gait, Bovi et al. 2011) | - | "
              + " | ".join(f"{rmse:.2f} | {ncc:.2f}" for rmse, ncc in THESIS_TABLE_3_1.values()) + " |"]
    for r in rows:
        if not r["walks"]:
            continue
        level = r["level"].replace(";", " / ") if r["level"] else "-"
        cells = [_num(r.get(f"{t.lower().replace(' ', '_')}.{m}")) for t in titles for m in ("rmse_sd", "ncc")]
        lines.append(f"| {r['chain']} | {level} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _num(v) -> str:
    return "-" if v in ("", None) else f"{v:.2f}"


def write_doc(text: str) -> None:
    from scone_py.studies.report import replace_marked

    replace_marked(DOC, BEGIN, END, text)


def main() -> None:
    write_csv(evaluate_all())
    text = table(read_csv())
    write_doc(text)
    print(text)


if __name__ == "__main__":
    main()

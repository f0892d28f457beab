"""Seed 000's comparison, from afo_sizes.sweep's results: per condition (no AFO: the healthy gait itself; S, M, L:
the best run over the seeds) the net excitation (area under the excitation curve over a gait cycle) of the right
tibialis anterior, soleus, gastrocnemius and vasti, and the peak plantar-flexing (negative) ankle acceleration the
soleus, the gastrocnemius and the AFO induce over the right gait cycle (M(q)^-1 T, scone-py analyze --induced).
Writes compare_sizes.csv and prints a table. Run from this folder after the sweep: python compare_sizes.py"""
from __future__ import annotations

import csv
import json
from pathlib import Path

from scone_py.analysis.inverse_dynamics import model_info
from scone_py.analysis.report import analyze
from scone_py.api import evaluate
from scone_py.studies.sweep import best_par, results_folder

HERE = Path(__file__).resolve().parent
MUSCLES = ("tib_ant_r", "soleus_r", "gastroc_r", "vasti_r")


def condition(scenario: Path, par: Path, with_afo: bool) -> dict:
    ev = evaluate(scenario, par=par)
    names = list(MUSCLES) + (["afo_r"] if with_afo else [])
    a = analyze(ev.channels, None, model_info(scenario), induced=names)
    row = {"fitness": ev.fitness, "speed": ev.speed, "cost_of_transport": a["gait"].get("cost_of_transport")}
    for m in MUSCLES:
        row[f"{m}.net_excitation"] = a["excitations"][m]["net_excitation"]
    for n in ("soleus_r", "gastroc_r") + (("afo_r",) if with_afo else ()):
        row[f"{n}.peak_ankle_acc"] = min(a["induced_accelerations"][n]["ankle_angle_r"])
    return row


def main() -> None:
    rows = {"none": condition(HERE / "healthy_1.5ms.scone", HERE / "init" / "healthy_1.5ms.par", False)}
    runs = HERE / "afo_sizes_sweep" / "runs"
    for size in ("S", "M", "L"):
        best = None
        for run in sorted(runs.glob(f"size={size}_seed*")):
            summary = run / "summary.json"
            if summary.is_file():
                f = json.loads(summary.read_text())["fitness"]
                if best is None or f < best[0]:
                    best = (f, run)
        if best is None:
            continue
        folder = results_folder(best[1] / "round1")
        rows[size] = condition(folder / "config.scone", best_par(folder), True) | {"run": best[1].name}
    keys = sorted({k for r in rows.values() for k in r})
    with open(HERE / "compare_sizes.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["condition", *keys])
        for name, r in rows.items():
            w.writerow([name, *[r.get(k, "") for k in keys]])
    for name, r in rows.items():
        print(name, {k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.items()})


if __name__ == "__main__":
    main()

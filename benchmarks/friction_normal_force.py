"""How much a sweep's finished gaits depend on the friction's normal force (docs/models.md, "The friction's normal
force"): each finished round's final .par in a sweep's comparison table evaluated again on its own config.scone with
``friction_normal_force = clamped``, against its recorded fitness (made with the default, Simbody's law).

Run: python benchmarks/friction_normal_force.py [--study scenarios/studies/afo_stiffness_pf_weakness] [--rows N]
"""
from __future__ import annotations

import argparse
import csv
from pathlib import Path

from scone_py.api import evaluate

ROOT = Path(__file__).resolve().parents[1]
KEY = "CmaOptimizer.SimulationObjective.ModelMuJoCo.friction_normal_force=clamped"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--study", type=Path, default=ROOT / "scenarios" / "studies" / "afo_stiffness_pf_weakness")
    ap.add_argument("--sweep", default="stiffness_sweep_sweep")
    ap.add_argument("--rows", type=int, default=None, help="only the first N rows of comparison/rounds.csv")
    args = ap.parse_args()
    rows = list(csv.DictReader(open(args.study / "comparison" / "rounds.csv")))[:args.rows]
    changed = fell = 0
    for row in rows:
        folder = args.study / args.sweep / "runs" / row["run"] / f"round{row['round']}"
        configs = sorted(folder.glob("*/config.scone"))
        pars = sorted(p for p in configs[-1].parent.glob("*.par") if p.name[0].isdigit()) if configs else []
        if not pars:
            continue
        ev = evaluate(configs[-1], par=pars[-1], overrides=[KEY], record=False)
        recorded = float(row["fitness"])
        same = abs(ev.fitness - recorded) <= 1e-9 * abs(recorded)  # (the table keeps the optimiser's value)
        changed += not same
        fell += bool(ev.fell)
        change = "the same" if same else f"falls at {ev.sim_time:.2f} s" if ev.fell else \
            f"{100 * (ev.fitness / recorded - 1):+.2f} %"
        print(f"{row['run']} round {row['round']}: recorded {recorded:.10g}, clamped {ev.fitness:.10g} ({change})",
              flush=True)
    print(f"{len(rows)} results: {changed} give another fitness with the clamped normal force, {fell} fall")


if __name__ == "__main__":
    main()

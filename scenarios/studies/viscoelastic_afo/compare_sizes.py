"""Seed 000's comparison, from afo_sizes.sweep's results: per run (each size, the control "none" and each seed) and
for the healthy gait the runs follow ("healthy"), the net excitation (area under the excitation curve over a gait
cycle) of the right tibialis anterior, soleus, gastrocnemius and vasti, and the peak plantar-flexing (most negative)
ankle acceleration the soleus, the gastrocnemius and the AFO induce over the right gait cycle (M(q)^-1 T, scone-py
analyze --induced).

Writes compare_sizes.csv (one row per condition and run) and, from that CSV alone (so a test can re-derive it), the
table and the findings of docs/studies/viscoelastic_afo.md between its markers: per condition the run with the best
fitness; the control's change against the healthy gait (what the re-optimisation alone does); each size's change
against the control (what the orthosis does under the same objective, seeds and generations), and the range over
the seeds. Without a finished control run the sizes are compared with the healthy gait. Run after the sweep:
python compare_sizes.py
"""
from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).resolve().parent
CSV = HERE / "compare_sizes.csv"
DOC = HERE.parents[2] / "docs" / "studies" / "viscoelastic_afo.md"
BEGIN, END = "<!-- compare_sizes.py: table begin -->", "<!-- compare_sizes.py: table end -->"
MUSCLES = ("tib_ant_r", "soleus_r", "gastroc_r", "vasti_r")
SIZES = ("S", "M", "L")
#: the control condition: the same re-optimisation with an orthosis that applies no moment
CONTROL = "none"


def condition(scenario: Path, par: Path, with_afo: bool) -> dict:
    from scone_py.analysis.inverse_dynamics import model_info
    from scone_py.analysis.report import analyze
    from scone_py.api import evaluate

    ev = evaluate(scenario, par=par)
    names = list(MUSCLES) + (["afo_r"] if with_afo else [])
    a = analyze(ev.channels, None, model_info(scenario), induced=names)
    row = {"fitness": ev.fitness, "speed": ev.speed, "cost_of_transport": a["gait"].get("cost_of_transport")}
    for m in MUSCLES:
        row[f"{m}.net_excitation"] = a["excitations"][m]["net_excitation"]
    for n in ("soleus_r", "gastroc_r") + (("afo_r",) if with_afo else ()):
        row[f"{n}.peak_ankle_acc"] = min(a["induced_accelerations"][n]["ankle_angle_r"])
    if with_afo:
        row.update(afo_moment_by_phase(ev.channels))
        row.update(law_moments_by_phase(ev.channels))
    return row


#: the AFO moment statistics start here [s], after the first steps (the net excitations drop the first two cycles)
PHASE_START = 2.0


#: the laws applied, open loop, to each run's recorded right-ankle motion: each size's Table 1 coefficients, and M's
#: with its negative-velocity or its positive-velocity set (a, b, c, d) replaced by S's
LAW_VARIANTS = ("S", "M", "L", "M_neg_from_S", "M_pos_from_S")


def _law_coefficients(variant: str) -> list[float]:
    from scone_py.scenario.blocks.device_presets import VISCOELASTIC

    if variant in VISCOELASTIC:
        return list(VISCOELASTIC[variant])
    m, s = VISCOELASTIC["M"], VISCOELASTIC["S"]
    return list(s[:4] + m[4:]) if variant == "M_neg_from_S" else list(m[:4] + s[4:])


def _phases(ch: dict) -> tuple:
    """The samples after PHASE_START (a mask of the recording), and among them the right leg's stance (its foot's
    vertical GRF above 1 N) and swing: (("stance", mask), ("swing", mask))."""
    keep = ch["time"] > PHASE_START
    grf = next(v for k, v in ch.items() if k.startswith("leg") and k.endswith("_r.grf_y"))[keep]
    return keep, (("stance", grf > 1.0), ("swing", grf <= 1.0))


def law_moments_by_phase(ch: dict, blend_velocity: float = 5.0, neutral_angle: float = 0.0) -> dict:
    """Mean moment [N m] in stance and swing (as afo_moment_by_phase) that each of LAW_VARIANTS would apply along
    the run's recorded right-ankle angle and velocity (eq. 1 open loop: which coefficients make the moment's sign on
    the same motion). evaluate_all checks that the run's own size gives the moment the plant applied."""
    import numpy as np

    from scone_py.devices import laws

    keep, phases = _phases(ch)
    q, qd = ch["ankle_angle_r"][keep], ch["ankle_angle_r_u"][keep]
    out = {}
    for variant in LAW_VARIANTS:
        prm = np.array(_law_coefficients(variant) + [blend_velocity, neutral_angle])
        moment = np.array([laws.joint_moment(laws.VISCOELASTIC, a, b, prm) for a, b in zip(q, qd)])
        for phase, sel in phases:
            out[f"law_{variant}.{phase}_mean"] = float(moment[sel].mean())
    return out


def afo_moment_by_phase(ch: dict) -> dict:
    """The right AFO's moment [N m, dorsiflexing positive] in stance (the right foot's vertical GRF above 1 N) and
    in swing after PHASE_START: mean, min and max, and the right ankle's range in each [deg]."""
    import numpy as np

    keep, phases = _phases(ch)
    moment, ankle = ch["afo_r.moment"][keep], np.degrees(ch["ankle_angle_r"][keep])
    out = {}
    for phase, sel in phases:
        m = moment[sel]
        out.update({f"afo_r.{phase}_moment_mean": float(m.mean()), f"afo_r.{phase}_moment_min": float(m.min()),
                    f"afo_r.{phase}_moment_max": float(m.max()), f"ankle_r.{phase}_min": float(ankle[sel].min()),
                    f"ankle_r.{phase}_max": float(ankle[sel].max())})
    return out


def evaluate_all() -> list[dict]:
    """The healthy gait and every finished run of the sweep, simulated and analysed."""
    import json

    from scone_py.studies.report import checked_row
    from scone_py.studies.sweep import best_par, results_folder, run_environments

    rows = [{"condition": "healthy", "run": "", "seed": "",
             **condition(HERE / "healthy_1.5ms.scone", HERE / "init" / "healthy_1.5ms.par", False)}]
    for size in (CONTROL,) + SIZES:
        for run in sorted((HERE / "afo_sizes_sweep" / "runs").glob(f"size={size}_seed*")):
            summary = run / "summary.json"
            if not summary.is_file():
                continue
            folder = results_folder(run / "round1")
            row = condition(folder / "config.scone", best_par(folder), True)
            # the run's result is its recorded fitness; the re-evaluation must give it (exactly in the numeric
            # environment it was made in; scone_py.core.environment)
            row = checked_row(run.name, row, json.loads(summary.read_text())["fitness"], run_environments(run))
            if size in SIZES:  # the open-loop law of the run's own size is the moment the plant applied
                for phase in ("stance", "swing"):
                    own, applied = row[f"law_{size}.{phase}_mean"], row[f"afo_r.{phase}_moment_mean"]
                    if abs(own - applied) > 1e-6 * max(1.0, abs(applied)):
                        raise RuntimeError(f"{run.name}: eq. 1 on the recorded motion gives {own} N m in {phase}, "
                                           f"the plant applied {applied} N m")
            rows.append({"condition": size, "run": run.name, "seed": run.name.rsplit("seed", 1)[1], **row})
    return rows


def write_csv(rows: list[dict]) -> None:
    from scone_py.studies.report import write_rows_csv

    write_rows_csv(rows, CSV, list(("condition", "run", "seed")))


def read_csv() -> list[dict]:
    from scone_py.studies.report import read_rows_csv

    return read_rows_csv(CSV, ("condition", "run", "seed"))


def _pct(value: float, base: float) -> str:
    return f"{100 * (value - base) / abs(base):+.0f} %"


def _magnitude(value: float, base: float) -> str:
    """The change of |value| against |base| (an induced acceleration: a reduction is a smaller magnitude)."""
    return f"{100 * (abs(value) - abs(base)) / abs(base):+.1f} %"


def _nm(x: float) -> str:
    """A moment [N m] to two decimals, signed; one that rounds to zero as +0.00 (not -0.00)."""
    return f"{x if abs(x) >= 0.005 else 0.0:+.2f}"


def table(rows: list[dict]) -> str:
    """The markdown tables and the findings, from the CSV's rows."""
    healthy = next(r for r in rows if r["condition"] == "healthy")
    controls = [r for r in rows if r["condition"] == CONTROL]
    control = min(controls, key=lambda r: r["fitness"]) if controls else None
    base, base_name = (control, "the control") if control else (healthy, "the healthy gait")
    lines = ["| condition | run | fitness | speed [m/s] | CoT [J/(kg m)] | TA net exc. | SOL net exc. | GAS net exc. "
             "| VAS net exc. | SOL-induced ankle acc. [deg/s^2] (change of magnitude) "
             "| AFO-induced ankle acc. [deg/s^2] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]

    def cells(r: dict, ref: dict | None) -> list[str]:
        out = [f"{r['fitness']:.3f}", f"{r['speed']:.3f}", f"{r['cost_of_transport']:.2f}"]
        for m in MUSCLES:
            v = r[f"{m}.net_excitation"]
            out.append(f"{v:.3f}" + (f" ({_pct(v, ref[m + '.net_excitation'])})" if ref else ""))
        v = r["soleus_r.peak_ankle_acc"]
        out.append(f"{v:,.0f}".replace(",", " ") + (f" ({_magnitude(v, ref['soleus_r.peak_ankle_acc'])})"
                                                     if ref else ""))
        afo = r.get("afo_r.peak_ankle_acc")
        out.append("" if afo in ("", None) else f"{afo:,.0f}".replace(",", " "))
        return out

    lines.append("| healthy gait (followed) | | " + " | ".join(cells(healthy, None)) + " |")
    if control:
        lines.append(f"| control: no moment (best of {len(controls)}), against the healthy gait | {control['run']} | "
                     + " | ".join(cells(control, healthy)) + " |")
    best: dict = {}
    for size in SIZES:
        runs = [r for r in rows if r["condition"] == size]
        if not runs:
            continue
        best[size] = min(runs, key=lambda r: r["fitness"])
        lines.append(f"| {size} (best of {len(runs)}), against {base_name} | {best[size]['run']} | "
                     + " | ".join(cells(best[size], base)) + " |")
    lines.append("")
    lines.append(f"Range over the seeds of each condition (every run, not only the best), against {base_name}"
                 + (" (the control's runs: against the healthy gait)" if control else "") + ":")
    lines.append("")
    lines.append("| condition | runs | TA net exc. | SOL net exc. | SOL-induced ankle acc., change of magnitude |")
    lines.append("|---|---|---|---|---|")
    for size in ((CONTROL,) if control else ()) + SIZES:
        runs = [r for r in rows if r["condition"] == size]
        if not runs:
            continue
        ref = healthy if size == CONTROL else base
        ta = [_pct(r["tib_ant_r.net_excitation"], ref["tib_ant_r.net_excitation"]) for r in runs]
        sol = [_pct(r["soleus_r.net_excitation"], ref["soleus_r.net_excitation"]) for r in runs]
        acc = [_magnitude(r["soleus_r.peak_ankle_acc"], ref["soleus_r.peak_ankle_acc"]) for r in runs]
        lines.append(f"| {size} | {len(runs)} | {' / '.join(ta)} | {' / '.join(sol)} | {' / '.join(acc)} |")
    lines.append("")
    findings = (("net tibialis anterior excitation decreased with an AFO", "tib_ant_r.net_excitation", "<", _pct),
                ("net soleus excitation not diminished with an AFO", "soleus_r.net_excitation", ">=", _pct),
                ("soleus-induced ankle accelerations reduced (smaller magnitude)", "soleus_r.peak_ankle_acc", ">",
                 _magnitude))
    lines.append(f"Against {base_name}:")
    lines.append("")
    lines.append("| 000's finding | " + " | ".join(f"{s} (best run)" for s in best) + " |")
    lines.append("|---|" + "---|" * len(best))
    for text, key, op, change in findings:
        marks = []
        for s in best:
            v, ref_v = best[s][key], base[key]
            ok = v < ref_v if op == "<" else v >= ref_v if op == ">=" else v > ref_v
            marks.append(("yes" if ok else "no") + f" ({change(v, ref_v)})")
        lines.append(f"| {text} | " + " | ".join(marks) + " |")
    if "afo_r.stance_moment_mean" in base or any("afo_r.stance_moment_mean" in b for b in best.values()):
        lines += ["", f"The right AFO's moment [N m, dorsiflexing positive] after the first {PHASE_START:g} s, in "
                  "stance (the right foot's vertical GRF above 1 N) and in swing, and the right ankle's range [deg], "
                  "of the best run of each condition:", "",
                  "| condition | run | stance: mean (min / max) | swing: mean (min / max) | ankle in stance | "
                  "ankle in swing |", "|---|---|---|---|---|---|"]
        for name, r in (((CONTROL, control),) if control else ()) + tuple(best.items()):
            if r.get("afo_r.stance_moment_mean") in ("", None):
                continue
            ph = {p: f"{_nm(r[f'afo_r.{p}_moment_mean'])} ({_nm(r[f'afo_r.{p}_moment_min'])} / "
                     f"{_nm(r[f'afo_r.{p}_moment_max'])})" for p in ("stance", "swing")}
            rng = {p: f"{r[f'ankle_r.{p}_min']:.1f} to {r[f'ankle_r.{p}_max']:.1f}" for p in ("stance", "swing")}
            lines.append(f"| {name} | {r['run']} | {ph['stance']} | {ph['swing']} | {rng['stance']} | "
                         f"{rng['swing']} |")
    if any("law_M.stance_mean" in b for b in best.values()):
        lines += ["", "Eq. 1 applied open loop to the right-ankle motion (angle and velocity) of each best run, mean "
                  "moment in stance / swing [N m, dorsiflexing positive]: each size's Table 1 coefficients, and M's "
                  "with its negative-velocity or positive-velocity coefficients (a, b, c, d) replaced by S's:", "",
                  "| motion of | " + " | ".join(v.replace("_", " ") for v in LAW_VARIANTS) + " |",
                  "|---|" + "---|" * len(LAW_VARIANTS)]
        for name, r in best.items():
            lines.append(f"| {name} ({r['run']}) | " + " | ".join(
                f"{_nm(r[f'law_{v}.stance_mean'])} / {_nm(r[f'law_{v}.swing_mean'])}" for v in LAW_VARIANTS) + " |")
    return "\n".join(lines) + "\n"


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

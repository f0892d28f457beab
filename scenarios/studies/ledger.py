"""The studies' ledger: per sweep file that has run, its runs finished, core-hours, sessions and commits.

Read from the sweep folders alone (each round's provenance.json and each run's summary.json, written by the sweeps as
they run), so the core-hours the studies have cost are never typed in by hand. The table goes into this folder's
README.md between its markers; a test checks that it is what the committed folders give. Run after committing a
sweep's state: python scenarios/studies/ledger.py
"""
from __future__ import annotations

import json
from pathlib import Path

HERE = Path(__file__).resolve().parent
README = HERE / "README.md"
BEGIN, END = "<!-- ledger.py: table begin -->", "<!-- ledger.py: table end -->"


def sweep_row(path: Path) -> dict | None:
    """One sweep file's record, or None where its folder does not exist (not run yet)."""
    from scone_py.studies.sweep import cpu_hours, load_spec, sweep_folder

    spec = load_spec(path)
    folder = sweep_folder(spec, None)
    if not folder.is_dir():
        return None
    runs = spec.runs()
    finished = sum((folder / "runs" / r.id / "summary.json").is_file() for r in runs)
    sessions = []
    for p in sorted(folder.glob("runs/*/round*/provenance.json")):
        doc = json.loads(p.read_text())
        # a round under way (or cut off) records its session so far as open_session
        sessions += doc.get("sessions", []) + ([doc["open_session"]] if doc.get("open_session") else [])
    started = sorted(s["started"][:10] for s in sessions if s.get("started"))
    commits = sorted({s["commit"][:7] for s in sessions if s.get("commit")})
    return {"study": path.parent.name, "sweep": path.name, "runs": len(runs), "rounds": spec.rounds,
            "finished": finished, "core_hours": cpu_hours(folder), "sessions": len(sessions),
            "first": started[0] if started else "", "last": started[-1] if started else "", "commits": commits}


def rows() -> list[dict]:
    return [r for r in (sweep_row(p) for p in sorted(HERE.glob("*/*.sweep"))) if r is not None]


def table(records: list[dict]) -> str:
    """Markdown: a row per sweep that has run, then the total."""
    out = ["| study | sweep file | runs finished | core-hours | sessions | first / last session | commits |",
           "|---|---|---|---|---|---|---|"]
    for r in records:
        days = r["first"] if r["first"] == r["last"] else f"{r['first']} / {r['last']}"
        commits = ", ".join(r["commits"]) if len(r["commits"]) <= 3 else f"{len(r['commits'])} commits"
        out.append(f"| {r['study']} | `{r['sweep']}` | {r['finished']} of {r['runs']} | {r['core_hours']:.2f} "
                   f"| {r['sessions']} | {days} | {commits} |")
    total = sum(r["core_hours"] for r in records)
    out.append(f"| all | {len(records)} sweep files | {sum(r['finished'] for r in records)} of "
               f"{sum(r['runs'] for r in records)} | **{total:.2f}** | {sum(r['sessions'] for r in records)} | | |")
    out.append("")
    out.append("A run is finished when its last round is (its `summary.json`); a chain stopped where a level fell "
               "leaves its later levels unfinished. Core-hours are the worker processes' CPU time the rounds "
               "recorded (`provenance.json`, every thread; a round under way up to its last minute), sessions each "
               "start or resume of a round, commits the scone-py commits the sessions ran on.")
    return "\n".join(out) + "\n"


def main() -> None:
    from scone_py.studies.report import replace_marked

    text = table(rows())
    replace_marked(README, BEGIN, END, text)
    print(text)


if __name__ == "__main__":
    main()

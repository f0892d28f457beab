"""A chained sweep's results round by round: what seeds 001 and 003 report beside the final fits.

* :func:`round_rows`: one row per run and finished round, from that round's best ``.par`` evaluated with recording
  (the gait parameters with the cost of transport, each side's seed features), with the fitness its optimiser
  recorded and the re-evaluation's (``refit_fitness``: the same to the last bit in the numeric environment the run
  was made in, within ``environment.REFIT_TOLERANCE`` elsewhere; checked when the row is made). The sweep's own
  ``summary.csv`` has the last round only; 001 compares the rounds (its Figure 3.12 and Appendix D).
* :func:`seed_spread`: per round and swept value the mean, standard deviation (n - 1, MATLAB's ``std``), minimum and
  count of a column over the seeds, and the mean of the standard deviations over the swept values (001 Figure 3.12:
  0.209 J/(kg m) in round 1, 0.094 in round 2).

Each round's evaluated row is cached beside its results folder (``round{k}/best_row.json``, keyed by the
``.par``'s name and the digest of scone-py's sources), so a report of a running sweep re-simulates only the rounds
that changed, and a changed scone-py (a new feature, a fix) re-simulates them all. ``fit_rows`` and
``best_per_value`` (the fits of such rows) are in ``scone_py.analysis.fits``.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from scone_py.analysis.fits import cell_value
from scone_py.core.errors import SconeError
from scone_py.studies.sweep import (
    SweepSpec,
    best_fitness,
    best_par,
    evaluate_row,
    results_folder,
    run_environments,
    sweep_folder,
)

#: the row keys that are not numbers
TEXT_COLUMNS = ("run", "par", "status")


def round_rows(spec: SweepSpec, folder: Path | None = None, log=None) -> list[dict]:
    """One row per run and round whose results folder is finished: the run's varied values, seed, round, the
    round's generations and its best ``.par`` evaluated (:func:`evaluate_row`)."""
    from scone_py.core.parfile import write_atomic
    from scone_py.core.sources import NUMBA_CACHE
    from scone_py.optim.results import read_folder

    folder = Path(folder) if folder is not None else sweep_folder(spec, None)
    source = NUMBA_CACHE["digest"]  # a cached row made by other sources is made again
    rows = []
    for run in spec.runs():
        for k in range(1, spec.rounds + 1):
            root = folder / "runs" / run.id / f"round{k}"
            found = results_folder(root)
            if found is None or not (found / "history.txt").is_file():
                continue
            info = read_folder(found)
            par = best_par(found)
            if info.status != "finished" or par is None:
                continue
            cache = root / "best_row.json"
            row = json.loads(cache.read_text()) if cache.is_file() else {}
            recorded = best_fitness(found)
            if row.get("par") != par.name or row.get("source") != source:
                if log:
                    log(f"evaluating {run.id} round {k}: {par.name}")
                row = {"par": par.name, "source": source, **evaluate_row(found / "config.scone", par)}
                check_refit(f"{run.id} round {k}", recorded, row["fitness"], run_environments(root.parent))
                write_atomic(cache, json.dumps(row, indent=1))
            row = with_recorded_fitness({k: v for k, v in row.items() if k != "source"}, recorded)
            rows.append({"run": run.id, **run.values, "seed": run.seed, "round": k,
                         "generations": info.generations, **row})
    return rows


def with_recorded_fitness(row: dict, recorded: float) -> dict:
    """The row of a re-evaluated run with the run's result, the fitness it recorded, as ``fitness`` and the
    re-evaluation's as ``refit_fitness`` (the same to the last bit in the numeric environment the run was made in,
    within REFIT_TOLERANCE elsewhere: check_refit)."""
    return {**row, "fitness": recorded, "refit_fitness": row["fitness"]}


def checked_row(what: str, row: dict, recorded: float, environments: list) -> dict:
    """check_refit, then with_recorded_fitness: a re-evaluated run's row that stands for its recorded result."""
    check_refit(what, recorded, row["fitness"], environments)
    return with_recorded_fitness(row, recorded)


def check_refit(what: str, recorded: float, now: float, environments: list) -> float:
    """Raise unless a re-evaluated fitness stands for the recorded one (``environment.refit_agrees``): exact in the
    environment it was recorded in, within REFIT_TOLERANCE relative elsewhere. Returns the relative difference."""
    from scone_py.core.environment import REFIT_TOLERANCE, refit_agrees

    ok, diff = refit_agrees(recorded, now, environments)
    if not ok:
        raise SconeError(f"{what}: its best .par gives fitness {now!r} now, {recorded!r} when recorded (relative "
                         f"difference {diff:.1e}, more than {'0' if diff <= REFIT_TOLERANCE else REFIT_TOLERANCE} "
                         "allowed)", None, "the model or the simulation changed since the run: run it again")
    return diff


def walking(rows: list[dict]) -> list[dict]:
    """The rows whose simulation ran its whole duration (not ``fell``; a row without the column is kept): a gait,
    not a fall, whose cost of transport and features mean something."""
    return [r for r in rows if r.get("fell") is not True]


def seed_spread(rows: list[dict], x: str, y: str = "cost_of_transport") -> dict:
    """{round: {"values": [{x, mean, sd, min, n}], "mean_sd": mean over the values with two or more seeds}}, over
    the rows that walk (:func:`walking`)."""
    out: dict = {}
    rows = walking(rows)
    for k in sorted({int(r["round"]) for r in rows}):
        groups: dict = {}
        for r in rows:
            v = cell_value(r.get(y))
            if int(r["round"]) == k and math.isfinite(v):
                groups.setdefault(cell_value(r[x]), []).append(v)
        values = []
        for key in sorted(groups):
            a = np.array(groups[key])
            values.append({x: key, "mean": float(a.mean()), "sd": float(a.std(ddof=1)) if a.size > 1 else None,
                           "min": float(a.min()), "n": int(a.size)})
        sds = [v["sd"] for v in values if v["sd"] is not None]
        out[k] = {"values": values, "mean_sd": float(np.mean(sds)) if sds else None}
    return out


def write_rows_csv(rows: list[dict], path: Path, first: list[str]) -> None:
    """The rows as CSV (atomically): the ``first`` columns, then every other key in the order met, ``par`` (where
    the rows have it) last."""
    import csv
    import io

    from scone_py.core.parfile import write_atomic

    cols = list(first)
    for r in rows:
        cols += [k for k in r if k not in cols and k != "par"]
    if any("par" in r for r in rows):
        cols.append("par")
    buf = io.StringIO()
    w = csv.DictWriter(buf, cols, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k, "")) for k in cols})
    write_atomic(path, buf.getvalue())


def read_rows_csv(path: Path, text: tuple = TEXT_COLUMNS) -> list[dict]:
    """Rows written by :func:`write_rows_csv`: the ``text`` columns as written, True / False as booleans, numbers as
    floats, other empty cells None."""
    import csv

    out = []
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            row: dict = {}
            for k, v in r.items():
                if k in text:
                    row[k] = v
                elif v == "":
                    row[k] = None
                elif v in ("True", "False"):
                    row[k] = v == "True"
                else:
                    try:
                        row[k] = float(v)
                    except ValueError:
                        row[k] = v
            out.append(row)
    return out


def replace_marked(path: Path, begin: str, end: str, text: str) -> None:
    """Write ``text`` into the document at ``path`` between its ``begin`` and ``end`` marker lines (a study
    script's table in its docs page), atomically."""
    from scone_py.core.parfile import write_atomic

    doc = Path(path).read_text()
    a, b = doc.index(begin) + len(begin), doc.index(end)
    write_atomic(Path(path), doc[:a] + "\n" + text + doc[b:])

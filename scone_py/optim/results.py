"""An overview of results folders (``scone-py results``): what each optimisation is, how far it got, and whether it
is still running, read from the files the optimizer writes (``optimization.log``, ``history.txt``)."""
from __future__ import annotations

import re
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from scone_py.optim.lock import holder

#: a results folder whose log changed less than this long ago [s] counts as running
RUNNING_WITHIN = 600.0


@dataclass
class ResultsFolder:
    folder: str
    scenario: str
    generations: int
    best_fitness: float | None
    best_generation: int | None  # the generation of the last improvement
    status: str  # finished, error, interrupted, running, or stopped without a final line (killed)
    reason: str = ""

    def as_dict(self) -> dict:
        return asdict(self)


def is_results_folder(path: Path) -> bool:
    return (path / "optimization.log").is_file() and (path / "history.txt").is_file()


def maximizes(folder: Path) -> bool:
    """Whether the optimisation in a results folder maximised its objective (a measure with minimize = 0: its log's
    first line says 'maximizing')."""
    log = Path(folder) / "optimization.log"
    if not log.is_file():
        return False
    with open(log) as f:
        for line in f:
            if " parameters, lambda " in line:
                return "maximizing " in line
    return False


def read_folder(path: Path, now: float | None = None) -> ResultsFolder:
    log = (path / "optimization.log").read_text().splitlines()
    scenario = ""
    for line in log:
        m = re.search(r"(?:optimizing|maximizing) (.+?):", line)
        if m:
            scenario = m.group(1)
            break
    rows = []
    for line in (path / "history.txt").read_text().splitlines()[1:]:
        parts = line.split("\t")
        if len(parts) >= 2:
            try:
                rows.append((int(parts[0]), float(parts[1])))
            except ValueError:
                continue
    pick = max if maximizes(path) else min
    best = pick(rows, key=lambda r: r[1]) if rows else None
    last = log[-1] if log else ""
    status, reason = "running", ""
    writer = holder(path)
    if writer is not None:  # a live optimisation (or a resume of a finished one) holds the folder
        status, reason = "running", f"process {writer} is writing it"
    elif " stopped with an error: " in last:
        status, reason = "error", last.split(" stopped with an error: ", 1)[1]
    elif " stopped: " in last:
        status, reason = "finished", last.split(" stopped: ", 1)[1]
    elif " interrupted during generation " in last or " interrupted after generation " in last:
        status, reason = "interrupted", "continue with scone-py optimize --resume FOLDER"
    else:
        age = (now or time.time()) - (path / "optimization.log").stat().st_mtime
        if age > RUNNING_WITHIN:
            status, reason = "stopped", f"no progress for {age / 60:.0f} min and no final line (killed?)"
    return ResultsFolder(path.name, scenario, (rows[-1][0] + 1) if rows else 0, best[1] if best else None,
                         best[0] if best else None, status, reason)


def scan(root: Path) -> list[ResultsFolder]:
    """Every results folder directly in root (or root itself), newest first."""
    root = Path(root)
    folders = [root] if is_results_folder(root) else sorted(
        (p for p in root.iterdir() if p.is_dir() and is_results_folder(p)), key=lambda p: p.name, reverse=True)
    return [read_folder(p) for p in folders]

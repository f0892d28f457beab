"""What a warm ``scone-py evaluate`` costs in all, as a user runs it (issue 24: the 20 s walk <= 2 s wall, a 0.2 s
simulation <= 1 s), against the floor any such command pays: a Python process that imports numpy, MuJoCo (without
OpenGL, as ``evaluate`` does) and numba and ends, measured in the same run.

    python benchmarks/command_start.py [--repeats 5] [--scenario S --par P]

Each repeat runs, in a fresh process (``python -m scone_py.cli``, the console script's code), the 20 s evaluate,
the same for 0.2 s (``max_duration=0.2``), and the floor, interleaved; the kernels must be cached already (one
evaluate first warms them and is not counted). Prints the wall times (medians, and the spread), the start-up and
simulation times the command printed, and each wall time as a multiple of the floor. Pause other work on the
machine while it runs.
"""
from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
GAIT = REPO / "scenarios" / "gait"
PRINTED = re.compile(r"simulated ([\d.]+) s in ([\d.]+) s .*start-up ([\d.]+) s")


def wall(args: list[str], env: dict | None = None) -> tuple[float, str]:
    start = time.perf_counter()
    p = subprocess.run(args, capture_output=True, text=True, cwd=tempfile.gettempdir(), env=env)
    took = time.perf_counter() - start
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(args)} failed:\n{p.stderr}")
    return took, p.stdout


def evaluate(scenario: Path, par: Path, out: Path, duration: float | None) -> list[str]:
    extra = [f"CmaOptimizer.SimulationObjective.max_duration={duration}"] if duration else []
    return [sys.executable, "-m", "scone_py.cli", "evaluate", str(par), "--scenario", str(scenario), "-r", str(out),
            *extra]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--scenario", type=Path, default=GAIT / "H0918v3_RS2.scone")
    ap.add_argument("--par", type=Path, default=GAIT / "init" / "H0918v3_RS2.par")
    a = ap.parse_args()
    floor_args = [sys.executable, "-c", "import numpy, mujoco, numba"]
    floor_env = dict(os.environ, MUJOCO_GL="disable")  # as the commands that do not render import mujoco
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        wall(evaluate(a.scenario, a.par, out, None))  # the kernels cached (not counted)
        runs: dict[str, list] = {"20 s walk": [], "0.2 s": [], "floor": []}
        for _ in range(a.repeats):
            for name, args in (("20 s walk", evaluate(a.scenario, a.par, out, None)),
                               ("0.2 s", evaluate(a.scenario, a.par, out, 0.2)), ("floor", floor_args)):
                took, text = wall(args, floor_env if name == "floor" else None)
                m = PRINTED.search(text)
                runs[name].append((took, float(m.group(3)) if m else None, float(m.group(2)) if m else None))
    floor = statistics.median(w for w, _, _ in runs["floor"])
    print(f"warm command start, {a.repeats} repeats, medians (spread); floor: python -c 'import numpy, mujoco, "
          f"numba' {floor:.2f} s")
    for name in ("20 s walk", "0.2 s"):
        walls = [w for w, _, _ in runs[name]]
        start_up = statistics.median(s for _, s, _ in runs[name])
        sim = statistics.median(s for _, _, s in runs[name])
        print(f"  evaluate, {name}: {statistics.median(walls):.2f} s wall ({min(walls):.2f}-{max(walls):.2f}); "
              f"printed start-up {start_up:.2f} s, simulation {sim:.2f} s; {statistics.median(walls) / floor:.2f}x "
              "the floor")


if __name__ == "__main__":
    main()

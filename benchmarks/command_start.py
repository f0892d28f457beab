"""What a warm ``scone-py evaluate`` costs in all, as a user runs it (issue 24: the 20 s walk <= 2 s wall, a 0.2 s
simulation <= 1 s), against the floor any such command pays: a Python process that imports numpy, MuJoCo (without
OpenGL, as ``evaluate`` does) and numba and ends, measured in the same run.

    python benchmarks/command_start.py [--repeats 5] [--scenario S --par P]
    python benchmarks/command_start.py --cold [--repeats 2]

Each repeat runs, in a fresh process (``python -m scone_py.cli``, the console script's code), the 20 s evaluate,
the same for 0.2 s (``max_duration=0.2``), and the floor, interleaved; the kernels must be cached already (one
evaluate first warms them and is not counted). Prints the wall times (medians, and the spread), the start-up and
simulation times the command printed, and each wall time as a multiple of the floor. Pause other work on the
machine while it runs.

``--cold``: the first commands of a fresh install instead (issue 24: the first generation starts in <= 30 s). Each
repeat gives the 0.2 s evaluate and ``optimize CmaOptimizer.max_generations=1`` an empty kernel cache of their own
(``XDG_CACHE_HOME`` on a new folder, as a new user's home; ``NUMBA_CACHE_DIR`` unset) and prints the printed
start-up, the first generation's reported time and the wall times, and their ratio to a warm 0.2 s evaluate of the
same run.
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


GENERATION = re.compile(r"generation 0: .*; ([\d.]+) s;")


def cold(a) -> None:
    """The first evaluate and the first generation of an optimisation, each on an empty cache (see the docstring)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
        results: dict[str, list] = {"evaluate 0.2 s": [], "optimize, generation 0": []}
        for r in range(a.repeats):
            for name in results:
                home = Path(tmp) / f"home{r}_{len(results[name])}_{name[:3]}"
                home.mkdir()
                if name.startswith("evaluate"):
                    args = evaluate(a.scenario, a.par, out, 0.2)
                else:
                    args = [sys.executable, "-m", "scone_py.cli", "optimize", str(a.scenario),
                            "CmaOptimizer.max_generations=1", "-r", str(out / f"opt{r}")]
                took, text = wall(args, dict(env, XDG_CACHE_HOME=str(home)))
                m = PRINTED.search(text) if name.startswith("evaluate") else GENERATION.search(text)
                results[name].append((took, float(m.group(3) if name.startswith("evaluate") else m.group(1))))
        warm = statistics.median(wall(evaluate(a.scenario, a.par, out, 0.2), env)[0] for _ in range(3))
    print(f"cold start, {a.repeats} repeats (an empty kernel cache each), medians (spread); a warm 0.2 s evaluate "
          f"of the same run: {warm:.2f} s wall")
    for name, rows in results.items():
        walls, printed = [w for w, _ in rows], [p for _, p in rows]
        what = "printed start-up" if name.startswith("evaluate") else "generation 0 reported at"
        print(f"  {name}: {what} {statistics.median(printed):.1f} s ({min(printed):.1f}-{max(printed):.1f}); "
              f"{statistics.median(walls):.1f} s wall, {statistics.median(walls) / warm:.0f}x the warm evaluate")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--scenario", type=Path, default=GAIT / "H0918v3_RS2.scone")
    ap.add_argument("--par", type=Path, default=GAIT / "init" / "H0918v3_RS2.par")
    ap.add_argument("--cold", action="store_true", help="the first commands on an empty kernel cache instead")
    a = ap.parse_args()
    if a.cold:
        cold(a)
        return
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

"""The muscle-path kernel of the plant on paths of sites only: its sites' loop against the general loop (the one for
paths with conditional and moving points; here each path's first point is made a conditional point whose range
always holds, so the geometry is the same), measured in the same run, and the numbers of both (they must be equal
to the last bit). A study's plant step computes the paths' lengths and their generalised forces every integration
step; the general loop for every path made it about half as slow again (docs/performance.md, "A regression found
and fixed").

Run: python benchmarks/path_kernel.py [--model scenarios/models/H0918v3.xml] [--calls 20000] [--repeats 5]
"""
from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from scone_py.model.mjcf import CONDITIONAL_POINT, load_mjcf
from scone_py.plant.kernels import path_generalized_force, path_lengths
from scone_py.plant.plant import Plant

REPO = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", type=Path, default=REPO / "scenarios" / "models" / "H0918v3.xml")
    ap.add_argument("--calls", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    pm = load_mjcf(args.model)
    if pm.paths is None or pm.paths.functions.shape[0]:
        raise SystemExit(f"{args.model.name}: the benchmark needs paths of sites only")
    m = pm.mj
    pl = Plant(pm, nsim=1)
    q = np.zeros((1, m.nq))
    q[0, 1] = 0.94  # pelvis height: standing
    q[0, 3:] = 0.3  # every other joint bent: every joint's moment arms count
    pl.set_state(qpos=q, qvel=np.zeros((1, m.nv)), activation=np.full((1, pl.n_muscles), 0.3))
    pl.update_sensors()
    fx, fy = pl._frames
    force = np.linspace(100.0, 900.0, pl.n_muscles)
    # each path's first point a conditional point on coordinate 0 whose range (row 0 of the function table) holds
    general_pts = pl._path_pts.copy()
    general_pts[pl._path_start[:-1], 2] = CONDITIONAL_POINT
    general_pts[pl._path_start[:-1], 3] = 0
    general_pts[pl._path_start[:-1], 5] = 0
    general_fn = np.array([[-1e9, 1e9, 0.0, 0.0, 0.0]])
    results = {}

    def run(points, fn):
        L, out = np.zeros((1, pl.n_muscles)), np.zeros((1, pl.mj.nv))
        args_l = (0, pl.site_xpos, points, pl._path_start, fn, pl.qpos, fx, fy, L)
        args_f = (0, pl.site_xpos, points, pl._path_start, fn, pl.qpos, fx, fy, pl._path_jnt,
                  pl._path_moves, pl.xanchor, pl.xaxis, force, out)
        path_lengths(*args_l)
        path_generalized_force(*args_f)
        start = time.perf_counter()
        for _ in range(args.calls):
            path_lengths(*args_l)
            path_generalized_force(*args_f)
        return (time.perf_counter() - start) / args.calls, L.copy(), out.copy()

    times = {"sites": [], "general": []}
    for _ in range(args.repeats):  # alternating, so that the machine's drift falls on both
        for name, points, fn in (("sites", pl._path_pts, pl._path_fn), ("general", general_pts, general_fn)):
            t, L, out = run(points, fn)
            times[name].append(t)
            results[name] = (L, out)
    same = all(np.array_equal(a, b) for a, b in zip(results["sites"], results["general"]))
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"{args.model.name}: {pl.n_muscles} muscles, {pl._path_pts.shape[0]} path points; per call of the "
          f"lengths and the generalised forces (medians of {args.repeats}, {args.calls} calls each, with Python's "
          f"call): sites' loop {med['sites'] * 1e6:.2f} us, general loop {med['general'] * 1e6:.2f} us, "
          f"ratio {med['general'] / med['sites']:.2f}; the same numbers: {same}")


if __name__ == "__main__":
    main()

"""Polynomial fits of a sweep's results against the swept property (seeds 001, 003 and 004).

* degree 2 (seeds 001 / 003: cost of transport against AFO stiffness): the optimum is the vertex -b / 2a when the
  parabola opens upward and the vertex lies inside the swept range, else the end of the range with the lower fit;
* degree 3 (seed 004): the optimum is the minimum of the fitted cubic over the swept range (a stationary point
  with positive curvature inside the range, or an end);
* degree 1: the slope, for linear trends of gait features;
* with a ``target`` (seed 004: the stiffness at which a feature's fit reaches its normative value): every x in the
  swept range where the fitted polynomial equals the target.

R^2 = 1 - SS_res / SS_tot of the least-squares fit (numpy.polyfit), 1 for a perfect fit. :func:`fit_rows` fits a
table's rows (a sweep's summary, one row per run): per swept value the run with the best fitness, or all, over a
sub-range of the swept values if asked.
"""
from __future__ import annotations

import math

import numpy as np


def r_squared(x: np.ndarray, y: np.ndarray, coefficients: np.ndarray) -> float:
    residual = y - np.polyval(coefficients, x)
    total = y - y.mean()
    ss_tot = float(total @ total)
    return 1.0 - float(residual @ residual) / ss_tot if ss_tot > 0 else 1.0


def minimum_in_range(coefficients: np.ndarray, lo: float, hi: float) -> float:
    """x in [lo, hi] where the polynomial is least: a stationary point with positive curvature, or an end."""
    p = np.poly1d(coefficients)
    candidates = [lo, hi]
    for r in p.deriv().roots:
        if abs(r.imag) < 1e-12 and lo <= r.real <= hi and p.deriv(2)(r.real) > 0:
            candidates.append(float(r.real))
    return float(min(candidates, key=p))


def crossings(coefficients: np.ndarray, target: float, lo: float, hi: float) -> list[float]:
    """Every x in [lo, hi] where the polynomial equals ``target``, ascending."""
    c = np.array(coefficients, dtype=float)
    c[-1] -= target
    return sorted(float(r.real) for r in np.roots(c) if abs(r.imag) < 1e-9 and lo - 1e-12 <= r.real <= hi + 1e-12)


def fit(x, y, degree: int = 2, target: float | None = None) -> dict:
    """Least-squares polynomial of ``degree``: coefficients (highest power first), R^2, the optimum (degrees 2 and
    3: the minimum over the swept range), the slope (degree 1), and the x where the fit reaches ``target``."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    out = {"degree": degree, "n": int(x.size), "coefficients": None, "r2": None, "optimum": None}
    if x.size <= degree or np.unique(x).size <= degree:
        out["error"] = f"a degree-{degree} fit needs more than {degree} distinct x values (has {np.unique(x).size})"
        return out
    c = np.polyfit(x, y, degree)
    lo, hi = float(x.min()), float(x.max())
    out.update(coefficients=c.tolist(), r2=r_squared(x, y, c))
    if degree == 1:
        out["slope"] = float(c[0])
    elif degree == 2:
        vertex = -c[1] / (2 * c[0]) if c[0] != 0 else None
        out["optimum"] = float(vertex) if c[0] > 0 and lo <= vertex <= hi else minimum_in_range(c, lo, hi)
    else:
        out["optimum"] = minimum_in_range(c, lo, hi)
    if target is not None:
        out["target"] = float(target)
        out["reaches_target_at"] = crossings(c, float(target), lo, hi)
    return out


def cell_value(value) -> float:
    """A table cell as a float (NaN where it is not a number)."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        return math.nan
    return out


def best_per_value(rows: list[dict], x: str) -> list[dict]:
    """Per value of ``x`` the row with the lowest fitness, in the order of the values."""
    best: dict = {}
    for r in rows:
        key = cell_value(r[x])
        if key not in best or cell_value(r["fitness"]) < cell_value(best[key]["fitness"]):
            best[key] = r
    return [best[k] for k in sorted(best)]


def fit_rows(rows: list[dict], x: str, y: str, degree: int, use: str = "best", x_min: float | None = None,
             x_max: float | None = None, target: float | None = None) -> dict:
    """``analysis.fits.fit`` of ``y`` against ``x`` over the rows with ``x_min <= x <= x_max``: per x the best run
    (``use = "best"``) or every run (``"all"``); with the fitted minimum's value (``minimum``) for degrees 2 and 3
    and the points used."""
    sel = [r for r in rows
           if (x_min is None or cell_value(r[x]) >= x_min) and (x_max is None or cell_value(r[x]) <= x_max)]
    if use == "best":
        sel = best_per_value(sel, x)
    xs = np.array([cell_value(r[x]) for r in sel])
    ys = np.array([cell_value(r.get(y)) for r in sel])
    out = {"x": x, "y": y, "use": use, "x_min": x_min, "x_max": x_max,
           **fit(xs, ys, degree, target), "points": [[float(a), float(b)] for a, b in zip(xs, ys)],
           "seeds": [r.get("seed") for r in sel]}
    if out.get("coefficients") is not None and out.get("optimum") is not None:
        out["minimum"] = float(np.polyval(out["coefficients"], out["optimum"]))
    return out

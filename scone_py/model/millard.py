"""OpenSim's Millard-2012 muscle curves, built from their named parameters.

OpenSim builds each curve from C-shaped quintic Bezier "corner" segments (``SegmentedQuinticBezierToolkit``,
``SmoothSegmentedFunctionFactory``, opensim-core): a corner joins (x0, y0) with slope dydx0 to (x1, y1) with slope
dydx1 through the intersection of the two tangents, pulled towards it by the scaled curviness ``0.1 + 0.8 c``.
Outside its domain a curve continues linearly with its end slopes.

Parameters and defaults (OpenSim 4 ``ActiveForceLengthCurve``, ``FiberForceLengthCurve``,
``TendonForceLengthCurve``, ``ForceVelocityCurve``):

* active force-length: min_norm_active_fiber_length 0.4441, transition_norm_fiber_length 0.73,
  max_norm_active_fiber_length 1.8123, shallow_ascending_slope 0.8616, minimum_value 0.1 (curviness 1);
* passive fibre force-length: strain_at_zero_force 0, strain_at_one_norm_force 0.7; when not given,
  stiffness_at_low_force 0.2, stiffness_at_one_norm_force 2 / (e1 - e0), curviness 0.75;
* tendon force-length: strain_at_one_norm_force 0.049; when not given, stiffness_at_one_norm_force 1.375 / e0,
  norm_force_at_toe_end 2/3, curviness 0.5;
* force-velocity: concentric_slope_at_vmax 0, concentric_slope_near_vmax 0.25, isometric_slope 5,
  eccentric_slope_at_vmax 0, eccentric_slope_near_vmax 0.15, max_eccentric_velocity_force_multiplier 1.4,
  concentric_curviness 0.6, eccentric_curviness 0.9.

For the simulation each curve is tabulated on a uniform grid with values and slopes (cubic Hermite interpolation,
:data:`TABLE_POINTS` points), so that the per-step cost does not depend on the Bezier inversion.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

#: points per tabulated curve
TABLE_POINTS = 2001


def scale_curviness(c: float) -> float:
    return 0.1 + 0.8 * c


def corner(x0, y0, dydx0, x1, y1, dydx1, c):
    """Control points (6 x, 6 y) of the C-shaped quintic Bezier corner between two points with given slopes."""
    if abs(dydx0 - dydx1) > math.sqrt(np.finfo(float).eps):
        xc = (y1 - y0 - x1 * dydx1 + x0 * dydx0) / (dydx0 - dydx1)
    else:
        xc = (x1 + x0) / 2
    yc = (xc - x1) * dydx1 + y1
    x0m, y0m = x0 + c * (xc - x0), y0 + c * (yc - y0)
    x1m, y1m = x1 + c * (xc - x1), y1 + c * (yc - y1)
    return np.array([x0, x0m, x0m, x1m, x1m, x1]), np.array([y0, y0m, y0m, y1m, y1m, y1])


_BINOM = np.array([1, 5, 10, 10, 5, 1], dtype=float)


@njit(cache=True)
def _pow_table(base, exponents):
    """out[k, j] = base[k] ** exponents[j] by C's pow. numpy's power gives the same on CPUs without AVX-512 but
    dispatches to SIMD code with other last bits on those with it; the tables, and so every simulation with these
    curves, must not depend on the CPU (scone_py.core.environment)."""
    out = np.empty((base.size, exponents.size))
    for k in range(base.size):
        for j in range(exponents.size):
            out[k, j] = math.pow(base[k], exponents[j])
    return out


def _powers(base: np.ndarray, exponents: np.ndarray) -> np.ndarray:
    """base[..., None] ** exponents, (..., len(exponents)), the same on every CPU (see _pow_table)."""
    base = np.asarray(base, dtype=float)
    flat = np.ascontiguousarray(base.reshape(-1))
    return _pow_table(flat, np.asarray(exponents, dtype=float)).reshape(base.shape + (len(exponents),))


def _bezier(u, pts):
    u = np.asarray(u, dtype=float)
    i = np.arange(6)
    return np.sum(_BINOM * _powers(1 - u, 5 - i) * _powers(u, i) * pts, axis=-1)


def _bezier_du(u, pts):
    d = 5 * np.diff(pts)
    u = np.asarray(u, dtype=float)
    i = np.arange(5)
    b4 = np.array([1, 4, 6, 4, 1], dtype=float)
    return np.sum(b4 * _powers(1 - u, 4 - i) * _powers(u, i) * d, axis=-1)


_TABLES: dict = {}  # Curve.tabulate's tables by the curve's numbers


@dataclass
class Curve:
    """A smooth segmented curve y(x): Bezier corner segments plus linear extrapolation."""

    segments: list[tuple[np.ndarray, np.ndarray]]
    x_start: float
    x_end: float
    y_start: float
    y_end: float
    slope_start: float
    slope_end: float
    table: tuple = field(default=None, repr=False)

    def evaluate(self, x) -> tuple[np.ndarray, np.ndarray]:
        """Values and slopes at the points x (vectorised bisection on the Bezier parameter)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        y = np.empty_like(x)
        d = np.empty_like(x)
        below, above = x <= self.x_start, x >= self.x_end
        y[below] = self.y_start + self.slope_start * (x[below] - self.x_start)
        d[below] = self.slope_start
        y[above] = self.y_end + self.slope_end * (x[above] - self.x_end)
        d[above] = self.slope_end
        inside = ~(below | above)
        done = ~inside
        for xs, ys in self.segments:
            sel = inside & ~done & (x <= xs[-1])
            if not sel.any():
                continue
            xt = x[sel]
            lo, hi = np.zeros_like(xt), np.ones_like(xt)
            for _ in range(55):
                mid = 0.5 * (lo + hi)
                left = _bezier(mid, xs) < xt
                lo = np.where(left, mid, lo)
                hi = np.where(left, hi, mid)
            u = 0.5 * (lo + hi)
            y[sel] = _bezier(u, ys)
            dx = _bezier_du(u, xs)
            with np.errstate(divide="ignore", invalid="ignore"):
                d[sel] = np.where(dx != 0, _bezier_du(u, ys) / dx, 0.0)
            done |= sel
        return y, d

    def scaled(self, factor: float) -> Curve:
        """The curve with every value and slope times ``factor`` (y -> factor y)."""
        return Curve([(xs, np.asarray(ys, dtype=float) * factor) for xs, ys in self.segments], self.x_start,
                     self.x_end, self.y_start * factor, self.y_end * factor, self.slope_start * factor,
                     self.slope_end * factor)

    def value(self, x: float) -> float:
        return float(self.evaluate(x)[0][0])

    def slope(self, x: float) -> float:
        return float(self.evaluate(x)[1][0])

    def tabulate(self, n: int = TABLE_POINTS) -> np.ndarray:
        """(n, 2) values and slopes on a uniform grid over [x_start, x_end] (see :meth:`table_header`). Tables
        are kept per curve (its numbers, not the object): every simulation of every generation builds its model
        anew, and tabulating takes about 13 ms a curve."""
        key = (n, self.x_start, self.x_end, self.y_start, self.y_end, self.slope_start, self.slope_end,
               tuple(np.asarray(xs).tobytes() + np.asarray(ys).tobytes() for xs, ys in self.segments))
        hit = _TABLES.get(key)
        if hit is not None:
            return hit.copy()
        grid = np.linspace(self.x_start, self.x_end, n)
        y, d = self.evaluate(grid[1:-1])
        out = np.empty((n, 2))
        out[0] = self.y_start, self.slope_start
        out[-1] = self.y_end, self.slope_end
        out[1:-1, 0], out[1:-1, 1] = y, d
        if len(_TABLES) < 4096:
            _TABLES[key] = out.copy()
        return out

    def table_header(self, n: int = TABLE_POINTS) -> np.ndarray:
        return np.array([self.x_start, (self.x_end - self.x_start) / (n - 1), n, self.y_start, self.y_end,
                         self.slope_start, self.slope_end, self.x_end])


def active_force_length(x0=0.4441, x1=0.73, x3=1.8123, dydx=0.8616, ylow=0.1, curviness=1.0, x2=1.0) -> Curve:
    c = scale_curviness(curviness)
    x_delta = 0.05 * x2
    xs = x2 - x_delta
    y0, dydx0 = 0.0, 0.0
    y1 = 1 - dydx * (xs - x1)
    dydx01 = 1.25 * (y1 - y0) / (x1 - x0)
    x01, y01 = x0 + 0.5 * (x1 - x0), y0 + 0.5 * (y1 - y0)
    x1s, y1s, dydx1s = x1 + 0.5 * (xs - x1), y1 + 0.5 * (1 - y1), dydx
    y2, dydx2 = 1.0, 0.0
    y3, dydx3 = 0.0, 0.0
    x23 = (x2 + x_delta) + 0.5 * (x3 - (x2 + x_delta))
    y23 = y2 + 0.5 * (y3 - y2)
    dydx23 = (y3 - y2) / ((x3 - x_delta) - (x2 + x_delta))
    segs = [corner(x0, ylow, dydx0, x01, y01, dydx01, c), corner(x01, y01, dydx01, x1s, y1s, dydx1s, c),
            corner(x1s, y1s, dydx1s, x2, y2, dydx2, c), corner(x2, y2, dydx2, x23, y23, dydx23, c),
            corner(x23, y23, dydx23, x3, ylow, dydx3, c)]
    return Curve(segs, x0, x3, ylow, ylow, 0.0, 0.0)


def fiber_force_length(e_zero=0.0, e_iso=0.7, k_low=None, k_iso=None, curviness=None) -> Curve:
    if k_low is None and k_iso is None and curviness is None:
        k_iso, k_low, curviness = 2.0 / (e_iso - e_zero), 0.2, 0.75
    elif k_low is None or k_iso is None or curviness is None:
        raise ValueError("stiffness_at_low_force, stiffness_at_one_norm_force and curviness must be given together")
    c = scale_curviness(curviness)
    x_zero, x_iso = 1 + e_zero, 1 + e_iso
    delta = min(0.1 * (1.0 / k_iso), 0.1 * (x_iso - x_zero))
    x_low = x_zero + delta
    x_foot = x_zero + 0.5 * (x_low - x_zero)
    y_low = k_low * (x_low - x_foot)
    segs = [corner(x_zero, 0.0, 0.0, x_low, y_low, k_low, c), corner(x_low, y_low, k_low, x_iso, 1.0, k_iso, c)]
    return Curve(segs, x_zero, x_iso, 0.0, 1.0, 0.0, k_iso)


def tendon_force_length(e_iso=0.049, k_iso=None, f_toe=None, curviness=None) -> Curve:
    if k_iso is None and f_toe is None and curviness is None:
        k_iso, f_toe, curviness = 1.375 / e_iso, 2.0 / 3.0, 0.5
    elif k_iso is None or f_toe is None or curviness is None:
        raise ValueError("stiffness_at_one_norm_force, norm_force_at_toe_end and curviness must be given together")
    c = scale_curviness(curviness)
    x0, y0, dydx0 = 1.0, 0.0, 0.0
    x_iso, y_iso = 1.0 + e_iso, 1.0
    y_toe = f_toe
    x_toe = (y_toe - 1) / k_iso + x_iso
    x_foot = 1.0 + (x_toe - 1.0) / 10.0
    y_toe_mid = y_toe * 0.5
    x_toe_mid = (y_toe_mid - y_iso) / k_iso + x_iso
    dydx_toe_mid = y_toe_mid / (x_toe_mid - x_foot)
    x_ctrl = x_foot + 0.5 * (x_toe_mid - x_foot)
    y_ctrl = dydx_toe_mid * (x_ctrl - x_foot)
    segs = [corner(x0, y0, dydx0, x_ctrl, y_ctrl, dydx_toe_mid, c),
            corner(x_ctrl, y_ctrl, dydx_toe_mid, x_toe, y_toe, k_iso, c)]
    return Curve(segs, x0, x_toe, y0, y_toe, dydx0, k_iso)


def force_velocity(dydx_c=0.0, dydx_near_c=0.25, dydx_iso=5.0, dydx_e=0.0, dydx_near_e=0.15, fmax_e=1.4,
                   conc_curviness=0.6, ecc_curviness=0.9) -> Curve:
    cc, ce = scale_curviness(conc_curviness), scale_curviness(ecc_curviness)
    xc, yc = -1.0, 0.0
    xnc = -0.9
    ync = yc + 0.5 * dydx_near_c * (xnc - xc) + 0.5 * dydx_c * (xnc - xc)
    xe, ye = 1.0, fmax_e
    xne = 0.9
    yne = ye + 0.5 * dydx_near_e * (xne - xe) + 0.5 * dydx_e * (xne - xe)
    segs = [corner(xc, yc, dydx_c, xnc, ync, dydx_near_c, cc), corner(xnc, ync, dydx_near_c, 0.0, 1.0, dydx_iso, cc),
            corner(0.0, 1.0, dydx_iso, xne, yne, dydx_near_e, ce), corner(xne, yne, dydx_near_e, xe, ye, dydx_e, ce)]
    return Curve(segs, xc, xe, yc, ye, dydx_c, dydx_e)


#: order of the curves in a muscle's table
ACTIVE_FL, PASSIVE_FL, TENDON_FL, FORCE_VELOCITY = range(4)


@dataclass
class MillardCurves:
    """The four curves of one muscle, with their parameters (OpenSim property names)."""

    active: Curve = field(default_factory=active_force_length)
    passive: Curve = field(default_factory=fiber_force_length)
    tendon: Curve = field(default_factory=tendon_force_length)
    velocity: Curve = field(default_factory=force_velocity)

    def tables(self, n: int = TABLE_POINTS) -> tuple[np.ndarray, np.ndarray]:
        """(4, n, 2) values and slopes, and (4, 8) headers, in the order ACTIVE_FL, PASSIVE_FL, TENDON_FL,
        FORCE_VELOCITY."""
        curves = (self.active, self.passive, self.tendon, self.velocity)
        return np.stack([c.tabulate(n) for c in curves]), np.stack([c.table_header(n) for c in curves])


#: OpenSim's curve property names (``<block>.<property>``) and their defaults
OPENSIM_CURVE_DEFAULTS = {
    "ActiveForceLengthCurve": {"min_norm_active_fiber_length": 0.4441, "transition_norm_fiber_length": 0.73,
                               "max_norm_active_fiber_length": 1.8123, "shallow_ascending_slope": 0.8616,
                               "minimum_value": 0.1},
    "ForceVelocityCurve": {"concentric_slope_at_vmax": 0.0, "concentric_slope_near_vmax": 0.25,
                           "isometric_slope": 5.0, "eccentric_slope_at_vmax": 0.0, "eccentric_slope_near_vmax": 0.15,
                           "max_eccentric_velocity_force_multiplier": 1.4},
    "FiberForceLengthCurve": {"strain_at_zero_force": 0.0, "strain_at_one_norm_force": 0.7},
    "TendonForceLengthCurve": {"strain_at_one_norm_force": 0.049},
}


def curves_from_opensim(props: dict) -> MillardCurves:
    """A muscle's curves from OpenSim property values (``{"ActiveForceLengthCurve.minimum_value": "0", ...}``);
    properties not given take OpenSim's defaults, the passive and tendon stiffnesses and curviness its fitted values
    when none of them is given (as in scone_py.plant.compile's Properties)."""
    known = {f"{b}.{k}" for b, keys in OPENSIM_CURVE_DEFAULTS.items() for k in keys} | {
        "FiberForceLengthCurve.stiffness_at_low_force", "FiberForceLengthCurve.stiffness_at_one_norm_force",
        "FiberForceLengthCurve.curviness", "TendonForceLengthCurve.stiffness_at_one_norm_force",
        "TendonForceLengthCurve.norm_force_at_toe_end", "TendonForceLengthCurve.curviness"}
    unknown = sorted(set(props) - known)
    if unknown:
        raise KeyError(f"unknown curve properties {', '.join(unknown)}")

    def get(block, key, default=None):
        v = props.get(f"{block}.{key}")
        return float(v) if v is not None else (OPENSIM_CURVE_DEFAULTS[block].get(key) if default is None else default)

    a, v, f, t = "ActiveForceLengthCurve", "ForceVelocityCurve", "FiberForceLengthCurve", "TendonForceLengthCurve"
    active = active_force_length(get(a, "min_norm_active_fiber_length"), get(a, "transition_norm_fiber_length"),
                                 get(a, "max_norm_active_fiber_length"), get(a, "shallow_ascending_slope"),
                                 get(a, "minimum_value"))
    velocity = force_velocity(get(v, "concentric_slope_at_vmax"), get(v, "concentric_slope_near_vmax"),
                              get(v, "isometric_slope"), get(v, "eccentric_slope_at_vmax"),
                              get(v, "eccentric_slope_near_vmax"), get(v, "max_eccentric_velocity_force_multiplier"))
    e_zero, e_iso = get(f, "strain_at_zero_force"), get(f, "strain_at_one_norm_force")
    if any(f"{f}.{k}" in props for k in ("stiffness_at_low_force", "stiffness_at_one_norm_force", "curviness")):
        passive = fiber_force_length(e_zero, e_iso, get(f, "stiffness_at_low_force", 0.2),
                                     get(f, "stiffness_at_one_norm_force", 2.0 / (e_iso - e_zero)),
                                     get(f, "curviness", 0.75))
    else:
        passive = fiber_force_length(e_zero, e_iso)
    te = get(t, "strain_at_one_norm_force")
    if any(f"{t}.{k}" in props for k in ("stiffness_at_one_norm_force", "norm_force_at_toe_end", "curviness")):
        tendon = tendon_force_length(te, get(t, "stiffness_at_one_norm_force", 1.375 / te),
                                     get(t, "norm_force_at_toe_end", 2.0 / 3.0), get(t, "curviness", 0.5))
    else:
        tendon = tendon_force_length(te)
    return MillardCurves(active, passive, tendon, velocity)

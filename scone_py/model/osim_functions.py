"""OpenSim's one-argument functions (the ``function`` of a CustomJoint's transform axis), evaluated as OpenSim does,
and their fit by the quartic polynomial that a MuJoCo joint equality constraint couples two joints with.

* ``SimmSpline``: SIMM's cubic spline (OpenSim's ``SimmSpline``, after Forsythe, Malcolm and Moler's ``spline``):
  at each end the third derivative of the cubic through the four end knots (with fewer than four knots a natural
  end), two knots a line; outside the knots it continues along its end slope.
* ``LinearFunction`` (coefficients slope, intercept), ``PolynomialFunction`` (coefficients highest power first,
  as OpenSim's), ``Constant`` (value);
* ``MultiplierFunction`` (``scale`` times its ``function``, as OpenSim's scale tool writes a scaled model's knee):
  the inner spline or polynomial with its values scaled, which is exact (both are linear in their values).

``tests/model/test_osim_functions.py`` checks the spline against OpenSim 4.6's own.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: the kinds the importer reads
FUNCTION_TAGS = ("SimmSpline", "LinearFunction", "PolynomialFunction", "Constant", "MultiplierFunction")


@dataclass(frozen=True)
class SimmSpline:
    """SIMM's cubic spline through knots ``x`` (increasing) and values ``y``."""

    x: np.ndarray
    y: np.ndarray
    b: np.ndarray  # first-order coefficients
    c: np.ndarray  # second-order
    d: np.ndarray  # third-order

    @classmethod
    def through(cls, x, y) -> SimmSpline:
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        n = len(x)
        if n < 2 or len(y) != n or np.any(np.diff(x) <= 0):
            raise ValueError("a SimmSpline needs at least two knots with increasing x and as many y values")
        b, c, d = np.zeros(n), np.zeros(n), np.zeros(n)
        if n == 2:
            b[:] = (y[1] - y[0]) / (x[1] - x[0])
            return cls(x, y, b, c, d)
        # the tridiagonal system of the second derivatives: b diagonal, d off-diagonal, c right-hand side
        d[0] = x[1] - x[0]
        c[1] = (y[1] - y[0]) / d[0]
        for i in range(1, n - 1):
            d[i] = x[i + 1] - x[i]
            b[i] = 2.0 * (d[i - 1] + d[i])
            c[i + 1] = (y[i + 1] - y[i]) / d[i]
            c[i] = c[i + 1] - c[i]
        b[0], b[n - 1] = -d[0], -d[n - 2]
        c[0] = c[n - 1] = 0.0
        if n > 3:  # the end third derivatives from the divided differences of the four end knots
            d1 = c[2] / (x[3] - x[1]) - c[1] / (x[2] - x[0])
            d2 = c[n - 2] / (x[n - 1] - x[n - 3]) - c[n - 3] / (x[n - 2] - x[n - 4])
            c[0] = d1 * d[0] * d[0] / (x[3] - x[0])
            c[n - 1] = -d2 * d[n - 2] * d[n - 2] / (x[n - 1] - x[n - 4])
        for i in range(1, n):
            t = d[i - 1] / b[i - 1]
            b[i] -= t * d[i - 1]
            c[i] -= t * c[i - 1]
        c[n - 1] /= b[n - 1]
        for i in range(n - 2, -1, -1):
            c[i] = (c[i] - d[i] * c[i + 1]) / b[i]
        b[n - 1] = (y[n - 1] - y[n - 2]) / d[n - 2] + d[n - 2] * (c[n - 2] + 2.0 * c[n - 1])
        for i in range(n - 1):
            b[i] = (y[i + 1] - y[i]) / d[i] - d[i] * (c[i + 1] + 2.0 * c[i])
            d[i] = (c[i + 1] - c[i]) / d[i]
            c[i] *= 3.0
        c[n - 1] *= 3.0
        d[n - 1] = d[n - 2]
        return cls(x, y, b, c, d)

    def scaled(self, factor: float) -> SimmSpline:
        """The spline of factor times the values (its coefficients scale with them)."""
        return SimmSpline(self.x, self.y * factor, self.b * factor, self.c * factor, self.d * factor)

    def value(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        x, y = self.x, self.y
        i = np.clip(np.searchsorted(x, q, side="right") - 1, 0, len(x) - 1)
        dx = q - x[i]
        inside = y[i] + dx * (self.b[i] + dx * (self.c[i] + dx * self.d[i]))
        return np.where(q < x[0], y[0] + self.b[0] * (q - x[0]),
                        np.where(q > x[-1], y[-1] + self.b[-1] * (q - x[-1]), inside))


@dataclass(frozen=True)
class Polynomial:
    """A polynomial, coefficients highest power first (OpenSim's LinearFunction and PolynomialFunction, Constant)."""

    coefficients: tuple[float, ...]

    def value(self, q) -> np.ndarray:
        return np.polyval(np.asarray(self.coefficients, dtype=float), np.asarray(q, dtype=float))

    def scaled(self, factor: float) -> Polynomial:
        return Polynomial(tuple(c * factor for c in self.coefficients))

    def is_identity(self) -> bool:
        c = np.trim_zeros(np.asarray(self.coefficients, dtype=float), "f")
        return len(c) == 2 and c[0] == 1.0 and c[1] == 0.0


def quartic_fit(fn, lo: float, hi: float, samples: int = 401) -> tuple[np.ndarray, float]:
    """Least-squares quartic of ``fn`` over [lo, hi]: its coefficients lowest power first (MuJoCo's ``polycoef``,
    y = c0 + c1 q + ... + c4 q^4) and the largest difference from ``fn`` over the samples (same unit as fn)."""
    q = np.linspace(lo, hi, samples)
    y = fn.value(q)
    coef = np.polynomial.polynomial.polyfit(q, y, 4)
    err = float(np.abs(np.polynomial.polynomial.polyval(q, coef) - y).max())
    return coef, err


@dataclass(frozen=True)
class Composed:
    """outer(inner(q)): a joint axis's function of a coordinate that a CoordinateCouplerConstraint makes a function
    of another (the patella's axes of ``knee_angle_beta`` = f(``knee_angle``))."""

    outer: object
    inner: object

    def value(self, q) -> np.ndarray:
        return self.outer.value(self.inner.value(q))

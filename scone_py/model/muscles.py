"""Hill-type muscles with an elastic tendon (Millard-2012 equilibrium form), compiled and vectorised.

State per muscle: activation ``a`` and fibre length ``l_m`` [m]. Each step, for every muscle of every simulation
of a batch:

* pennation with constant fibre width ``h = l_opt sin(alpha_opt)``: ``cos(alpha) = sqrt(1 - (h / l_m)^2)``;
* tendon length ``l_t = L_mtu - l_m cos(alpha)``, strain ``eps = (l_t - l_s) / l_s``, force ``F_T = Fmax f_T(eps)``;
* the fibre velocity ``v`` (normalised by ``l_opt v_max``) solves the equilibrium
  ``F_T = Fmax (a f_L(l) f_V(v) + f_P(l) + beta v) cos(alpha)`` exactly (a quadratic in each branch of f_V);
* ``dl_m/dt = v l_opt v_max`` and first-order activation dynamics.

Curves: Hyfydy's ``m2012fast`` polynomials (reference/model.md 2.4): tendon ``260.972 eps^2 + 7.9706 eps``; active
force-length ``1.5 (l-1)^3 - 2.75 (l-1)^2 + 1`` on ``(0.46899, 1.80528)``; passive ``1.08027 (l-1)^3 +
1.27368 (l-1)^2`` for ``l > 1``; force-velocity ``0.227 (v+1) / (0.227 - v)`` shortening, ``(1.6 v + 0.11) / (0.11 +
v)`` lengthening; fibre damping ``beta = 0.1``.

Activation dynamics: OpenSim 4's first-order model (``tau = tau_act (0.5 + 1.5 a)`` when rising, ``tau_deact /
(0.5 + 1.5 a)`` when falling; 0.01 / 0.04 s), OpenSim 3.3's (:func:`activation_step`) or Hyfydy's ``da/dt = (u -
a)(c1 u + c2)`` with activation rate ``c1 + c2 = 100`` and deactivation rate ``c2 = 25`` per second.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Parameter columns of a muscle table (one row per muscle); WIDTH and LMIN are derived (see derived_table).
FMAX, LOPT, LSLACK, PENNATION, VMAX, AMIN, WIDTH, LMIN = range(8)
PARAM_COLUMNS = ("max_isometric_force", "optimal_fiber_length", "tendon_slack_length", "pennation_angle",
                 "max_contraction_velocity", "minimum_activation")

#: Fibre damping of m2012fast (Hyfydy's ``xi``).
DAMPING = 0.1
#: Largest pennation angle, as OpenSim's fixed-width pennation model (cos = 0.1).
MAX_PENNATION_COS = 0.1

# m2012fast constants
FL_MIN, FL_MAX = 0.46899, 1.80528
FV_CON, FV_ECC_PLATEAU, FV_ECC = 0.227, 1.6, 0.110

#: Output channels of :func:`muscle_step` (last axis of ``out``).
OUT_TENDON_FORCE, OUT_FIBER_VELOCITY, OUT_NORM_LENGTH, OUT_NORM_VELOCITY, OUT_ACTIVE_FORCE, OUT_COS_PENNATION, \
    OUT_FL, OUT_FV, OUT_TENDON_LENGTH = range(9)
N_OUT = 9


@njit(cache=True, inline="always")
def tendon_force_norm(eps):
    """Normalised tendon force of the m2012fast tendon at strain ``eps`` (0 when slack)."""
    if eps <= 0.0:
        return 0.0
    return 260.972 * eps * eps + 7.9706 * eps


@njit(cache=True, inline="always")
def active_force_length(l):
    if l <= FL_MIN or l >= FL_MAX:
        return 0.0
    x = l - 1.0
    return 1.5 * x * x * x - 2.75 * x * x + 1.0


@njit(cache=True, inline="always")
def passive_force_length(l):
    if l <= 1.0:
        return 0.0
    x = l - 1.0
    return 1.08027 * x * x * x + 1.27368 * x * x


@njit(cache=True, inline="always")
def force_velocity(v):
    if v <= -1.0:
        return 0.0
    if v < 0.0:
        return FV_CON * (v + 1.0) / (FV_CON - v)
    return (FV_ECC_PLATEAU * v + FV_ECC) / (FV_ECC + v)


#: curve families
M2012FAST, MILLARD = 0, 1
CURVE_FAMILIES = {"m2012fast": M2012FAST, "millard2012": MILLARD}


@njit(cache=True)
def table_curve(tab, hdr, x):
    """Value and slope of a tabulated curve (cubic Hermite; linear extrapolation outside its domain)."""
    return curve_at(tab[None, None], hdr[None, None], 0, 0, x)


@njit(cache=True, inline="always")
def curve_at(tabs, hdrs, m, c, x):
    """Value and slope of curve c of muscle m in the (n_muscles, 4, N, 2) tables (cubic Hermite)."""
    x0, h = hdrs[m, c, 0], hdrs[m, c, 1]
    if x <= x0:
        return hdrs[m, c, 3] + hdrs[m, c, 5] * (x - x0), hdrs[m, c, 5]
    if x >= hdrs[m, c, 7]:
        return hdrs[m, c, 4] + hdrs[m, c, 6] * (x - hdrs[m, c, 7]), hdrs[m, c, 6]
    t = (x - x0) / h
    i = int(t)
    n = tabs.shape[2]
    if i >= n - 1:
        i = n - 2
    s = t - i
    y0, d0 = tabs[m, c, i, 0], tabs[m, c, i, 1] * h
    y1, d1 = tabs[m, c, i + 1, 0], tabs[m, c, i + 1, 1] * h
    s2 = s * s
    s3 = s2 * s
    y = (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * d0 + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * d1
    dy = ((6 * s2 - 6 * s) * (y0 - y1) + (3 * s2 - 4 * s + 1) * d0 + (3 * s2 - 2 * s) * d1) / h
    return y, dy


@njit(cache=True)
def solve_fiber_velocity_table(A, c, beta, tab, hdr):
    """v with ``A f_V(v) + beta v = c`` for a tabulated (increasing) force-velocity curve: safeguarded Newton."""
    return solve_fv(A, c, beta, tab[None, None], hdr[None, None], 0, 0)


@njit(cache=True, inline="always")
def solve_fv(A, c, beta, tabs, hdrs, m, curve, v0=0.0):
    """Safeguarded Newton from v0 (the previous step's velocity is a good start) within a safe bracket."""
    lo = -1.0 - abs(c) / beta - 1.0
    hi = 1.0 + abs(c) / beta + 1.0
    v = min(max(v0, lo), hi)
    for _ in range(60):
        fv, dfv = curve_at(tabs, hdrs, m, curve, v)
        g = A * fv + beta * v - c
        if abs(g) < 1e-13:
            break
        if g > 0.0:
            hi = v
        else:
            lo = v
        step = g / (A * dfv + beta)
        vn = v - step
        if vn <= lo or vn >= hi:
            vn = 0.5 * (lo + hi)
        v = vn
    return v


@njit(cache=True, inline="always")
def solve_fiber_velocity(A, c, beta):
    """The normalised fibre velocity v with ``A f_V(v) + beta v = c`` (A = a f_L >= 0, beta > 0).

    In each branch of f_V the equation is a quadratic with one root in the branch; the roots are computed in the
    cancellation-free form.
    """
    if c >= A:  # lengthening: A (1.6 v + 0.11) + beta v (0.11 + v) = c (0.11 + v); root >= 0
        qb = FV_ECC_PLATEAU * A + FV_ECC * beta - c
        qc = FV_ECC * (A - c)
        d = math.sqrt(max(qb * qb - 4.0 * beta * qc, 0.0))
        if qb > 0.0:
            return -2.0 * qc / (qb + d)
        return (-qb + d) / (2.0 * beta)
    if c <= -beta:  # at or beyond the maximum shortening velocity: f_V = 0
        return c / beta
    # shortening: A 0.227 (v + 1) + beta v (0.227 - v) = c (0.227 - v), i.e. beta v^2 - qb v - qc = 0; root in (-1, 0)
    qb = FV_CON * A + FV_CON * beta + c
    qc = FV_CON * (A - c)
    d = math.sqrt(max(qb * qb + 4.0 * beta * qc, 0.0))
    if qb >= 0.0:
        return -2.0 * qc / (qb + d)
    return (qb - d) / (2.0 * beta)


def derived_table(params: np.ndarray) -> np.ndarray:
    """The parameter table with the derived columns WIDTH (l_opt sin alpha_opt) and LMIN (shortest fibre)."""
    p = np.asarray(params, dtype=float)[:, :6]
    # C's sin, not numpy's: the latter's last bits depend on the CPU (scone_py.core.environment)
    width = p[:, LOPT] * np.array([math.sin(a) for a in p[:, PENNATION]], dtype=float)
    lmin = np.maximum(0.01 * p[:, LOPT], width / math.sqrt(1.0 - MAX_PENNATION_COS ** 2))
    return np.ascontiguousarray(np.column_stack([p, width, lmin]))


@njit(cache=True, inline="always")
def fiber_state(L, lm, p, out, k):
    """Pennation, tendon force and curve values at fibre length lm; writes into out[k]. Returns F_T / Fmax."""
    lopt = p[LOPT]
    ratio = p[WIDTH] / lm
    cos_a = math.sqrt(max(1.0 - ratio * ratio, MAX_PENNATION_COS * MAX_PENNATION_COS))
    lt = L - lm * cos_a
    ft = tendon_force_norm((lt - p[LSLACK]) / p[LSLACK])
    out[k, OUT_COS_PENNATION] = cos_a
    out[k, OUT_TENDON_LENGTH] = lt
    out[k, OUT_NORM_LENGTH] = lm / lopt
    return ft


@njit(cache=True, inline="always")
def activation_step(a, u, amin, dt, opensim_activation, tau):
    """Activation after dt: OpenSim's first-order model or Hyfydy's, excitation clamped to [amin, 1].

    With a third entry ``tau[2] = 1`` OpenSim 3.3's ``MuscleFirstOrderActivationDynamicModel`` instead (the
    Millard muscle's in OpenSim 3.x): the activation scaled to ``a_hat = (a - amin) / (1 - amin)``, the excitation
    clamped to [0, 1], ``tau = tau_act (0.5 + 1.5 a_hat)`` when rising and ``tau_deact (0.5 + 1.5 a_hat)`` (a
    product, where OpenSim 4 divides) when falling, ``da/dt = (u - a_hat) / tau``."""
    if opensim_activation and tau.shape[0] > 2 and tau[2] != 0.0:
        e3 = min(max(u, 0.0), 1.0)
        a_hat = (a - amin) / (1.0 - amin)
        t3 = tau[0] * (0.5 + 1.5 * a_hat) if e3 > a_hat else tau[1] * (0.5 + 1.5 * a_hat)
        return min(max(a + dt * (e3 - a_hat) / t3, amin), 1.0)
    e = min(max(u, amin), 1.0)
    if opensim_activation:
        t = tau[0] * (0.5 + 1.5 * a) if e > a else tau[1] / (0.5 + 1.5 * a)
        dadt = (e - a) / t
    else:
        c2 = tau[1]
        dadt = (e - a) * ((tau[0] - c2) * e + c2)
    return min(max(a + dt * dadt, amin), 1.0)


@njit(cache=True, inline="always")
def _muscle_outputs(out, k, p, ft, A, fl, fv, v, a, u, lm, dt, opensim_activation, tau):
    """Write the force and velocity channels of muscle k and return its state after dt (both curve families):
    ft normalised tendon force, A = a * fl, v fibre velocity [vmax], lm fibre length [m]."""
    vel = v * p[LOPT] * p[VMAX]
    out[k, OUT_TENDON_FORCE] = ft * p[FMAX]
    out[k, OUT_FIBER_VELOCITY] = vel
    out[k, OUT_NORM_VELOCITY] = v * p[VMAX]
    out[k, OUT_ACTIVE_FORCE] = p[FMAX] * A * fv
    out[k, OUT_FL] = fl
    out[k, OUT_FV] = fv
    return activation_step(a, u, p[AMIN], dt, opensim_activation, tau), max(lm + dt * vel, p[LMIN])


@njit(cache=True, inline="always")
def muscle_one(L, u, a, lm, p, dt, opensim_activation, tau, out, k):
    """One muscle for one step: writes the channels OUT_* into out[k] at the current state and returns the
    state (activation, fibre length) after dt by explicit Euler.

    L: MTU length [m]; u: excitation; a, lm: activation and fibre length [m]; p: the muscle's parameter row;
    tau: (activation, deactivation) time constants [s] for OpenSim's dynamics, or rates [1/s] for Hyfydy's.
    """
    ft = fiber_state(L, lm, p, out, k)
    lnorm = out[k, OUT_NORM_LENGTH]
    cos_a = out[k, OUT_COS_PENNATION]
    fl = active_force_length(lnorm)
    fp = passive_force_length(lnorm)
    A = a * fl
    v = solve_fiber_velocity(A, ft / cos_a - fp, DAMPING)
    lmin = p[LMIN]
    if lm <= lmin and v < 0.0:
        v = 0.0
    fv = force_velocity(v)
    return _muscle_outputs(out, k, p, ft, A, fl, fv, v, a, u, lm, dt, opensim_activation, tau)


@njit(cache=True)
def muscle_step(L, u, act, lm, params, dt, opensim_activation, tau, out):
    """One step of muscles flattened over a batch (index k = sim * n_muscles + muscle); act and lm in place."""
    nm = params.shape[0]
    for k in range(L.shape[0]):
        act[k], lm[k] = muscle_one(L[k], u[k], act[k], lm[k], params[k % nm], dt, opensim_activation, tau, out, k)


@njit(cache=True)
def equilibrate(L, act, params, lm_out, iterations=60):
    """Fibre lengths at which tendon and fibre forces balance with zero fibre velocity (bisection)."""
    nm = params.shape[0]
    scratch = np.zeros((1, N_OUT))
    for k in range(L.shape[0]):
        p = params[k % nm]
        lo = p[LMIN]
        hi = max(L[k], lo * 1.0001)
        for _ in range(iterations):
            mid = 0.5 * (lo + hi)
            ft = fiber_state(L[k], mid, p, scratch, 0)
            ln = scratch[0, OUT_NORM_LENGTH]
            fm = (act[k] * active_force_length(ln) + passive_force_length(ln)) * scratch[0, OUT_COS_PENNATION]
            if ft > fm:
                lo = mid  # tendon too long: fibre must lengthen
            else:
                hi = mid
        lm_out[k] = 0.5 * (lo + hi)


# -- the Millard family (tabulated OpenSim curves; scone_py.model.millard) ------------------------------------------


@njit(cache=True, inline="always")
def fiber_state_millard(L, lm, p, out, k, tabs, hdrs, m):
    """As fiber_state, with muscle m's tabulated tendon curve (of normalised tendon length)."""
    ratio = p[WIDTH] / lm
    cos_a = math.sqrt(max(1.0 - ratio * ratio, MAX_PENNATION_COS * MAX_PENNATION_COS))
    lt = L - lm * cos_a
    out[k, OUT_COS_PENNATION] = cos_a
    out[k, OUT_TENDON_LENGTH] = lt
    out[k, OUT_NORM_LENGTH] = lm / p[LOPT]
    return max(curve_at(tabs, hdrs, m, 2, lt / p[LSLACK])[0], 0.0)


@njit(cache=True, inline="always")
def muscle_one_millard(L, u, a, lm, p, dt, opensim_activation, tau, out, k, tabs, hdrs, m):
    """As muscle_one, with muscle m's tabulated Millard curves."""
    ft = fiber_state_millard(L, lm, p, out, k, tabs, hdrs, m)
    lnorm = out[k, OUT_NORM_LENGTH]
    cos_a = out[k, OUT_COS_PENNATION]
    fl = curve_at(tabs, hdrs, m, 0, lnorm)[0]
    fp = max(curve_at(tabs, hdrs, m, 1, lnorm)[0], 0.0)
    A = a * fl
    v = solve_fv(A, ft / cos_a - fp, DAMPING, tabs, hdrs, m, 3, out[k, OUT_NORM_VELOCITY] / p[VMAX])
    lmin = p[LMIN]
    if lm <= lmin and v < 0.0:
        v = 0.0
    fv = curve_at(tabs, hdrs, m, 3, v)[0]
    return _muscle_outputs(out, k, p, ft, A, fl, fv, v, a, u, lm, dt, opensim_activation, tau)


@njit(cache=True)
def muscle_step_millard(L, u, act, lm, params, dt, opensim_activation, tau, out, tabs, hdrs, cidx):
    """cidx: per muscle, the index of its curve set in tabs / hdrs (muscles with equal curves share one)."""
    nm = params.shape[0]
    for k in range(L.shape[0]):
        m = k % nm
        act[k], lm[k] = muscle_one_millard(L[k], u[k], act[k], lm[k], params[m], dt, opensim_activation, tau, out,
                                           k, tabs, hdrs, cidx[m])


@njit(cache=True)
def equilibrate_millard(L, act, params, lm_out, tabs, hdrs, cidx, iterations=60):
    nm = params.shape[0]
    scratch = np.zeros((1, N_OUT))
    for k in range(L.shape[0]):
        p = params[k % nm]
        m = cidx[k % cidx.shape[0]]  # params may hold one row per simulation and muscle, cidx one per muscle
        lo = p[LMIN]
        hi = max(L[k], lo * 1.0001)
        for _ in range(iterations):
            mid = 0.5 * (lo + hi)
            ft = fiber_state_millard(L[k], mid, p, scratch, 0, tabs, hdrs, m)
            ln = scratch[0, OUT_NORM_LENGTH]
            fl = curve_at(tabs, hdrs, m, 0, ln)[0]
            fp = max(curve_at(tabs, hdrs, m, 1, ln)[0], 0.0)
            if ft > (act[k] * fl + fp) * scratch[0, OUT_COS_PENNATION]:
                lo = mid
            else:
                hi = mid
        lm_out[k] = 0.5 * (lo + hi)


def no_tables(n_muscles: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Placeholder curve tables for the m2012fast family (which uses closed forms)."""
    return np.zeros((1, 4, 2, 2)), np.zeros((1, 4, 8)), np.zeros(n_muscles, dtype=np.int64)


def equilibrate_family(L, act, params, lm_out, family, tables) -> None:
    """Static equilibrium fibre lengths for either curve family."""
    if family == MILLARD:
        equilibrate_millard(L, act, params, lm_out, *tables)
    else:
        equilibrate(L, act, params, lm_out)


def isometric_tendon_force(L: np.ndarray, act: np.ndarray, params: np.ndarray, family: int = M2012FAST,
                           tables: tuple | None = None) -> np.ndarray:
    """Tendon force [N] at static equilibrium for MTU lengths L (..., n_muscles) and activations."""
    shape = np.shape(L)
    Lf = np.ascontiguousarray(L, dtype=float).reshape(-1)
    af = np.ascontiguousarray(np.broadcast_to(act, shape), dtype=float).reshape(-1)
    lm = np.empty_like(Lf)
    params = derived_table(params)
    tabs, hdrs, cidx = tables if tables is not None else no_tables(params.shape[0])
    equilibrate_family(Lf, af, params, lm, family, (tabs, hdrs, cidx))
    out = np.zeros((Lf.size, N_OUT))
    nm = params.shape[0]
    for k in range(Lf.size):
        m = k % nm
        if family == MILLARD:
            ft = fiber_state_millard(Lf[k], lm[k], params[m], out, k, tabs, hdrs, cidx[m])
        else:
            ft = fiber_state(Lf[k], lm[k], params[m], out, k)
        out[k, OUT_TENDON_FORCE] = ft * params[m, FMAX]
    return out[:, OUT_TENDON_FORCE].reshape(shape)

"""Coordinate limit forces with OpenSim's ``CoordinateLimitForce`` semantics.

Limits and transition are in degrees for rotational coordinates, stiffness in N m/deg, damping in
N m/(deg/s) (opensim-core ``CoordinateLimitForce.cpp``). With ``w = pi/180``, ``K_up = k_up / w``,
``q_up = w upper``: the upper stiffness ramps from 0 at ``q_up`` to ``K_up`` at ``q_up + w transition`` with
Simbody's smooth step ``10 t^3 - 15 t^4 + 6 t^5``, the lower one mirrors it below ``q_low``, and

    tau = -K_up(q) (q - q_up) + K_low(q) (q_low - q) - (d / w)(K_up(q)/K_up + K_low(q)/K_low) q'.
"""
from __future__ import annotations

import math

from numba import njit

UPPER_LIMIT, UPPER_STIFFNESS, LOWER_LIMIT, LOWER_STIFFNESS, DAMPING, TRANSITION = range(6)
#: limit laws
OPENSIM, HYFYDY = 0, 1
#: columns of a Hyfydy joint limit: range in degrees, stiffness [N m/rad], damping (see hyfydy_limit_torque)
HYFYDY_COLUMNS = ("lower_limit", "upper_limit", "limit_stiffness", "limit_damping")
PARAM_COLUMNS = ("upper_limit", "upper_stiffness", "lower_limit", "lower_stiffness", "damping", "transition")
DEG = math.pi / 180.0


@njit(cache=True)
def smooth_step(t):
    if t <= 0.0:
        return 0.0
    if t >= 1.0:
        return 1.0
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


@njit(cache=True)
def limit_torque(q, qdot, prm, rotational):
    """Generalised force [N m or N] of one limit force at coordinate value q and speed qdot (SI units)."""
    w = DEG if rotational else 1.0
    q_up, q_low = w * prm[UPPER_LIMIT], w * prm[LOWER_LIMIT]
    k_up, k_low = prm[UPPER_STIFFNESS] / w, prm[LOWER_STIFFNESS] / w
    width = w * prm[TRANSITION]
    s_up = smooth_step((q - q_up) / width)
    s_low = 1.0 - smooth_step((q - (q_low - width)) / width)
    K_up = k_up * s_up
    K_low = k_low * s_low
    damp = prm[DAMPING] / w
    return -K_up * (q - q_up) + K_low * (q_low - q) - damp * (s_up + s_low) * qdot


@njit(cache=True)
def hyfydy_limit_torque(q, qdot, prm):
    """Hyfydy's joint limit torque ``-k theta (1 + d omega)`` (``joint_force_pnld``; Hyfydy user manual).

    prm: (lower [deg], upper [deg], k [N m/rad], d). theta is the violation beyond the range [rad]; omega is read
    as the rate of further violation (qdot signed like theta) so that the term damps at both limits, and the factor
    is not allowed below zero (the torque never pulls further out).
    """
    lo, hi = prm[0] * DEG, prm[1] * DEG
    if q < lo:
        theta = q - lo
        rate = -qdot
    elif q > hi:
        theta = q - hi
        rate = qdot
    else:
        return 0.0
    return -prm[2] * theta * max(1.0 + prm[3] * rate, 0.0)

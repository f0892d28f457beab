"""Torque and force laws of the orthoses (compiled; the plant calls :func:`device_forces` every integration step).

Angles are the model's coordinate (OpenSim's sign: ``ankle_angle`` > 0 is dorsiflexion); a device *moment* is the
generalised force it applies to its coordinate [N m], positive in the coordinate's positive direction.

* ``LINEAR`` -- OpenSim's ``CoordinateLimitForce`` (``scone_py.model.limits``): no moment inside the neutral range
  ``[lower_limit, upper_limit]`` [deg], ``stiffness`` [N m/deg] outside it, ramped in over ``transition`` [deg],
  damping [N m/(deg/s)] outside the range only. Seeds 001, 003 and 004.
* ``VISCOELASTIC`` -- seed 000, eq. 1: ``tau = [-a ln|w| - b] theta + c |w|^d``, theta the deformation from the
  neutral angle [deg], w its rate [deg/s]; coefficients (a, b, c, d) for w < -w_b and for w > w_b (Table 1, with
  w_b = 5 deg/s); in between, the stiffness blends linearly and the damping term fades linearly to zero at w = 0
  (continuous, free of the log and negative-exponent singularities at w = 0, and a pure spring at rest; see
  :func:`viscoelastic_torque`). tau is the torque that deforms the orthosis, as the
  dynamometer measured it; the orthosis applies ``-tau`` to the ankle. Units: docs/devices.md explains why Table 1
  reads in degrees and degrees per second.
* ``EXPONENTIAL`` -- seed 002, eq. 2.2: ``T = c1 exp(c2 (theta - c3))``, theta in degrees, T [N m] dorsiflexing.
* ``MOTOR`` -- a Hyfydy ``joint_motor``, one row per coordinate of its joint: ``tau = input + k (target - q) -
  d qd``, clamped to ``[-max_torque, max_torque]``, where ``input`` [N m] is what the controllers send to the
  actuator named like the coordinate (SCONE's torso reflexes, ``BodyOrientationReflex { target = lumbar_extension }``).
  Hyfydy's motor acts on the joint's 3D rotation vector and clamps the torque's magnitude; per coordinate it is the
  same for rotations about one axis, and close to it for small rotations.
* ``POINT_TO_POINT`` -- seed 002, eq. 2.3: ``F = a exp(b d)`` [N], tension positive (OpenSim's
  ``ExpressionBasedPointToPointForce``: a positive force pulls the two points together), applied along the line
  between two body points; ``d`` [m] is their distance or a named muscle's fibre length. The moment on the
  coordinate is ``F r`` with the moment arm ``r = -dd_points/dq``.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from scone_py.model import limits as lim
from scone_py.model.contact import add_point_force

#: device laws (column LAW of a device row)
LINEAR, VISCOELASTIC, EXPONENTIAL, POINT_TO_POINT, MOTOR = range(5)
LAW_NAMES = ("linear", "viscoelastic", "exponential", "point_to_point", "motor")

#: integer columns of a device row
LAW, QPOS, DOF, SITE1, SITE2, BODY1, BODY2, MUSCLE, BELOW1, BELOW2, JOINT, LENGTH_MODE = range(12)
N_INDEX = 12
#: length modes of POINT_TO_POINT
DISTANCE, FIBER_LENGTH = 0, 1
#: float parameter columns per law (the rest of the N_PARAMS columns are unused)
LINEAR_COLUMNS = lim.PARAM_COLUMNS
VISCOELASTIC_COLUMNS = ("a_neg", "b_neg", "c_neg", "d_neg", "a_pos", "b_pos", "c_pos", "d_pos", "blend_velocity",
                        "neutral_angle")
EXPONENTIAL_COLUMNS = ("c1", "c2", "c3")
POINT_TO_POINT_COLUMNS = ("a", "b")
MOTOR_COLUMNS = ("input", "stiffness", "damping", "target", "max_torque")
MOTOR_INPUT = 0
N_PARAMS = 10
#: output channels per device and simulation
OUT_MOMENT, OUT_POWER, OUT_WORK, OUT_FORCE, LAST_X, LAST_GEN = range(6)
N_OUT = 6
DEG = math.pi / 180.0


@njit(cache=True)
def _stiffness(w_abs, a, b):
    return -a * math.log(w_abs) - b


@njit(cache=True)
def viscoelastic_torque(theta_deg, w_deg, prm):
    """Seed 000's deformation torque tau [N m] at deformation theta [deg] and rate w [deg/s] (see module doc).

    Beyond the band |w| < w_b, eq. 1 with that side's coefficients. Inside it, the stiffness ``-a ln|w| - b`` is
    blended linearly in w from its value at -w_b to its value at +w_b, and the damping term is that side's value at
    |w| = w_b scaled by |w| / w_b, so the orthosis at rest is a pure spring (no moment at its neutral angle)."""
    wb = prm[8]
    if w_deg <= -wb:
        return _stiffness(-w_deg, prm[0], prm[1]) * theta_deg + prm[2] * (-w_deg) ** prm[3]
    if w_deg >= wb:
        return _stiffness(w_deg, prm[4], prm[5]) * theta_deg + prm[6] * w_deg ** prm[7]
    t = (w_deg + wb) / (2.0 * wb)
    k = (1.0 - t) * _stiffness(wb, prm[0], prm[1]) + t * _stiffness(wb, prm[4], prm[5])
    if w_deg < 0.0:
        damping = prm[2] * wb ** prm[3] * (-w_deg / wb)
    else:
        damping = prm[6] * wb ** prm[7] * (w_deg / wb)
    return k * theta_deg + damping


@njit(cache=True)
def joint_moment(law, q, qd, prm):
    """Moment [N m] of a device of a rotational law at coordinate value q [rad] and speed qd [rad/s]."""
    if law == LINEAR:
        return lim.limit_torque(q, qd, prm, np.bool_(True))  # (a constant True would be compiled apart)
    if law == VISCOELASTIC:
        return -viscoelastic_torque(q / DEG - prm[9], qd / DEG, prm)
    if law == EXPONENTIAL:
        return prm[0] * math.exp(prm[1] * (q / DEG - prm[2]))
    if law == MOTOR:
        tau = prm[0] + prm[1] * (prm[3] - q) - prm[2] * qd
        return min(max(tau, -prm[4]), prm[4])
    return 0.0


@njit(cache=True)
def point_force(d, prm):
    """Tension [N] of the point-to-point law at length d [m]."""
    return prm[0] * math.exp(prm[1] * d)


@njit(cache=True)
def _axis_moment(p, ax, ay, az, anchor, f0, f1, f2):
    """Moment about the hinge axis (ax, ay, az) through ``anchor`` of the force f applied at point p."""
    rx, ry, rz = p[0] - anchor[0], p[1] - anchor[1], p[2] - anchor[2]
    return ax * (ry * f2 - rz * f1) + ay * (rz * f0 - rx * f2) + az * (rx * f1 - ry * f0)


@njit(cache=True)
def device_forces(s, idx, prm, qpos, qvel, site_xpos, xipos, xanchor, xaxis, lm, xfrc, qfrc, out):
    """Apply every device of simulation s: moments into qfrc_applied, point forces into xfrc_applied (both
    already holding the plant's other forces), and write moment, power, cumulative work and force into out[s].

    The work is integrated along the displacement by the trapezoidal rule over the evaluations (every integration
    step and sensor update): ``W += (g_last + g) / 2 (x - x_last)`` with x the coordinate and g the moment (for a
    point-to-point force, x the points' distance and g the negated tension), so that it does not depend on how the
    integrator advances positions from velocities. LAST_X starts as NaN (no displacement before the first call)."""
    for i in range(idx.shape[0]):
        law = idx[i, LAW]
        q, qd = qpos[s, idx[i, QPOS]], qvel[s, idx[i, DOF]]
        p = prm[s, i]
        force = 0.0
        x = q
        if law == POINT_TO_POINT:
            p1, p2 = site_xpos[s, idx[i, SITE1]], site_xpos[s, idx[i, SITE2]]
            rx, ry, rz = p2[0] - p1[0], p2[1] - p1[1], p2[2] - p1[2]
            dist = math.sqrt(rx * rx + ry * ry + rz * rz)
            length = lm[s, idx[i, MUSCLE]] if idx[i, LENGTH_MODE] == FIBER_LENGTH else dist
            force = point_force(length, p)
            x = dist
            k = force / dist
            f0, f1, f2 = k * rx, k * ry, k * rz  # on body 1 at p1 (towards p2); body 2 gets the opposite at p2
            j = idx[i, JOINT]
            ax, ay, az = xaxis[s, j, 0], xaxis[s, j, 1], xaxis[s, j, 2]
            moment = 0.0
            for which in range(2):
                b = idx[i, BODY1 + which]
                pt = p1 if which == 0 else p2
                sg = 1.0 if which == 0 else -1.0
                g0, g1, g2 = sg * f0, sg * f1, sg * f2
                add_point_force(xfrc, s, b, xipos, pt[0], pt[1], pt[2], g0, g1, g2)
                if idx[i, BELOW1 + which]:
                    moment += _axis_moment(pt, ax, ay, az, xanchor[s, j], g0, g1, g2)
        else:
            moment = joint_moment(law, q, qd, p)
            qfrc[s, idx[i, DOF]] += moment
        g = -force if law == POINT_TO_POINT else moment
        if out[s, i, LAST_X] == out[s, i, LAST_X]:  # not NaN
            out[s, i, OUT_WORK] += 0.5 * (out[s, i, LAST_GEN] + g) * (x - out[s, i, LAST_X])
        out[s, i, LAST_X] = x
        out[s, i, LAST_GEN] = g
        power = moment * qd
        out[s, i, OUT_MOMENT] = moment
        out[s, i, OUT_POWER] = power
        out[s, i, OUT_FORCE] = force

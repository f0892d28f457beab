"""Hunt-Crossley contact of spheres on the ground plane, as Simbody computes it (OpenSim's HuntCrossleyForce).

Per sphere of radius R with penetration depth x into the ground (normal n = +y, ground at y = 0), both surfaces
sharing one parameter set (Simbody ``HuntCrossleyForceImpl::calcForce``, reference/model.md 2.3):

* Simbody stores each stiffness as ``k^(2/3)``; two equal surfaces give ``k_e = k^(2/3) / 2`` and the Hertz force
  ``f_H = 4/3 k_e x sqrt(R k_e x)``;
* the contact point lies halfway into the penetration, its velocity ``v`` includes the foot's rotation;
  with the penetration rate ``x' = -v.n``, the normal force is ``f = f_H (1 + 1.5 c x')``, applied only when
  positive;
* friction with slip speed ``s = |v_t|`` and transition velocity ``v_t0``: ``r = s / v_t0``,
  ``F_t = f (min(r, 1)(mu_d + 2 (mu_s - mu_d) / (1 + r^2)) + mu_v s)`` against the slip. As in Simbody, ``f`` here
  is the unclipped normal force. scone-py's plant divides it by ``1 + (|F_t| / s) dt / m`` (m: the mass of the
  sphere's body), the backward-Euler force of the equivalent damper: the explicit law chatters at a 0.5 ms step
  (docs/fidelity.md); at slips above the transition velocity the factor is close to 1.
"""
from __future__ import annotations

import math

from numba import njit

#: columns of a contact parameter row
STIFFNESS, DISSIPATION, STATIC_FRICTION, DYNAMIC_FRICTION, VISCOUS_FRICTION, TRANSITION_VELOCITY = range(6)
#: derived column: Simbody's effective stiffness k^(2/3) / 2 of two equal surfaces (see derived_table)
EFFECTIVE_STIFFNESS = 6
#: optional column (the plant's rows: after the radius): integration step / mass of the sphere's body [s/kg], for the
#: semi-implicit friction; rows without it use the explicit law
STEP_PER_MASS = 8
#: plant table column: dt / m for the semi-implicit normal damping (contact_damping = semi_implicit), 0 for explicit
DAMPING_STEP_PER_MASS = 9
#: foot contact models (the model block's ``contact_model``): scone-py's Hunt-Crossley kernel, or MuJoCo's own contact
CONTACT_MODELS = ("hunt_crossley", "mujoco")
PARAM_COLUMNS = ("stiffness", "dissipation", "static_friction", "dynamic_friction", "viscous_friction",
                 "transition_velocity")


def derived_table(params):
    """Contact parameter rows with the derived EFFECTIVE_STIFFNESS column appended."""
    import numpy as np

    p = np.asarray(params, dtype=float).reshape(-1, 6)
    return np.ascontiguousarray(np.column_stack([p, p[:, STIFFNESS] ** (2.0 / 3.0) * 0.5]))


@njit(cache=True)
def sphere_force(px, py, pz, vx, vy, vz, wx, wy, wz, radius, prm, out):
    """Force on one sphere (centre p, centre velocity v, body angular velocity w) and its application point.

    out[0:3] = force [N] (world), out[3:6] = the point where it acts (world), out[6] = depth [m].
    Returns True when the sphere touches the ground.
    """
    depth = radius - py
    for i in range(7):
        out[i] = 0.0
    if depth <= 0.0:
        return False
    # contact point halfway into the penetration
    cx, cy, cz = px, -0.5 * depth, pz
    rx, ry, rz = cx - px, cy - py, cz - pz
    # velocity of the contact point on the sphere's body: v + w x r
    ux = vx + wy * rz - wz * ry
    uy = vy + wz * rx - wx * rz
    uz = vz + wx * ry - wy * rx
    k = prm[EFFECTIVE_STIFFNESS]
    c = prm[DISSIPATION]
    f_hertz = (4.0 / 3.0) * k * depth * math.sqrt(radius * k * depth)
    rate = -uy  # penetration rate (ground minus sphere velocity, along the normal)
    if prm.shape[0] > DAMPING_STEP_PER_MASS and prm[DAMPING_STEP_PER_MASS] > 0.0:
        # semi-implicit normal damping: the dissipation term is a damper b = 1.5 c f_hertz on the penetration rate;
        # dividing it by 1 + b dt / m is the backward-Euler force of that damper on mass m (as for the friction)
        b = 1.5 * c * f_hertz
        f = f_hertz + b * rate / (1.0 + b * prm[DAMPING_STEP_PER_MASS])
    else:
        f = f_hertz * (1.0 + 1.5 * c * rate)
    fy = f if f > 0.0 else 0.0
    fx = 0.0
    fz = 0.0
    slip = math.sqrt(ux * ux + uz * uz)
    if slip != 0.0:
        us, ud, uv = prm[STATIC_FRICTION], prm[DYNAMIC_FRICTION], prm[VISCOUS_FRICTION]
        r = slip / prm[TRANSITION_VELOCITY]
        ff = f * (min(r, 1.0) * (ud + 2.0 * (us - ud) / (1.0 + r * r)) + uv * slip)
        if prm.shape[0] > STEP_PER_MASS:
            # semi-implicit friction: as a damper b = |ff| / slip on the contact point, the explicit force is
            # unstable once b dt / m > 2 (below the transition velocity b ~ mu f / v_t0, thousands of N s/m);
            # dividing by 1 + b dt / m is the backward-Euler force of that damper on mass m
            ff = ff / (1.0 + abs(ff) / slip * prm[STEP_PER_MASS])
        fx = -ff * ux / slip
        fz = -ff * uz / slip
    out[0] = fx
    out[1] = fy
    out[2] = fz
    out[3] = cx
    out[4] = cy
    out[5] = cz
    out[6] = depth
    return True


@njit(cache=True)
def add_point_force(xfrc, s, b, xipos, px, py, pz, fx, fy, fz):
    """Add the force (fx, fy, fz) [N] applied at world point p to body b's xfrc_applied of simulation s (force,
    and its moment about the body's centre of mass)."""
    rx, ry, rz = px - xipos[s, b, 0], py - xipos[s, b, 1], pz - xipos[s, b, 2]
    xfrc[s, b, 0] += fx
    xfrc[s, b, 1] += fy
    xfrc[s, b, 2] += fz
    xfrc[s, b, 3] += ry * fz - rz * fy
    xfrc[s, b, 4] += rz * fx - rx * fz
    xfrc[s, b, 5] += rx * fy - ry * fx

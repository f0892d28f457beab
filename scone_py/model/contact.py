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

from scone_py.scenario.blocks.model import CONTACT_MODELS  # noqa: F401  (the model block declares them)

#: columns of a contact parameter row
STIFFNESS, DISSIPATION, STATIC_FRICTION, DYNAMIC_FRICTION, VISCOUS_FRICTION, TRANSITION_VELOCITY = range(6)
#: derived column: Simbody's effective stiffness k^(2/3) / 2 of two equal surfaces (see derived_table)
EFFECTIVE_STIFFNESS = 6
#: optional column (the plant's rows: after the radius): integration step / mass of the sphere's body [s/kg], for the
#: semi-implicit friction; rows without it use the explicit law
STEP_PER_MASS = 8
#: plant table column: dt / m for the semi-implicit normal damping (contact_damping = semi_implicit), 0 for explicit
DAMPING_STEP_PER_MASS = 9
#: plant table column: the friction integration (FRICTION_SCHEMES index)
FRICTION_SCHEME = 10
#: plant table column: the ground plane's slope [rad] about z (0: level ground through the origin)
GROUND_SLOPE = 11
#: plant table column: 1 where the explicit and semi-implicit friction read the normal force applied (never negative;
#: the model block's ``friction_normal_force = clamped``), 0 (or absent) where they read the Hunt-Crossley force
#: itself, as Simbody's HuntCrossleyForce does: negative while a sphere leaves the ground faster than 1 / (1.5 c)
FRICTION_CLAMPED = 12
#: the model block's friction_normal_force choices, by FRICTION_CLAMPED value
FRICTION_NORMAL_FORCES = ("hunt_crossley", "clamped")
#: integration of the friction law (the model block's ``friction_integration``, default per model kind in
#: model.compile): ``explicit``, Simbody's law as it is (chatters above a 0.25 ms step); ``semi_implicit``, per sphere
#: the backward-Euler force of the law's damper; ``implicit``, backward Euler of the damper on each foot with the
#: contact point's other accelerations predicted from the last step; ``exponential``, the same with the damper's
#: exact decay (implicit_friction)
FRICTION_SCHEMES = ("explicit", "semi_implicit", "implicit", "exponential")
#: contact_out columns after force (0-2), point (3-5) and depth (6): the contact point's tangential velocity x, z
#: at the state [m/s] (7, 8), then the friction's step state, written by each integration step: the friction force
#: applied x, z [N] (9, 10), the tangential velocity x, z it was computed at (11, 12), and 1 once they are set (13);
#: 14-16 are implicit_friction's scratch
OUT_SLIP_X, OUT_SLIP_Z, OUT_LAST_FX, OUT_LAST_FZ, OUT_LAST_UX, OUT_LAST_UZ, OUT_VALID = range(7, 14)
_DAMPER, _PRED_X, _PRED_Z = range(14, 17)
N_OUT = 17
PARAM_COLUMNS = ("stiffness", "dissipation", "static_friction", "dynamic_friction", "viscous_friction",
                 "transition_velocity")


def derived_table(params):
    """Contact parameter rows with the derived EFFECTIVE_STIFFNESS column appended."""
    import numpy as np

    p = np.asarray(params, dtype=float).reshape(-1, 6)
    # C's pow, not numpy's power: the latter's last bits depend on the CPU (scone_py.core.environment)
    effective = np.array([math.pow(k, 2.0 / 3.0) for k in p[:, STIFFNESS]], dtype=float)
    return np.ascontiguousarray(np.column_stack([p, effective * 0.5]))


@njit(cache=True)
def sphere_force(px, py, pz, vx, vy, vz, wx, wy, wz, radius, prm, out):
    """Force on one sphere (centre p, centre velocity v, body angular velocity w) and its application point.

    out[0:3] = force [N] (world), out[3:6] = the point where it acts (world), out[6] = depth [m].
    Returns True when the sphere touches the ground.
    """
    depth = radius - py
    for i in range(7):
        out[i] = 0.0
    # contact point halfway into the penetration
    cx, cy, cz = px, -0.5 * depth, pz
    rx, ry, rz = cx - px, cy - py, cz - pz
    # velocity of the contact point on the sphere's body: v + w x r
    ux = vx + wy * rz - wz * ry
    uy = vy + wz * rx - wx * rz
    uz = vz + wx * ry - wy * rx
    if out.shape[0] > OUT_SLIP_Z:
        out[OUT_SLIP_X] = ux
        out[OUT_SLIP_Z] = uz
    if depth <= 0.0:
        return False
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
    # FRICTION_SCHEMES index; rows without the column: semi-implicit when they have STEP_PER_MASS, else explicit
    scheme = prm[FRICTION_SCHEME] if prm.shape[0] > FRICTION_SCHEME else (1.0 if prm.shape[0] > STEP_PER_MASS else 0.0)
    if slip != 0.0 and scheme < 2.0:  # implicit and exponential: solved per body afterwards (implicit_friction)
        # Simbody's friction is mu times the Hunt-Crossley force f, also where f < 0 (no normal force is applied
        # then): a friction that pushes the slip on, a negative damper (docs/models.md, "The friction's normal
        # force"); with FRICTION_CLAMPED, mu times the normal force applied, as the implicit schemes read it
        normal = fy if prm.shape[0] > FRICTION_CLAMPED and prm[FRICTION_CLAMPED] > 0.0 else f
        ff = friction_magnitude(normal, slip, prm)
        if scheme == 1.0:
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
def friction_magnitude(f, slip, prm):
    """Simbody's friction force magnitude [N] at slip speed ``slip`` [m/s] under normal force f [N]."""
    us, ud, uv = prm[STATIC_FRICTION], prm[DYNAMIC_FRICTION], prm[VISCOUS_FRICTION]
    r = slip / prm[TRANSITION_VELOCITY]
    return f * (min(r, 1.0) * (ud + 2.0 * (us - ud) / (1.0 + r * r)) + uv * slip)


@njit(cache=True)
def implicit_friction(s, sph_idx, prm, cout, body, exponential):
    """Friction of the spheres on ``body`` (sph_idx[i, 1] == body) of simulation s by backward Euler, into
    cout[s, i, 0] and [2].

    Per sphere the friction is a damper ``c_i`` = (Simbody's friction force / slip) at the current slip u_i (the
    contact point's tangential velocity), acting on the velocity at the end of the step. That is predicted as
    ``w_i`` = u_i + dt a_i, where dt a_i is what the body's other forces add over the step, estimated from the last
    step: the velocity change minus what the friction applied then gave (dt / m times the body's total friction, m
    the body's subtree mass). The spheres of a body share its mass: backward Euler gives their total S = -sum_i c_i
    (w_i + dt S / m), and F_i = -c_i (w_i + dt S / m). ``exponential`` replaces backward Euler's decay factor
    1 / (1 + C dt / m) of the damper-weighted mean velocity by the exact (1 - exp(-C dt / m)) / (C dt / m), C = sum
    c_i. Under a steady load both give the explicit law's force and slip at any step; the explicit law itself is
    unstable once c dt / m > 2 (docs/fidelity.md)."""
    tx = 0.0
    tz = 0.0
    for i in range(sph_idx.shape[0]):
        if sph_idx[i, 1] != body:
            continue
        if cout[s, i, OUT_VALID] > 0.0:
            tx += cout[s, i, OUT_LAST_FX]
            tz += cout[s, i, OUT_LAST_FZ]
    dtm = 0.0  # dt / m, the same for all spheres of the body
    csum = 0.0
    px = 0.0
    pz = 0.0
    ux = 0.0
    uz = 0.0
    for i in range(sph_idx.shape[0]):
        if sph_idx[i, 1] != body:
            continue
        dtm = prm[i, STEP_PER_MASS]
        wx, wz = cout[s, i, OUT_SLIP_X], cout[s, i, OUT_SLIP_Z]
        if cout[s, i, OUT_VALID] > 0.0:
            wx += (cout[s, i, OUT_SLIP_X] - cout[s, i, OUT_LAST_UX]) - dtm * tx
            wz += (cout[s, i, OUT_SLIP_Z] - cout[s, i, OUT_LAST_UZ]) - dtm * tz
        c = 0.0
        f = cout[s, i, 1]
        if cout[s, i, 6] > 0.0 and f > 0.0:
            # the law's secant damping at the current slip: at a steady slip the step's end velocity is that slip,
            # so the force is the law's (the secant at the predicted velocity would be too small once the
            # prediction passes the transition velocity)
            slip = math.sqrt(cout[s, i, OUT_SLIP_X] ** 2 + cout[s, i, OUT_SLIP_Z] ** 2)
            if slip > 0.0:
                c = friction_magnitude(f, slip, prm[i]) / slip
            else:  # the slope at zero slip
                c = f * ((2.0 * prm[i, STATIC_FRICTION] - prm[i, DYNAMIC_FRICTION]) / prm[i, TRANSITION_VELOCITY]
                         + prm[i, VISCOUS_FRICTION])
        cout[s, i, _DAMPER] = c
        cout[s, i, _PRED_X] = wx
        cout[s, i, _PRED_Z] = wz
        csum += c
        px += c * wx
        pz += c * wz
        ux += c * cout[s, i, OUT_SLIP_X]
        uz += c * cout[s, i, OUT_SLIP_Z]
    if csum <= 0.0:
        for i in range(sph_idx.shape[0]):
            if sph_idx[i, 1] == body:
                cout[s, i, 0] = 0.0
                cout[s, i, 2] = 0.0
        return
    x = csum * dtm
    if exponential:
        phi = (1.0 - math.exp(-x)) / x if x > 1e-8 else 1.0 - 0.5 * x
    else:
        phi = 1.0 / (1.0 + x)
    wx, wz, ux, uz = px / csum, pz / csum, ux / csum, uz / csum  # damper-weighted means: predicted, current
    sx = -csum * phi * ux - (1.0 - phi) * (wx - ux) / dtm
    sz = -csum * phi * uz - (1.0 - phi) * (wz - uz) / dtm
    for i in range(sph_idx.shape[0]):
        if sph_idx[i, 1] != body:
            continue
        c = cout[s, i, _DAMPER]
        cout[s, i, 0] = -c * (cout[s, i, _PRED_X] - wx) + c / csum * sx
        cout[s, i, 2] = -c * (cout[s, i, _PRED_Z] - wz) + c / csum * sz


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

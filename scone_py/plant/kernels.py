"""The plant's compiled kernels: for one simulation of the batch, the muscle paths (MTU lengths from the via points),
the muscle forces and states, the Hunt-Crossley foot contact, the coordinate limit and device forces, and their
generalised forces; run by MuJoCo's control callback (``scone_py.plant.callback``) or from Python by
``scone_py.plant.plant.Plant``. Units: SI (m, s, N, N m, rad)."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from scone_py.devices import laws as dev
from scone_py.model import contact as hc
from scone_py.model import limits as lim
from scone_py.model import muscles as mus
from scone_py.model.mjcf import CONDITIONAL_POINT, FIXED_POINT, MOVING_POINT, PlantModel


@njit(cache=True)
def contact_forces(s, site_xpos, sensordata, sph_idx, sph_prm, cout, tmp, stepping):
    """Each sphere's contact force of simulation s into cout[s] (contact.N_OUT columns: force, point, depth, the
    contact point's tangential velocity, the implicit friction's step state). With the implicit friction
    (contact.FRICTION_SCHEME 2) the friction is solved per body (contact.implicit_friction); ``stepping`` (an
    integration step follows, not a sensor update) then keeps it as the step state."""
    n = sph_idx.shape[0]
    slope = sph_prm[0, hc.GROUND_SLOPE] if n and sph_prm.shape[1] > hc.GROUND_SLOPE else 0.0
    ca, sa = math.cos(slope), math.sin(slope)  # the plane's frame: x along the slope, y its normal
    for i in range(n):
        site, la, aa = sph_idx[i, 0], sph_idx[i, 2], sph_idx[i, 3]
        px, py, pz = site_xpos[s, site, 0], site_xpos[s, site, 1], site_xpos[s, site, 2]
        vx, vy, vz = sensordata[s, la], sensordata[s, la + 1], sensordata[s, la + 2]
        wx, wy, wz = sensordata[s, aa], sensordata[s, aa + 1], sensordata[s, aa + 2]
        if slope != 0.0:  # into the plane's frame (rotation by -slope about z); the force comes back below
            px, py = ca * px + sa * py, -sa * px + ca * py
            vx, vy = ca * vx + sa * vy, -sa * vx + ca * vy
            wx, wy = ca * wx + sa * wy, -sa * wx + ca * wy
        hc.sphere_force(px, py, pz, vx, vy, vz, wx, wy, wz, sph_prm[i, 7], sph_prm[i], tmp)
        for j in range(min(tmp.shape[0], cout.shape[2], hc.OUT_SLIP_Z + 1)):
            cout[s, i, j] = tmp[j]
    if n == 0 or sph_prm.shape[1] <= hc.FRICTION_SCHEME or sph_prm[0, hc.FRICTION_SCHEME] < 2.0:
        return
    for i in range(n):
        first = True  # solve each body once, at its first sphere
        for k in range(i):
            if sph_idx[k, 1] == sph_idx[i, 1]:
                first = False
        if first:
            hc.implicit_friction(s, sph_idx, sph_prm, cout, sph_idx[i, 1], sph_prm[0, hc.FRICTION_SCHEME] == 3.0)
    if stepping:  # the friction's step state, in the plane's frame
        for i in range(n):
            cout[s, i, hc.OUT_LAST_FX] = cout[s, i, 0]
            cout[s, i, hc.OUT_LAST_FZ] = cout[s, i, 2]
            cout[s, i, hc.OUT_LAST_UX] = cout[s, i, hc.OUT_SLIP_X]
            cout[s, i, hc.OUT_LAST_UZ] = cout[s, i, hc.OUT_SLIP_Z]
            cout[s, i, hc.OUT_VALID] = 1.0
    if slope != 0.0:  # force and point back into the world frame
        for i in range(n):
            fx, fy = cout[s, i, 0], cout[s, i, 1]
            cout[s, i, 0], cout[s, i, 1] = ca * fx - sa * fy, sa * fx + ca * fy
            qx, qy = cout[s, i, 3], cout[s, i, 4]
            cout[s, i, 3], cout[s, i, 4] = ca * qx - sa * qy, sa * qx + ca * qy


@njit(cache=True)
def external_forces(s, site_xpos, sensordata, xipos, sph_idx, sph_prm, qpos, qvel, lim_idx, lim_params, xfrc, qfrc,
                    cout, lout, tmp, stepping):
    """Contact forces (into xfrc_applied) and limit forces (into qfrc_applied, and each one into lout) of
    simulation s."""
    for b in range(xfrc.shape[1]):
        for i in range(6):
            xfrc[s, b, i] = 0.0
    contact_forces(s, site_xpos, sensordata, sph_idx, sph_prm, cout, tmp, stepping)
    for i in range(sph_idx.shape[0]):
        if cout[s, i, 6] > 0.0:
            hc.add_point_force(xfrc, s, sph_idx[i, 1], xipos, cout[s, i, 3], cout[s, i, 4], cout[s, i, 5],
                               cout[s, i, 0], cout[s, i, 1], cout[s, i, 2])
    for d in range(qfrc.shape[1]):
        qfrc[s, d] = 0.0
    for i in range(lim_idx.shape[0]):
        q, qd = qpos[s, lim_idx[i, 0]], qvel[s, lim_idx[i, 1]]
        if lim_idx[i, 3] == lim.HYFYDY:
            t = lim.hyfydy_limit_torque(q, qd, lim_params[i])
        else:
            t = lim.limit_torque(q, qd, lim_params[i], lim_idx[i, 2] != 0)
        lout[s, i] = t
        qfrc[s, lim_idx[i, 1]] += t


@njit(cache=True)
def _spline_at(fn, r, q):
    """Value and slope at q of the SIMM spline whose header is row r of fn: (n, ...) then n rows of knots
    (x, y, b, c, d), y + b dx + c dx^2 + d dx^3 from knot x; beyond the knots along the end slopes."""
    n = np.int64(fn[r, 0])
    first, last = r + 1, r + n
    if q < fn[first, 0]:
        return fn[first, 1] + fn[first, 2] * (q - fn[first, 0]), fn[first, 2]
    if q > fn[last, 0]:
        return fn[last, 1] + fn[last, 2] * (q - fn[last, 0]), fn[last, 2]
    i = first
    while i < last and q >= fn[i + 1, 0]:
        i += 1
    dx = q - fn[i, 0]
    b, c, d = fn[i, 2], fn[i, 3], fn[i, 4]
    return fn[i, 1] + dx * (b + dx * (c + dx * d)), b + dx * (2.0 * c + 3.0 * d * dx)


@njit(cache=True)
def _point_active(s, k, points, fn, qpos):
    """Whether path point k counts in simulation s: a conditional point while its coordinate lies in its range
    (row points[k, 5] of fn: low, high; bounds included, as OpenSim's)."""
    if points[k, 2] != CONDITIONAL_POINT:
        return True
    q, r = qpos[s, points[k, 3]], points[k, 5]
    return fn[r, 0] <= q <= fn[r, 1]


@njit(cache=True)
def _moving_location(s, k, points, fn, qpos):
    """A moving point's location in its body [m] and its rate per unit coordinate: three splines from row
    points[k, 5] of fn (x, y, z, one after the other) of the coordinate at qpos address points[k, 3]."""
    q, r = qpos[s, points[k, 3]], points[k, 5]
    lx, dx = _spline_at(fn, r, q)
    r += np.int64(fn[r, 0]) + 1
    ly, dy = _spline_at(fn, r, q)
    r += np.int64(fn[r, 0]) + 1
    lz, dz = _spline_at(fn, r, q)
    return lx, ly, lz, dx, dy, dz


@njit(cache=True)
def _point_at(s, k, points, fn, qpos, site_xpos, xpos, xmat):
    """World position of path point k of simulation s: its site's, or for a moving point its body frame's
    transform of its location (MuJoCo's site stays at the file's default location); and, for a moving point, the
    rate of that location per unit of its coordinate in world axes, R dl/dq (zero for the others)."""
    if points[k, 2] != MOVING_POINT:
        site = points[k, 0]
        return site_xpos[s, site, 0], site_xpos[s, site, 1], site_xpos[s, site, 2], 0.0, 0.0, 0.0
    lx, ly, lz, dx, dy, dz = _moving_location(s, k, points, fn, qpos)
    b = points[k, 1]
    R = xmat[s, b]
    return (xpos[s, b, 0] + R[0] * lx + R[1] * ly + R[2] * lz, xpos[s, b, 1] + R[3] * lx + R[4] * ly + R[5] * lz,
            xpos[s, b, 2] + R[6] * lx + R[7] * ly + R[8] * lz,
            R[0] * dx + R[1] * dy + R[2] * dz, R[3] * dx + R[4] * dy + R[5] * dz, R[6] * dx + R[7] * dy + R[8] * dz)


@njit(cache=True)
def path_lengths(s, site_xpos, points, start, fn, qpos, xpos, xmat, L):
    """MTU length [m] of each muscle of simulation s into L[s]: the sum of the distances between its path's
    consecutive active via points (MuJoCo's spatial-tendon length for paths of sites; conditional and moving
    points as OpenSim's, see _point_active and _point_at). A path of fixed points only takes the sites' loop
    (_site_length: the same numbers, without asking each point's kind; benchmarks/path_kernel.py)."""
    for m in range(start.shape[0] - 1):
        if fn.shape[0] == 0 or _sites_only(points, start[m], start[m + 1]):
            L[s, m] = _site_length(s, site_xpos, points, start[m], start[m + 1])
            continue
        length = 0.0
        first = True
        ax = ay = az = 0.0
        for k in range(start[m], start[m + 1]):
            kind = points[k, 2]
            if kind == CONDITIONAL_POINT and not _point_active(s, k, points, fn, qpos):
                continue
            if kind == MOVING_POINT:
                bx, by, bz, _, _, _ = _point_at(s, k, points, fn, qpos, site_xpos, xpos, xmat)
            else:  # a site (the helpers' calls cost more than the point: benchmarks/path_kernel.py)
                site = points[k, 0]
                bx, by, bz = site_xpos[s, site, 0], site_xpos[s, site, 1], site_xpos[s, site, 2]
            if not first:
                dx, dy, dz = bx - ax, by - ay, bz - az
                length += math.sqrt(dx * dx + dy * dy + dz * dz)
            ax, ay, az = bx, by, bz
            first = False
        L[s, m] = length


@njit(cache=True, inline="always")
def _sites_only(points, first, end):
    """Whether path points first..end-1 are all fixed points (sites)."""
    for k in range(first, end):
        if points[k, 2] != FIXED_POINT:
            return False
    return True


@njit(cache=True, inline="always")
def _site_length(s, site_xpos, points, first, end):
    """The length of a path of the sites of points first..end-1: the sum of its segments' lengths."""
    length = 0.0
    for k in range(first, end - 1):
        a, b = points[k, 0], points[k + 1, 0]
        dx = site_xpos[s, b, 0] - site_xpos[s, a, 0]
        dy = site_xpos[s, b, 1] - site_xpos[s, a, 1]
        dz = site_xpos[s, b, 2] - site_xpos[s, a, 2]
        length += math.sqrt(dx * dx + dy * dy + dz * dz)
    return length


@njit(cache=True)
def _rate_along(ux, uy, uz, wx, wy, wz, rx, ry, rz):
    """u . (w x r): how fast a point at r from a hinge's anchor moves along u per unit joint speed (axis w)."""
    return ux * (wy * rz - wz * ry) + uy * (wz * rx - wx * rz) + uz * (wx * ry - wy * rx)


@njit(cache=True)
def path_generalized_force(s, site_xpos, points, start, fn, qpos, xpos, xmat, joints, moves, xanchor, xaxis, force,
                           out):
    """Generalised force of the muscles of simulation s on each dof into out[s] [N m or N]: ``-sum_m F_m
    dL_m/dq``, F_m = force[m] the tendon force [N]. Each segment between consecutive active points pulls its two
    points towards each other; per joint moving a point's body, the point's Jacobian column is axis x (point -
    anchor) for a hinge and the axis for a slide (joints: (hinge, dof) rows; moves[body, joint]); a moving point
    adds its location's rate to its coordinate's dof (points[k, 4])."""
    for d in range(out.shape[1]):
        out[s, d] = 0.0
    for m in range(start.shape[0] - 1):
        f = force[m]
        if fn.shape[0] == 0 or _sites_only(points, start[m], start[m + 1]):  # the sites' loop (path_lengths)
            _site_force(s, site_xpos, points, start[m], start[m + 1], joints, moves, xanchor, xaxis, f, out)
            continue
        a = -1
        ax = ay = az = rax = ray = raz = 0.0
        for kb in range(start[m], start[m + 1]):
            kind = points[kb, 2]
            if kind == CONDITIONAL_POINT and not _point_active(s, kb, points, fn, qpos):
                continue
            if kind == MOVING_POINT:
                bx, by, bz, rbx, rby, rbz = _point_at(s, kb, points, fn, qpos, site_xpos, xpos, xmat)
            else:
                site = points[kb, 0]
                bx, by, bz = site_xpos[s, site, 0], site_xpos[s, site, 1], site_xpos[s, site, 2]
                rbx = rby = rbz = 0.0
            if a >= 0 and (kind == MOVING_POINT or points[a, 2] == MOVING_POINT):
                _segment_force(s, a, kb, ax, ay, az, bx, by, bz, rax, ray, raz, rbx, rby, rbz, points, joints,
                               moves, xanchor, xaxis, f, out)
            elif a >= 0:  # between two sites: their pull on the joints (the helper's call costs more)
                dx, dy, dz = bx - ax, by - ay, bz - az
                d = math.sqrt(dx * dx + dy * dy + dz * dz)
                if d > 0.0:
                    _joint_share(s, points[a, 1], points[kb, 1], ax, ay, az, bx, by, bz, dx / d, dy / d, dz / d,
                                 joints, moves, xanchor, xaxis, f, out)
            a = kb
            ax, ay, az, rax, ray, raz = bx, by, bz, rbx, rby, rbz


@njit(cache=True, inline="always")
def _joint_share(s, ba, bb, ax, ay, az, bx, by, bz, ux, uy, uz, joints, moves, xanchor, xaxis, f, out):
    """A segment's pull (force f along its unit vector u, from a on body ba to b on body bb) on each joint that moves
    one of its points (moves[body, joint]): the point's Jacobian column is axis x (point - anchor) for a hinge and
    the axis for a slide (joints: (hinge, dof) rows)."""
    for j in range(joints.shape[0]):
        ma, mb = moves[ba, j], moves[bb, j]
        if ma == 0 and mb == 0:
            continue
        wx, wy, wz = xaxis[s, j, 0], xaxis[s, j, 1], xaxis[s, j, 2]
        if joints[j, 0] == 1:  # hinge: the velocity of point p per unit joint speed is w x (p - anchor)
            cx, cy, cz = xanchor[s, j, 0], xanchor[s, j, 1], xanchor[s, j, 2]
            g = 0.0
            if mb:
                g += _rate_along(ux, uy, uz, wx, wy, wz, bx - cx, by - cy, bz - cz)
            if ma:
                g -= _rate_along(ux, uy, uz, wx, wy, wz, ax - cx, ay - cy, az - cz)
        else:
            g = (ux * wx + uy * wy + uz * wz) * (mb - ma)
        out[s, joints[j, 1]] -= f * g


@njit(cache=True, inline="always")
def _site_force(s, site_xpos, points, first, end, joints, moves, xanchor, xaxis, f, out):
    """path_generalized_force's share of one path of the sites of points first..end-1 (tendon force f)."""
    for k in range(first, end - 1):
        a, b = points[k, 0], points[k + 1, 0]
        ba, bb = points[k, 1], points[k + 1, 1]
        ax, ay, az = site_xpos[s, a, 0], site_xpos[s, a, 1], site_xpos[s, a, 2]
        bx, by, bz = site_xpos[s, b, 0], site_xpos[s, b, 1], site_xpos[s, b, 2]
        dx, dy, dz = bx - ax, by - ay, bz - az
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        if d <= 0.0:
            continue
        ux, uy, uz = dx / d, dy / d, dz / d
        _joint_share(s, ba, bb, ax, ay, az, bx, by, bz, ux, uy, uz, joints, moves, xanchor, xaxis, f, out)


@njit(cache=True)
def _segment_force(s, ka, kb, ax, ay, az, bx, by, bz, rax, ray, raz, rbx, rby, rbz, points, joints, moves, xanchor,
                   xaxis, f, out):
    """path_generalized_force's share of the segment from point ka (at a; a moving point's location rate ra) to
    point kb (at b, rate rb)."""
    ba, bb = points[ka, 1], points[kb, 1]
    dx, dy, dz = bx - ax, by - ay, bz - az
    d = math.sqrt(dx * dx + dy * dy + dz * dz)
    if d <= 0.0:
        return
    ux, uy, uz = dx / d, dy / d, dz / d
    _joint_share(s, ba, bb, ax, ay, az, bx, by, bz, ux, uy, uz, joints, moves, xanchor, xaxis, f, out)
    if points[kb, 2] == MOVING_POINT:
        out[s, points[kb, 4]] -= f * (ux * rbx + uy * rby + uz * rbz)
    if points[ka, 2] == MOVING_POINT:
        out[s, points[ka, 4]] += f * (ux * rax + uy * ray + uz * raz)


@njit(cache=True)
def body_external_forces(s, ext_body, ext_point, ext_force, xpos, xmat, xipos, xfrc):
    """External forces and moments (perturbations) of simulation s into xfrc_applied: row i acts on body
    ext_body[i] with force ext_force[s, i, 0:3] [N] (world frame) applied at the body-frame point ext_point[i] [m],
    and moment ext_force[s, i, 3:6] [N m] (world frame)."""
    for i in range(ext_body.shape[0]):
        f = ext_force[s, i]
        if f[0] == 0.0 and f[1] == 0.0 and f[2] == 0.0 and f[3] == 0.0 and f[4] == 0.0 and f[5] == 0.0:
            continue
        b = ext_body[i]
        lx, ly, lz = ext_point[i, 0], ext_point[i, 1], ext_point[i, 2]
        R = xmat[s, b]
        px = xpos[s, b, 0] + R[0] * lx + R[1] * ly + R[2] * lz
        py = xpos[s, b, 1] + R[3] * lx + R[4] * ly + R[5] * lz
        pz = xpos[s, b, 2] + R[6] * lx + R[7] * ly + R[8] * lz
        hc.add_point_force(xfrc, s, b, xipos, px, py, pz, f[0], f[1], f[2])
        xfrc[s, b, 3] += f[3]
        xfrc[s, b, 4] += f[4]
        xfrc[s, b, 5] += f[5]


@njit(cache=True)
def plant_forces(L, u, act, lm, mparams, dt, os_act, tau, mout, millard, tabs, hdrs, cidx, site_xpos, sensordata,
                 xipos, sph_idx, sph_prm, qpos, qvel, lim_idx, lim_params, ctrl, xfrc, qfrc, cout, lout, tmp, active,
                 dev_idx, dev_prm, xanchor, xaxis, dev_out, path_pts, path_start, path_jnt, path_moves, path_fn,
                 mqfrc,
                 ext_body, ext_point, ext_force, xpos, xmat):
    """Forces of all simulations for one step; advances act and lm in place. mparams holds one muscle table row per
    simulation and muscle (row s * n_muscles + m). Muscles use the m2012fast
    closed-form curves, or with ``millard`` the tabulated curves tabs / hdrs (set cidx[m] per muscle).

    Muscle paths: with a path table (path_start has n_muscles + 1 entries, see mjcf.MusclePaths) the kernel
    computes the MTU lengths into L and the muscles' generalised force into mqfrc, which it adds to qfrc; without
    one (path_start empty), L holds MuJoCo's actuator lengths and the tendon forces go to the actuators' ctrl.
    sph_idx rows: (site, body, linvel sensor, angvel sensor); sph_prm rows: contact parameters, radius, dt / mass.
    lim_idx rows: (qpos address, dof address, rotational, law). Devices (scone_py.devices.laws) act after the
    muscles, the external forces (``body_external_forces``; xpos and xmat are the bodies' frames) last.
    Simulations with active[s] == 0 are skipped.
    """
    nsim, nm = L.shape
    paths = path_start.shape[0] > 0
    for s in range(nsim):
        if not active[s]:
            continue
        if paths:
            path_lengths(s, site_xpos, path_pts, path_start, path_fn, qpos, xpos, xmat, L)
        for m in range(nm):
            k = s * nm + m
            if millard:
                act[s, m], lm[s, m] = mus.muscle_one_millard(L[s, m], u[s, m], act[s, m], lm[s, m], mparams[k], dt,
                                                              os_act, tau, mout, k, tabs, hdrs, cidx[m])
            else:
                act[s, m], lm[s, m] = mus.muscle_one(L[s, m], u[s, m], act[s, m], lm[s, m], mparams[k], dt, os_act,
                                                      tau, mout, k)
            if not paths:
                ctrl[s, m] = mout[k, mus.OUT_TENDON_FORCE]
        external_forces(s, site_xpos, sensordata, xipos, sph_idx, sph_prm, qpos, qvel, lim_idx, lim_params, xfrc,
                        qfrc, cout, lout, tmp, dt > 0.0)
        if paths:
            path_generalized_force(s, site_xpos, path_pts, path_start, path_fn, qpos, xpos, xmat, path_jnt,
                                   path_moves, xanchor, xaxis, mout[s * nm:(s + 1) * nm, mus.OUT_TENDON_FORCE], mqfrc)
            for d in range(qfrc.shape[1]):
                qfrc[s, d] += mqfrc[s, d]
        if dev_idx.shape[0]:
            dev.device_forces(s, dev_idx, dev_prm, qpos, qvel, site_xpos, xipos, xanchor, xaxis, lm, xfrc, qfrc,
                              dev_out)
        if ext_body.shape[0]:
            body_external_forces(s, ext_body, ext_point, ext_force, xpos, xmat, xipos, xfrc)


@njit(cache=True)
def add_by_column(values, columns, out):
    """out[s, columns[i]] += values[s, i], i in order."""
    for s in range(values.shape[0]):
        for i in range(columns.shape[0]):
            out[s, columns[i]] += values[s, i]


#: a generalised velocity beyond this [rad/s or m/s] is a numerical blow-up, not motion: human joints turn at tens
#: of rad/s at most; MuJoCo itself resets a simulation only at 1e10, and in between an explicit force law that the
#: step does not resolve can throw a body metres in a few steps, which a gait measure would score as a fall
MAX_SPEED = 1e3


@njit(cache=True)
def flag_diverged(diverged, stepped, time, expected, tolerance, activation, fiber_length, qvel):
    """Flag the stepped simulations whose clock MuJoCo reset (it found them unstable), whose muscle states are
    no longer finite, or with a generalised velocity beyond MAX_SPEED (or not finite)."""
    for s in range(diverged.shape[0]):
        if not stepped[s]:
            continue
        bad = abs(time[s] - expected[s]) > tolerance
        for m in range(activation.shape[1]):
            if not (math.isfinite(activation[s, m]) and math.isfinite(fiber_length[s, m])):
                bad = True
        for d in range(qvel.shape[1]):
            if not abs(qvel[s, d]) < MAX_SPEED:
                bad = True
        if bad:
            diverged[s] = True


@njit(cache=True)
def step_mask(active, diverged, mask):
    """mask = active and not diverged; returns how many are set."""
    n = 0
    for s in range(mask.shape[0]):
        mask[s] = active[s] and not diverged[s]
        n += mask[s]
    return n


@njit(cache=True)
def outputs_at_state(mask, active, copy_length, actuator_length, copy_ctrl, ctrl, ctrl_muscles, head, tail):
    """Plant.update_sensors: the muscle, contact and limit outputs of the simulations in ``mask`` at their current
    state, a zero-length step of plant_forces (``plant_forces(*head, 0.0, *tail)``, whose ``active`` is set to mask
    for it and to 1 after). Where MuJoCo's tendons carry the muscles, their actuator lengths are copied in first
    (``copy_length``) and, where the kernel writes the tendon forces into a separate array, they are copied into
    ctrl after (``copy_ctrl``), for every simulation."""
    for s in range(active.shape[0]):
        active[s] = mask[s]
    L = head[0]
    nm = L.shape[1]
    if copy_length:
        for s in range(L.shape[0]):
            for m in range(nm):
                L[s, m] = actuator_length[s, m]
    plant_forces(*head, 0.0, *tail)
    if copy_ctrl:
        for s in range(ctrl.shape[0]):
            for m in range(nm):
                ctrl[s, m] = ctrl_muscles[s, m]
    for s in range(active.shape[0]):
        active[s] = 1


@njit(cache=True)
def path_moments(site_xpos, points, start, fn, qpos, xpos, xmat, joints, moves, xanchor, xaxis, muscle_out, out):
    """Plant.muscle_moment with the kernel's paths: each simulation's muscles' generalised force into out (nsim, nv)
    (path_generalized_force from the tendon forces of muscle_out (nsim * n_muscles, N_OUT))."""
    nm = muscle_out.shape[0] // out.shape[0]
    for s in range(out.shape[0]):  # (the tendon forces as plant_forces passes them: one specialisation)
        path_generalized_force(s, site_xpos, points, start, fn, qpos, xpos, xmat, joints, moves, xanchor, xaxis,
                               muscle_out[s * nm:(s + 1) * nm, mus.OUT_TENDON_FORCE], out)


def sphere_index(model: PlantModel) -> np.ndarray:
    """The kernel's sphere rows (n_spheres, 4): site, body, linear and angular velocity sensor addresses."""
    return np.array([[s.site, s.body, s.linvel_sensor, s.angvel_sensor] for s in model.spheres],
                    dtype=np.int64).reshape(-1, 4)


def sphere_table(model: PlantModel, dt: float) -> np.ndarray:
    """The kernel's contact rows (n_spheres, 13): Hunt-Crossley parameters with the effective stiffness, radius,
    dt / m for the semi-implicit and implicit friction and, with ``contact_damping = semi_implicit``, for the
    semi-implicit normal damping (else 0: explicit), the friction integration (contact.FRICTION_SCHEMES index) and
    the ground's slope [rad]; m is the subtree mass of the sphere's body."""
    mj, sp = model.mj, model.spheres
    step_per_mass = [dt / max(float(mj.body_subtreemass[s.body]), 1e-6) for s in sp]
    damping_step = step_per_mass if model.contact_damping == "semi_implicit" else [0.0] * len(sp)
    scheme = [float(hc.FRICTION_SCHEMES.index(model.friction_integration))] * len(sp)
    clamped = [float(hc.FRICTION_NORMAL_FORCES.index(model.friction_normal_force))] * len(sp)
    return np.ascontiguousarray(np.column_stack(
        [hc.derived_table([s.params for s in sp]), [s.radius for s in sp], step_per_mass,
         damping_step, scheme, [float(model.ground_slope)] * len(sp), clamped])).reshape(-1, 13)

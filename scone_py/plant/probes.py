"""Quantities sampled at every integration step inside the plant's step: the probes.

Some measures integrate at the integration rate (SCONE's ``GrfRateMeasure`` and ``HeadAccelerationMeasure`` sum the
change of a quantity over every integration step). Sampling them from Python would split each control step into one
``Batch.step`` call per integration step; instead the plant's control callback writes them, as it computes the
forces, into a preallocated per-simulation table (``Plant.probe_out``: simulation, sample, column), and the measures
read the whole table once per control step.

A probe is one row of ``spec`` (kind, a, b, column), ``prm`` (four floats) and, for contact probes, a range of
``index``:

* ``GRF_XY``: the sum of the contact spheres ``index[a:b]``' forces x and y [N], each divided by ``prm[0]`` (the body
  weight [N]), into columns ``column`` and ``column + 1``. The callback samples it right after computing the
  contact, so sample j of a control step is the contact of the state at the start of integration step j.
* ``POINT_VELOCITY_XY``: the world velocity x and y [m/s] of the point ``prm[0:3]`` (body frame) of body ``a``
  whose tree root is body ``b``, from MuJoCo's velocity stage, into columns ``column`` and ``column + 1``. Sample j is
  the state at the start of integration step j; the state after the last step is sampled from Python
  (:meth:`Plant.sample_probes`).

Sums run in a fixed order, so each simulation's samples do not depend on the batch it is in.
"""
from __future__ import annotations

import numpy as np
from numba import njit

GRF_XY, POINT_VELOCITY_XY = 0, 1
#: columns of ``spec``
SPEC_COLUMNS = ("kind", "a", "b", "column")


@njit(cache=True)
def probe_values(spec, prm, index, contact_out, xpos, xmat, cvel, subtree_com, out):
    """Every probe of one simulation into ``out`` (n_columns,). contact_out (spheres, 7) [N, m]; xpos (nbody, 3),
    xmat (nbody, 9), cvel (nbody, 6: angular then linear), subtree_com (nbody, 3) of its MuJoCo data."""
    for r in range(spec.shape[0]):
        kind, a, b, col = spec[r, 0], spec[r, 1], spec[r, 2], spec[r, 3]
        if kind == GRF_XY:
            fx = 0.0
            fy = 0.0
            for j in range(a, b):
                k = index[j]
                fx += contact_out[k, 0]
                fy += contact_out[k, 1]
            out[col] = fx / prm[r, 0]
            out[col + 1] = fy / prm[r, 0]
        else:
            o0, o1, o2 = prm[r, 0], prm[r, 1], prm[r, 2]
            px = xpos[a, 0] + xmat[a, 0] * o0 + xmat[a, 1] * o1 + xmat[a, 2] * o2
            py = xpos[a, 1] + xmat[a, 3] * o0 + xmat[a, 4] * o1 + xmat[a, 5] * o2
            pz = xpos[a, 2] + xmat[a, 6] * o0 + xmat[a, 7] * o1 + xmat[a, 8] * o2
            rx, ry, rz = px - subtree_com[b, 0], py - subtree_com[b, 1], pz - subtree_com[b, 2]
            wx, wy, wz = cvel[a, 0], cvel[a, 1], cvel[a, 2]
            out[col] = cvel[a, 3] + (wy * rz - wz * ry)
            out[col + 1] = cvel[a, 4] + (wz * rx - wx * rz)


@njit(cache=True)
def sample_probes(spec, prm, index, contact_out, xpos, xmat, cvel, subtree_com, mask, count, out):
    """One sample of every probe for the simulations in ``mask`` (nsim,), at their present state, into
    out[s, count[s]] (then count[s] += 1); a simulation whose table is full is not sampled. Arrays as in
    probe_values with a leading simulation axis (xmat (nsim, nbody, 9))."""
    for s in range(mask.shape[0]):
        k = count[s]
        if mask[s] and k < out.shape[1]:
            probe_values(spec, prm, index, contact_out[s], xpos[s], xmat[s], cvel[s], subtree_com[s], out[s, k])
            count[s] = k + 1


@njit(cache=True)
def add_variation(samples, column, width, lag, nstep, t0, dt, start, stop, disabled, stepped, started, total,
                  prev):
    """A variation measure's integration steps 1 .. nstep of one control step that began at t0 [s]: the quantity of
    step k is samples[s, k - lag, column:column + width]; while the measure is active at t0 + k dt (inside [start,
    stop), stop 0 for none, not disabled) and after the first step of the simulation (``started``), total[s] grows by
    the sum of |quantity - previous quantity|, added term by term in column order; ``prev`` keeps the last quantity.
    Only simulations in ``stepped`` change. Returns ``started`` after these steps."""
    for s in range(samples.shape[0]):
        if not stepped[s]:
            continue
        have = started
        for k in range(1, nstep + 1):
            t = t0 + k * dt
            j = k - lag
            if have and not disabled and t >= start and (stop == 0.0 or t < stop):
                acc = 0.0
                for c in range(width):
                    acc += abs(samples[s, j, column + c] - prev[s, c])
                total[s] += acc
            for c in range(width):
                prev[s, c] = samples[s, j, column + c]
            have = True
    return started or (nstep > 0 and stepped.any())


def empty_tables(nsim: int) -> dict[str, np.ndarray]:
    """The probe arrays of a plant without probes."""
    return dict(probe_spec=np.zeros((0, len(SPEC_COLUMNS)), dtype=np.int64), probe_prm=np.zeros((0, 4)),
                probe_idx=np.zeros(0, dtype=np.int64), probe_out=np.zeros((nsim, 0, 0)),
                probe_count=np.zeros(nsim, dtype=np.int64))

"""The legs' ground contact from the plant's contact spheres (compiled; read by the simulation's sensors, measures
and the compiled control step)."""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def leg_contact(contact_out, spheres, first, bw, grf, cop, raw, load):
    """Per simulation and leg, from the contact spheres' outputs (nsim, spheres, 7: force xyz, point xyz, in
    contact): the ground reaction force raw [N] and grf [body weight], its centre of pressure cop [m] (x and z from
    the moments about the y axis; zero without vertical load) and the load |F| [body weight]. Leg i owns spheres
    spheres[first[i]:first[i + 1]], summed in that order, so each simulation's sums do not depend on the batch."""
    nsim, nlegs = raw.shape[0], raw.shape[1]
    for s in range(nsim):
        for i in range(nlegs):
            fx = fy = fz = mx = mz = 0.0
            for j in range(first[i], first[i + 1]):
                k = spheres[j]
                fx += contact_out[s, k, 0]
                fy += contact_out[s, k, 1]
                fz += contact_out[s, k, 2]
                mx += contact_out[s, k, 3] * contact_out[s, k, 1]
                mz += contact_out[s, k, 5] * contact_out[s, k, 1]
            raw[s, i, 0], raw[s, i, 1], raw[s, i, 2] = fx, fy, fz
            grf[s, i, 0], grf[s, i, 1], grf[s, i, 2] = fx / bw, fy / bw, fz / bw
            loaded = abs(fy) > 1e-9
            cop[s, i, 0] = mx / fy if loaded else 0.0
            cop[s, i, 1] = 0.0
            cop[s, i, 2] = mz / fy if loaded else 0.0
            load[s, i] = np.sqrt(fx * fx + fy * fy + fz * fz) / bw

"""Coefficient sets published by the seed studies (numbers from ../shared/seeds; see docs/devices.md).

* Seed 000, Table 1: viscoelastic AFO coefficients (a, b, c, d) per size, for negative and positive ankle velocity.
  Read with the ankle angle in degrees, its rate in degrees per second and the torque in N m (docs/devices.md).
* Seed 002, Appendix C Table 2: the first prototype's exponential moment (c1 [N m], c2 [1/deg], c3 [deg]) and the
  matching point-to-point force (a [N], b [1/m]); Table 3: the fits that compensate the passive stiffness after
  shortening the gastrocnemius optimal fibre length by 10, 30 and 50 %; and the force used in the thesis's results
  (section 3.3: a = 6.131e-5 N, b = 197.3 1/m).
"""
from __future__ import annotations

#: per size: (a, b, c, d) for velocity < -blend, then (a, b, c, d) for velocity > +blend
VISCOELASTIC = {
    "L": (-0.0313, -0.3672, -2.2084, 0.2719, -0.0024, -0.3071, 0.3599, 0.4143),
    "M": (0.0104, -0.2420, -2.0689, -0.1117, -0.0122, -0.1485, 0.2180, 0.6583),
    "S": (-0.0095, -0.2348, -2.4086, 0.0227, -0.0150, -0.1359, -1.193, -0.3672),
    # not in Table 1: an orthosis that applies no moment, the control condition of a study that re-optimises with
    # and without the AFO under one objective (viscoelastic_afo/afo_sizes.sweep)
    "none": (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
}
VISCOELASTIC_KEYS = (
    ("a_neg", "N m/deg", "dynamic stiffness correction, negative velocity"),
    ("b_neg", "N m/deg", "static stiffness, negative velocity"),
    ("c_neg", "N m", "damping coefficient, negative velocity"),
    ("d_neg", "", "damping exponent, negative velocity"),
    ("a_pos", "N m/deg", "dynamic stiffness correction, positive velocity"),
    ("b_pos", "N m/deg", "static stiffness, positive velocity"),
    ("c_pos", "N m", "damping coefficient, positive velocity"),
    ("d_pos", "", "damping exponent, positive velocity"),
)

#: Table 2 (first prototype)
_PROTOTYPE = {
    "AFO1": (2.465, 0.079, -14.045, 0.2703, 139.9),
    "AFO2": (3.429, 0.094, -5.626, 0.06054, 166.5),
    "AFO3": (7.351, 0.089, 6.617, 0.06443, 157.6),
    "AFO4": (0.267, 0.119, -18.183, 0.002948, 211.3),
    "AFO5": (5.566, 0.113, 11.237, 0.003291, 200.5),
    "AFO6": (3.953, 0.089, 10.910, 0.002365, 157.6),
}
#: Table 3 (a_T [N m], b_T [1/deg], a_F [N], b_F [1/m]); a_T is negative in the table: it was fitted to the
#: negated passive moment with plantarflexion counted positive, so the compensating (dorsiflexing) moment is -a_T
_COMPENSATION = {
    "GAS_L0_10": (-1.853, 0.1081, 0.007625, 187.2),
    "GAS_L0_30": (-17.13, 0.06018, 3.299, 104.4),
    "GAS_L0_50": (-79.79, 0.03721, 81.45, 67.6),
}

#: preset -> (c1, c2, c3), dorsiflexing moment positive
EXPONENTIAL = {k: v[:3] for k, v in _PROTOTYPE.items()}
EXPONENTIAL.update({k: (-v[0], v[1], 0.0) for k, v in _COMPENSATION.items()})

#: preset -> (a, b)
POINT_TO_POINT = {k: v[3:] for k, v in _PROTOTYPE.items()}
POINT_TO_POINT.update({k: v[2:] for k, v in _COMPENSATION.items()})
POINT_TO_POINT["thesis"] = (6.131e-5, 197.3)

"""The gait features the seed studies report, per side, from the mean cycle curves of that side's leg.

Sign conventions are those of OpenSim's gait models, which SCONE's H0918 / H0914 / gait10dof18musc follow: ankle
dorsiflexion positive, knee extension positive (``knee_angle`` is minus the flexion), hip flexion positive; joint
moments are internal moments in the same sense, so an internal plantarflexion moment is a negative ankle moment and
an internal knee flexion moment a negative knee moment.

========================================  =======  ============================================================
feature                                   unit     definition
========================================  =======  ============================================================
``peak_ankle_dorsiflexion``               deg      maximum ankle angle over the cycle (seed 004: max ankle angle)
``peak_ankle_moment``                     N m/kg   maximum internal plantarflexion moment, total (inverse dynamics)
``peak_biological_ankle_moment``          N m/kg   the same of the total minus the devices' moment
``peak_afo_ankle_moment``                 N m/kg   the same of the devices' moment alone
``peak_ankle_power``                      W/kg     maximum ankle power (total; biological; devices: ``peak_*``)
``peak_knee_extension_stance``            deg      minimum knee flexion in stance (seed 004: min knee angle)
``peak_knee_flexion_stance``              deg      maximum knee flexion in the first half of stance
``peak_knee_flexion_moment_35_50``        N m/kg   maximum internal knee flexion moment at 35-50 % of the cycle
                                                   (= the external knee extension moment of seed 004)
``peak_knee_flexion_moment_stance``       N m/kg   maximum internal knee flexion moment in stance (seed 001's
                                                   "peak internal knee flexion moment in stance")
``loading_rate``                          BW/s     median over strides of the peak rate of rise of the vertical
                                                   GRF in the loading response
``stance_percent``                        %        mean toe off
========================================  =======  ============================================================
"""
from __future__ import annotations

import numpy as np

from scone_py.analysis.gait import heel_strikes
from scone_py.analysis.kinetics import DEG, mean_curve
from scone_py.analysis.phases import stride_phases

#: the unit of each feature (for tables and plot labels)
UNITS = {"peak_ankle_dorsiflexion": "deg", "peak_ankle_moment": "N m/kg", "peak_biological_ankle_moment": "N m/kg",
         "peak_afo_ankle_moment": "N m/kg", "peak_ankle_power": "W/kg", "peak_biological_ankle_power": "W/kg",
         "peak_afo_ankle_power": "W/kg", "peak_knee_extension_stance": "deg", "peak_knee_flexion_stance": "deg",
         "peak_knee_flexion_moment_35_50": "N m/kg",
         "peak_knee_flexion_moment_stance": "N m/kg", "loading_rate": "BW/s", "stance_percent": "%"}


def _stance_percent(channels: dict, leg: str) -> float | None:
    t = np.asarray(channels["time"])
    _, stance = heel_strikes(t, channels[f"{leg}.grf_norm_y"])
    rows = []
    for (a, b), _ in stride_phases(channels, leg):
        off = np.flatnonzero(stance[a:b] & ~stance[a + 1:b + 1])
        if off.size:
            rows.append(100.0 * (t[a + off[0] + 1] - t[a]) / (t[b] - t[a]))
    return float(np.mean(rows)) if rows else None


def _loading_rate(channels: dict, leg: str) -> float | None:
    t = np.asarray(channels["time"])
    y = np.asarray(channels[f"{leg}.grf_norm_y"], dtype=float)
    if t.size < 2:  # a simulation that ended at its first sample: no rate, no stride
        return None
    rate = np.gradient(y, t)
    rows = [float(rate[b[0]:b[1] + 1].max()) for _, b in stride_phases(channels, leg) if b is not None]
    return float(np.median(rows)) if rows else None


def side_features(channels: dict, leg: str, mass: float) -> dict:
    """The features of one leg (``leg0_l``, ``leg1_r``): needs the inverse-dynamics channels
    (``kinetics.with_inverse_dynamics``)."""
    side = leg.rsplit("_", 1)[-1]
    legs = [leg]
    curve = lambda ch, f=1.0: mean_curve(channels, legs, ch, f) if ch in channels else None
    out: dict = {}
    stance = _stance_percent(channels, leg)
    out["stance_percent"] = stance
    ankle, knee = f"ankle_angle_{side}", f"knee_angle_{side}"
    a = curve(ankle, DEG)
    if a is not None:
        out["peak_ankle_dorsiflexion"] = float(a.max())
        m = curve(f"{ankle}.id_moment")
        w = np.asarray(channels[f"{ankle}_u"])
        dev = channels.get(f"{ankle}.device_moment")
        dev = np.zeros_like(w) if dev is None else np.asarray(dev, dtype=float)
        ch = dict(channels)
        ch[f"{ankle}.afo_moment"] = dev
        ch[f"{ankle}.bio_moment"] = np.asarray(channels[f"{ankle}.id_moment"]) - dev
        ch[f"{ankle}.afo_power"] = dev * w
        ch[f"{ankle}.bio_power"] = ch[f"{ankle}.bio_moment"] * w
        c = lambda k: mean_curve(ch, legs, k)
        out["peak_ankle_moment"] = float(-m.min()) / mass
        out["peak_biological_ankle_moment"] = float(-c(f"{ankle}.bio_moment").min()) / mass
        out["peak_afo_ankle_moment"] = float(-c(f"{ankle}.afo_moment").min()) / mass + 0.0  # no -0.0
        out["peak_ankle_power"] = float(c(f"{ankle}.id_power").max()) / mass
        out["peak_biological_ankle_power"] = float(c(f"{ankle}.bio_power").max()) / mass
        out["peak_afo_ankle_power"] = float(c(f"{ankle}.afo_power").max()) / mass
    k = curve(knee, -DEG)  # knee flexion [deg]
    if k is not None and stance:
        end = int(round(stance))
        out["peak_knee_extension_stance"] = float(k[:end + 1].min())
        out["peak_knee_flexion_stance"] = float(k[:end // 2 + 1].max())
        km = curve(f"{knee}.id_moment")
        out["peak_knee_flexion_moment_35_50"] = float(-km[35:51].min()) / mass
        out["peak_knee_flexion_moment_stance"] = float(-km[:end + 1].min()) / mass
    out["loading_rate"] = _loading_rate(channels, leg)
    return out

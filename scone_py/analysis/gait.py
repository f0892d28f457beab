"""Spatio-temporal gait parameters from recorded channels (``scone_py.simulation.recording`` names).

Foot contact: a leg is in stance while its vertical ground reaction force ``leg<i>_<side>.grf_norm_y`` is at or
above ``threshold`` body weights (default 0.05); unloaded gaps shorter than ``min_swing`` (0.1 s; contact chatter at
push-off) count as stance. A heel strike is the first sample of a stance phase. Per leg, a
stride runs from one heel strike to the next; over all strides that start at or after ``skip`` seconds:

* ``stride_time`` [s] and ``cadence`` [steps/min] = 2 * 60 / stride_time (two steps per stride);
* ``stride_length`` [m]: forward displacement of the centre of mass (``com_x``) over the stride;
* ``duty_factor``: the fraction of the stride the leg is in stance;
* ``speed`` [m/s]: stride_length / stride_time;
* ``step_width`` [m], for a 3D model's recording (``leg<i>_<side>.cop_z``): at each heel strike of a stride, the
  sideways (z) distance of the leg's centre of pressure from the other leg's at that leg's latest heel strike.

Values are medians over the strides of both legs, with the number of strides. As in gait labs (and scone-py's
``analyze``), the first ``drop`` strides of each leg (default 2) are left out: the gait is still settling from its
initial state.

``cycle_curves`` time-normalises a channel over each stride to 0-100 % (101 samples) and averages over strides.
"""
from __future__ import annotations

import numpy as np


def heel_strikes(t: np.ndarray, grf_norm_y: np.ndarray, threshold: float = 0.05,
                 min_swing: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """(heel-strike times, stance mask) of one leg."""
    t = np.asarray(t)
    stance = np.asarray(grf_norm_y) >= threshold
    # fill unloaded gaps shorter than min_swing that lie between two loaded samples
    k = 0
    n = stance.size
    while k < n:
        if stance[k]:
            k += 1
            continue
        j = k
        while j < n and not stance[j]:
            j += 1
        if 0 < k and j < n and t[j] - t[k - 1] < min_swing:
            stance[k:j] = True
        k = j
    starts = np.flatnonzero(stance[1:] & ~stance[:-1]) + 1
    return np.asarray(t)[starts], stance


def legs_of(channels: dict) -> list[str]:
    """The legs recorded in the channels (``leg0_l``, ``leg1_r``, ...)."""
    return sorted({k.split(".")[0] for k in channels if k.endswith(".grf_norm_y")})


def strides(channels: dict, leg: str, threshold: float = 0.05, min_swing: float = 0.1,
            drop: int = 2) -> list[tuple[int, int]]:
    """(start, end) sample indices of the leg's strides, heel strike to heel strike, the first ``drop`` left out."""
    t = np.asarray(channels["time"])
    strikes, _ = heel_strikes(t, channels[f"{leg}.grf_norm_y"], threshold, min_swing)
    idx = np.searchsorted(t, strikes)
    return list(zip(idx[:-1].tolist(), idx[1:].tolist()))[drop:]


def cycle_curves(channels: dict, leg: str, channel: str, factor: float = 1.0, **kw) -> np.ndarray:
    """(n_strides, 101) curves of ``channel`` times ``factor`` over the leg's strides, 0-100 % of the cycle."""
    t = np.asarray(channels["time"])
    y = np.asarray(channels[channel]) * factor
    out = [np.interp(np.linspace(t[a], t[b], 101), t[a:b + 1], y[a:b + 1]) for a, b in strides(channels, leg, **kw)]
    return np.array(out).reshape(-1, 101)


def gait_parameters(channels: dict[str, np.ndarray], threshold: float = 0.05, min_swing: float = 0.1,
                    drop: int = 2) -> dict:
    """Median stride time, cadence, stride length, duty factor and speed over the strides of both legs."""
    t = np.asarray(channels["time"])
    com_x = np.asarray(channels["com_x"])
    legs = legs_of(channels)
    three_d = all(f"{leg}.cop_z" in channels for leg in legs) and len(legs) == 2
    contacts = {leg: heel_strikes(t, channels[f"{leg}.grf_norm_y"], threshold, min_swing) for leg in legs}
    strikes = {leg: c[0] for leg, c in contacts.items()}
    rows, widths = [], []
    for k, leg in enumerate(legs):
        stance = contacts[leg][1]
        for ia, ib in strides(channels, leg, threshold, min_swing, drop):
            a, b = t[ia], t[ib]
            stride_time = b - a
            rows.append((stride_time, com_x[ib] - com_x[ia], stance[ia:ib].mean()))
            if three_d:  # the other leg's latest heel strike before this stride's start
                other = legs[1 - k]
                before = strikes[other][strikes[other] <= a]
                if before.size:
                    j = int(np.searchsorted(t, before[-1]))
                    widths.append(abs(channels[f"{leg}.cop_z"][ia] - channels[f"{other}.cop_z"][j]))
    if not rows:
        return {"strides": 0}
    st, sl, duty = (np.median([r[k] for r in rows]) for k in range(3))
    out = {"strides": len(rows), "stride_time": float(st), "cadence": float(120.0 / st),
           "stride_length": float(sl), "duty_factor": float(duty), "speed": float(sl / st)}
    if widths:
        out["step_width"] = float(np.median(widths))
    return out

"""Gait phases after Whittle (Gait Analysis, 4th ed., section 2.2), from the ground reaction forces of both legs.

In a stride of one leg (its initial contact IC to its next IC) the events are: opposite toe off (OTO, the other leg's
lift-off), opposite initial contact (OIC), and toe off (TO, this leg's lift-off). The phases are

======================  ======================  ========================
phase                   from                    to
======================  ======================  ========================
``loading_response``    IC                      OTO
``midstance``           OTO                     heel rise (HR)
``terminal_stance``     HR                      OIC
``pre_swing``           OIC                     TO
``swing``               TO                      next IC
======================  ======================  ========================

Heel rise is not visible in the ground reaction force; it is taken halfway through single support (Perry's 10-30 %
and 30-50 % of the cycle split single support in two equal halves). The boundaries are sample indices, so the phases
of a stride tile it: integrals over the phases add up to the integral over the stride. A stride whose events are
not in this order (a flight phase, a double float, a missing contralateral event) has no phases (``None``).
"""
from __future__ import annotations

import numpy as np

from scone_py.analysis.gait import heel_strikes, legs_of, strides

PHASES = ("loading_response", "midstance", "terminal_stance", "pre_swing", "swing")


def _first_after(events: np.ndarray, start: int, end: int) -> int | None:
    k = events[(events > start) & (events < end)]
    return int(k[0]) if k.size else None


def stride_phases(channels: dict, leg: str, threshold: float = 0.05, min_swing: float = 0.1,
                  drop: int = 2) -> list[tuple[tuple[int, int], list[int] | None]]:
    """Per stride of ``leg`` (first ``drop`` left out): ((start, end) sample indices, the six phase boundaries
    [IC, OTO, HR, OIC, TO, next IC] as sample indices, or None)."""
    t = np.asarray(channels["time"])
    others = [g for g in legs_of(channels) if g != leg]
    _, own = heel_strikes(t, channels[f"{leg}.grf_norm_y"], threshold, min_swing)
    own_off = np.flatnonzero(own[:-1] & ~own[1:]) + 1
    if others:
        _, opp = heel_strikes(t, channels[f"{others[0]}.grf_norm_y"], threshold, min_swing)
        opp_off = np.flatnonzero(opp[:-1] & ~opp[1:]) + 1
        opp_on = np.flatnonzero(opp[1:] & ~opp[:-1]) + 1
    out = []
    for a, b in strides(channels, leg, threshold, min_swing, drop):
        bounds = None
        to = _first_after(own_off, a, b)
        if others and to is not None:
            oto = _first_after(opp_off, a, to)
            oic = _first_after(opp_on, oto, to) if oto is not None else None
            if oto is not None and oic is not None and a < oto < oic < to < b:
                hr = (oto + oic) // 2
                bounds = [a, oto, hr, oic, to, b]
        out.append(((a, b), bounds))
    return out


def phase_integrals(t: np.ndarray, y: np.ndarray, bounds: list[int]) -> dict[str, tuple[float, float]]:
    """Per phase: (integral of the positive part, integral of the negative part) of ``y`` over time (trapezoid
    rule on the samples)."""
    out = {}
    pos, neg = np.maximum(y, 0.0), np.minimum(y, 0.0)
    for name, i, j in zip(PHASES, bounds[:-1], bounds[1:]):
        out[name] = (float(np.trapezoid(pos[i:j + 1], t[i:j + 1])), float(np.trapezoid(neg[i:j + 1], t[i:j + 1])))
    return out


def phase_percent(bounds: list[int], t: np.ndarray) -> list[float]:
    """The phase boundaries as percent of the stride."""
    t0, t1 = t[bounds[0]], t[bounds[-1]]
    return [float(100.0 * (t[k] - t0) / (t1 - t0)) for k in bounds]

"""``scone-py analyze``: gait parameters and joint-angle / GRF curves over the gait cycle, compared with norms.

Per normative curve (``scone_py.analysis.norms``): the model's curve is the mean over the strides of both legs
(each leg's own channel, times the curve's ``channel_multiply``), 101 samples over 0-100 % of the cycle. Against the
norm: ``rmse`` (same unit), ``rmse_sd`` = rmse / the mean half-width of the norm band (the band is mean +- 1 SD in
SCONE Studio's files), and ``correlation``, the normalised cross-correlation at zero lag (Pearson's r of the two
curves).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from scone_py.analysis.gait import cycle_curves, gait_parameters, legs_of


def model_curve(channels: dict, left: str, right: str, factor: float) -> np.ndarray | None:
    """Mean over the strides of both legs, (101,); None when a channel or the strides are missing."""
    from fnmatch import fnmatchcase

    curves = []
    for leg in legs_of(channels):
        ch = left if leg.endswith("_l") else right
        if "*" in ch:  # a leg index pattern (CSV norms): this leg's channel
            ch = next((k for k in channels if k.startswith(leg + ".") and fnmatchcase(k, ch)), ch)
        if ch not in channels:
            return None
        curves.append(cycle_curves(channels, leg, ch, factor))
    allc = np.concatenate(curves) if curves else np.zeros((0, 101))
    return allc.mean(axis=0) if len(allc) else None


def compare(model: np.ndarray, mean: np.ndarray, low: np.ndarray, high: np.ndarray) -> dict:
    rmse = float(np.sqrt(np.mean((model - mean) ** 2)))
    sd = float(np.mean((high - low) / 2))
    a, b = model - model.mean(), mean - mean.mean()
    denom = float(np.sqrt((a * a).sum() * (b * b).sum()))
    return {"rmse": rmse, "rmse_sd": rmse / sd if sd > 0 else float("inf"),
            "correlation": float((a * b).sum() / denom) if denom > 0 else 0.0}


def device_summary(channels: dict) -> dict:
    """Per device channel set ``<device>_<side>.moment/.power``: over the strides of the leg on that side (first two
    dropped), the mean moment [N m] and power [W] curves over the cycle (0-100 %), their peaks, and the median
    positive and negative work per stride [J] (trapezoidal integrals of the power's positive and negative parts)."""
    from scone_py.analysis.gait import strides

    legs = {leg.rsplit("_", 1)[-1]: leg for leg in legs_of(channels)}
    t = np.asarray(channels["time"])
    out = {}
    for key in channels:
        if not key.endswith(".moment") or f"{key[:-7]}.power" not in channels:
            continue
        name = key[:-7]
        leg = legs.get(name.rsplit("_", 1)[-1])
        cycles = strides(channels, leg) if leg else []
        if not cycles:
            out[name] = {"missing": "no complete strides of the leg on the device's side"}
            continue
        power = np.asarray(channels[f"{name}.power"], dtype=float)
        work = [(np.trapezoid(np.maximum(power[a:b + 1], 0), t[a:b + 1]),
                 np.trapezoid(np.minimum(power[a:b + 1], 0), t[a:b + 1])) for a, b in cycles]
        m = cycle_curves(channels, leg, key).mean(axis=0)
        p = cycle_curves(channels, leg, f"{name}.power").mean(axis=0)
        out[name] = {"strides": len(cycles), "moment": m.tolist(), "power": p.tolist(),
                     "peak_moment": float(m[np.argmax(np.abs(m))]), "peak_power": float(p[np.argmax(np.abs(p))]),
                     "positive_work": float(np.median([w[0] for w in work])),
                     "negative_work": float(np.median([w[1] for w in work]))}
    return out


def excitation_summary(channels: dict) -> dict:
    """Per muscle with ``.excitation`` and ``.activation`` channels, from the recording alone: the mean excitation
    and activation curves over the strides of its leg (101 points, 0-100 % of the cycle) and the net excitation
    (seed 000: the area under the excitation over a stride [s], the median of the strides)."""
    from scone_py.analysis.gait import cycle_curves, legs_of, strides

    t = np.asarray(channels["time"])
    legs = {leg.rsplit("_", 1)[-1]: leg for leg in legs_of(channels)}
    out = {}
    for key in channels:
        if not key.endswith(".excitation"):
            continue
        muscle = key[:-len(".excitation")]
        leg = legs.get(muscle.rsplit("_", 1)[-1])
        if leg is None or f"{muscle}.activation" not in channels:
            continue
        spans = strides(channels, leg)
        if not spans:
            continue
        u = np.asarray(channels[key], dtype=float)
        net = [float(np.trapezoid(u[a:b + 1], t[a:b + 1])) for a, b in spans]
        out[muscle] = {"excitation": cycle_curves(channels, leg, key).mean(axis=0).tolist(),
                       "activation": cycle_curves(channels, leg, f"{muscle}.activation").mean(axis=0).tolist(),
                       "net_excitation": float(np.median(net)), "strides": len(spans)}
    return out


def analyze(channels: dict, norms: list | None = None, info=None, induced: list[str] | tuple = ()) -> dict:
    """Gait parameters, the devices' moment, power and work per stride, and per norm curve the model curve and its
    comparison. With the model (``info``, ``inverse_dynamics.ModelInfo``) also: inverse-dynamics joint moments,
    powers and work per Whittle phase, phase timing, per-muscle metabolic energy and net excitation, the cost of
    transport, the seed features per side, and the induced accelerations of the ``induced`` muscles / devices."""
    out = {"gait": gait_parameters(channels), "curves": {}, "devices": device_summary(channels),
           "excitations": excitation_summary(channels)}
    if info is None:
        out["not_computed"] = {
            "cost_of_transport": "needs the body mass: pass the scenario (--scenario)",
            "joints": "joint moments and powers need the model (inverse dynamics): pass the scenario",
            "muscles": "muscle energy per phase needs the model's muscles: pass the scenario",
            "features": "the seed features need the joint moments and the body mass: pass the scenario"}
    if info is not None:
        from scone_py.analysis import features, kinetics

        channels = kinetics.with_inverse_dynamics(info, channels)
        out["gait"]["cost_of_transport"] = kinetics.cost_of_transport(info, channels)
        out["gait"]["net_cost_of_transport"] = kinetics.cost_of_transport(info, channels, net=True)
        out["phases"] = kinetics.phase_timing(channels)
        out["joints"] = kinetics.joint_summary(info, channels)
        out["muscles"] = kinetics.muscle_summary(info, channels)
        out["features"] = {leg.rsplit("_", 1)[-1]: features.side_features(channels, leg, info.mass)
                           for leg in legs_of(channels)}
        if induced:
            out["induced_accelerations"] = kinetics.induced_accelerations(info, channels, list(induced))
    for n in norms or []:
        m = model_curve(channels, n.left_channel, n.right_channel, n.multiply)
        if m is None:
            out["curves"][n.title] = {"missing": f"channels {n.left_channel} / {n.right_channel} or strides"}
            continue
        out["curves"][n.title] = dict(compare(m, n.mean, n.low, n.high), model=m.tolist())
    return out


def plot(result: dict, norms: list, path: str | Path, title: str = "") -> Path:
    """The norm-curve figure (``scone_py.analysis.plots.gait_curves``)."""
    from scone_py.analysis.plots import gait_curves

    return gait_curves(result, norms, path, title)

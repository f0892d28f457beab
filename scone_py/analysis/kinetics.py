"""Joint kinematics and kinetics, muscle energetics and induced accelerations over the gait cycle.

Conventions: a coordinate's curves use the leg on its side (``_r`` / ``_l`` suffix) and both legs for the others
(pelvis, lumbar). Joint moments are the internal moments of inverse dynamics (``scone_py.analysis.inverse_dynamics``)
in the coordinate's own sign, joint power P = M * omega [W]; rotations are reported in degrees. Per stride the work
of each Whittle phase (``scone_py.analysis.phases``) is the trapezoidal integral of the positive and of the negative
part of the power; values are medians over the strides, curves are means over the strides (0-100 %, 101 samples).
"""
from __future__ import annotations

import numpy as np

from scone_py.analysis.gait import cycle_curves, legs_of, strides
from scone_py.analysis.inverse_dynamics import ModelInfo, joint_moments
from scone_py.analysis.phases import PHASES, phase_integrals, phase_percent, stride_phases

DEG = 180.0 / np.pi


def legs_for(channels: dict, name: str) -> list[str]:
    """The legs whose strides a channel of ``name`` (a coordinate, muscle or device) is analysed over."""
    legs = legs_of(channels)
    side = name.rsplit("_", 1)[-1] if "_" in name else ""
    own = [g for g in legs if g.endswith("_" + side)]
    return own if side in ("r", "l") and own else legs


def with_inverse_dynamics(info: ModelInfo, channels: dict) -> dict:
    """The channels plus ``<dof>.id_moment`` (inverse dynamics) and ``<dof>.id_power`` (id_moment x velocity) of
    every coordinate."""
    out = dict(channels)
    for dof, m in joint_moments(info, channels).items():
        out[f"{dof}.id_moment"] = m
        out[f"{dof}.id_power"] = m * np.asarray(channels[f"{dof}_u"])
    return out


def _median(values):
    return float(np.median(values)) if len(values) else float("nan")


def _phase_work(channels: dict, legs: list[str], channel: str) -> tuple[dict, list[float]]:
    """Median over the strides of the legs: per phase {"positive", "negative"} integrals of the channel, and the
    per-stride integrals of the whole channel."""
    t = np.asarray(channels["time"])
    y = np.asarray(channels[channel], dtype=float)
    per_phase = {p: ([], []) for p in PHASES}
    totals = []
    for leg in legs:
        for (a, b), bounds in stride_phases(channels, leg):
            totals.append(float(np.trapezoid(y[a:b + 1], t[a:b + 1])))
            if bounds is None:
                continue
            for p, (pos, neg) in phase_integrals(t, y, bounds).items():
                per_phase[p][0].append(pos)
                per_phase[p][1].append(neg)
    return {p: {"positive": _median(v[0]), "negative": _median(v[1])} for p, v in per_phase.items()}, totals


def mean_curve(channels: dict, legs: list[str], channel: str, factor: float = 1.0) -> np.ndarray | None:
    c = [cycle_curves(channels, leg, channel, factor) for leg in legs]
    c = np.concatenate(c) if c else np.zeros((0, 101))
    return c.mean(axis=0) if len(c) else None


def joint_summary(info: ModelInfo, channels: dict) -> dict:
    """Per joint coordinate: angle [deg or m], internal moment [N m] and power [W] curves, peaks, and work per
    Whittle phase and per stride [J]. ``channels`` must hold the inverse-dynamics channels
    (:func:`with_inverse_dynamics`). Joints coupled to a coordinate (an OpenSim 3 knee's translations) are left
    out: inverse dynamics adds their share to the coordinate's moment (inverse_dynamics.joint_moments)."""
    import mujoco

    from scone_py.model.mjcf import joint_couplings

    mj = info.mj
    out = {}
    root = int(mj.jnt_bodyid[0]) if mj.njnt else 1
    coupled = {j1 for j1, _, _ in joint_couplings(mj)}  # no coordinates: their share is in their coordinate's
    for j in range(mj.njnt):
        if int(mj.jnt_bodyid[j]) == root or j in coupled:
            continue
        dof = mj.joint(j).name
        legs = legs_for(channels, dof)
        factor = DEG if mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE else 1.0
        angle = mean_curve(channels, legs, dof, factor)
        if angle is None:
            continue
        moment = mean_curve(channels, legs, f"{dof}.id_moment")
        power = mean_curve(channels, legs, f"{dof}.id_power")
        phases, totals = _phase_work(channels, legs, f"{dof}.id_power")
        out[dof] = {"unit": "deg" if factor != 1.0 else "m", "angle": angle.tolist(), "moment": moment.tolist(),
                    "power": power.tolist(), "peak_moment": float(moment[np.argmax(np.abs(moment))]),
                    "peak_power": float(power.max()), "min_power": float(power.min()),
                    "work_per_phase": phases, "net_work_per_stride": _median(totals)}
    return out


def phase_timing(channels: dict) -> dict:
    """Per leg: the median phase boundaries [% of the stride] and the number of strides with all phase events."""
    t = np.asarray(channels["time"])
    out = {}
    for leg in legs_of(channels):
        rows = [phase_percent(b, t) for _, b in stride_phases(channels, leg) if b is not None]
        if rows:
            med = np.median(np.array(rows), axis=0)
            out[leg] = {"strides": len(rows), **{f"{p}_start": float(v) for p, v in zip(PHASES, med[:-1])}}
    return out


def muscle_summary(info: ModelInfo, channels: dict) -> dict:
    """Per muscle with a ``.metabolic_power`` channel: the mean power curve [W], the energy [J] per Whittle phase and
    per stride, and the net excitation (seed 000: the area under the excitation curve over a stride [s])."""
    t = np.asarray(channels["time"])
    out = {}
    for m in info.muscles:
        key = f"{m}.metabolic_power"
        if key not in channels:
            continue
        legs = legs_for(channels, m)
        phases, totals = _phase_work(channels, legs, key)
        u = np.asarray(channels[f"{m}.excitation"], dtype=float)
        net = [float(np.trapezoid(u[a:b + 1], t[a:b + 1])) for leg in legs for a, b in strides(channels, leg)]
        curve = mean_curve(channels, legs, key)
        out[m] = {"power": None if curve is None else curve.tolist(),
                  "energy_per_phase": {p: v["positive"] + v["negative"] for p, v in phases.items()},
                  "energy_per_stride": _median(totals), "net_excitation": _median(net),
                  "cost_of_transport": _energy_per_distance(info, channels, channels[key])}
    return out


def _strides_window(channels: dict) -> tuple[int, int] | None:
    """The samples from the first analysed stride's start to the last one's end (both legs), or None."""
    spans = [s for leg in legs_of(channels) for s in strides(channels, leg)]
    if not spans:
        return None
    return min(s[0] for s in spans), max(s[1] for s in spans)


def _energy_per_distance(info: ModelInfo, channels: dict, power) -> float | None:
    """The energy of a power channel [W] over the analysed strides per body mass and forward displacement of the
    centre of mass in that time [J/(kg m)]."""
    window = _strides_window(channels)
    if window is None:
        return None
    a, b = window
    t = np.asarray(channels["time"])
    energy = float(np.trapezoid(np.asarray(power)[a:b + 1], t[a:b + 1]))
    distance = float(channels["com_x"][b] - channels["com_x"][a])
    return energy / (info.mass * distance) if distance > 0 else None


def cost_of_transport(info: ModelInfo, channels: dict, net: bool = False) -> float | None:
    """Metabolic energy (``metabolic_power``, muscles and basal rate) over the analysed strides divided by body
    mass and the forward displacement of the centre of mass in that time [J/(kg m)]: the gross cost of transport.
    ``net``: the muscles' energy only (the ``<muscle>.metabolic_power`` channels, no basal rate), the model's
    counterpart of a measured net cost (gross minus standing); each muscle's share is ``muscle_summary``'s
    ``cost_of_transport`` (seed 001's Figure 3.6)."""
    if "metabolic_power" not in channels:
        return None
    if net:
        power = sum(np.asarray(channels[f"{m}.metabolic_power"]) for m in info.muscles
                    if f"{m}.metabolic_power" in channels)
    else:
        power = np.asarray(channels["metabolic_power"])
    return _energy_per_distance(info, channels, power)


def induced_accelerations(info: ModelInfo, channels: dict, names: list[str]) -> dict:
    """Seed 000's induced accelerations q_ddot = M(q)^-1 T of single actuators, without the ground contact: per
    muscle (T = its tendon force times its moment arms) or device channel set ``<device>_<side>`` (T = its moment on
    its coordinate), the mean cycle curve of each joint coordinate's induced acceleration [deg/s^2 or m/s^2]."""
    import mujoco

    from scone_py.core.errors import SconeError

    mj = info.mj
    texts = [mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_TEXT, i) or "" for i in range(mj.ntext)]
    if mj.neq > 0 or any(name.startswith("path_point:") for name in texts):
        raise SconeError("induced accelerations: this model couples joints by constraints or has conditional or "
                         "moving path points (an imported OpenSim 3 knee), which M(q)^-1 T with MuJoCo's tendons does "
                         "not account for", None, "use a model with hinge knees and fixed path points")
    d = mujoco.MjData(mj)
    t = np.asarray(channels["time"])
    joints = [mj.joint(j).name for j in range(mj.njnt)]
    qa = np.array([mj.jnt_qposadr[j] for j in range(mj.njnt)])
    Q = np.stack([np.asarray(channels[k], dtype=float) for k in joints], axis=1)
    out = {}
    for name in names:
        if name in info.muscles:
            act = info.muscles.index(name)
            force = np.asarray(channels[f"{name}.force"], dtype=float)
        elif f"{name}.moment" in channels:
            act = None
            force = np.asarray(channels[f"{name}.moment"], dtype=float)
        else:
            raise SconeError(f"induced accelerations: no muscle or device channels named {name}", None,
                             "name a muscle of the model or a device channel set such as afo_r")
        dof_of_device = None
        if act is None:
            suffix = ".device_moment"  # the coordinate on the device's side that a device moment acts on
            dev_dof = next((k[:-len(suffix)] for k in channels if k.endswith(suffix)
                            and k[:-len(suffix)].rsplit("_", 1)[-1] == name.rsplit("_", 1)[-1]), None)
            if dev_dof is None:
                raise SconeError(f"induced accelerations: the coordinate of device {name} is not recorded")
            dof_of_device = int(mj.jnt_dofadr[joints.index(dev_dof)])
        acc = np.zeros((t.size, mj.nv))
        for i in range(t.size):
            d.qpos[qa] = Q[i]
            mujoco.mj_fwdPosition(mj, d)
            tau = np.zeros(mj.nv)
            if act is None:
                tau[dof_of_device] = force[i]
            else:
                ten = int(mj.actuator_trnid[act, 0])
                adr, nnz = int(mj.ten_J_rowadr[ten]), int(mj.ten_J_rownnz[ten])
                cols = mj.ten_J_colind[adr:adr + nnz]
                tau[cols] = -force[i] * d.ten_J[adr:adr + nnz]
            res = np.zeros(mj.nv)
            mujoco.mj_solveM(mj, d, res.reshape(1, -1), tau.reshape(1, -1))
            acc[i] = res
        curves = {}
        ch = {"time": t, **{k: channels[k] for k in channels if k.endswith(".grf_norm_y")}}
        for j, dof in enumerate(joints):
            factor = DEG if mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE else 1.0
            ch[f"{dof}.induced"] = acc[:, mj.jnt_dofadr[j]]
            c = mean_curve(ch, legs_for(channels, name), f"{dof}.induced", factor)
            if c is not None:
                curves[dof] = c.tolist()
        out[name] = curves
    return out

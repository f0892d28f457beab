"""A device's moment over a grid of angles and velocities (``scone-py device-curve``).

The moment is computed by the plant's own force kernel: a one-simulation plant of the scenario's model, every
coordinate at the model's default except the device's, set to each grid angle and velocity, muscles in static
equilibrium at their minimum activation (what a point-to-point device reading a fibre length sees).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scone_py.core.errors import SconeError
from scone_py.devices import laws
from scone_py.model import muscles as mus


@dataclass
class CurvePoint:
    device: str  # "<name>_<side>"
    angle: float  # deg
    velocity: float  # deg/s
    moment: float  # N m
    force: float  # N (point-to-point devices; 0 otherwise)


def parse_grid(text: str, what: str) -> np.ndarray:
    """``start:stop:step`` (inclusive) or a comma-separated list of numbers."""
    try:
        if ":" in text:
            a, b, c = (float(x) for x in text.split(":"))
            if c <= 0 or b < a:
                raise ValueError
            return np.round(np.arange(a, b + 0.5 * c, c), 10)
        return np.array([float(x) for x in text.split(",")])
    except ValueError:
        raise SconeError(f"cannot read the {what} grid '{text}'",
                         hint="write start:stop:step (for example -30:30:5) or a list (-10,0,10)") from None


def device_curve(scenario_file, angles, velocities, device: str | None = None,
                 overrides: list[str] | None = None) -> list[CurvePoint]:
    from scone_py.devices.compile import compile_devices
    from scone_py.plant.compile import compile_model
    from scone_py.plant.plant import Plant
    from scone_py.scenario.load import load_scenario

    sc = load_scenario(scenario_file, overrides=overrides)
    block = sc.model
    pm, init = compile_model(block)
    table = compile_devices([block], pm)
    if not len(table):
        raise SconeError(f"{sc.file.name} has no torque device", hint="add a LinearAfo, ViscoelasticAfo, "
                         "ExponentialAfo, PointToPointAfo or RangeOfMotionLimit block to the model")
    chosen = [i for i, n in enumerate(table.names) if device is None or n == device or n.rsplit("_", 1)[0] == device]
    if not chosen:
        raise SconeError(f"no device named '{device}'", hint="devices: " + ", ".join(table.names))
    plant = Plant(pm, nsim=1, devices=table)
    out = []
    for i in chosen:
        q_adr, v_adr = table.index[i, laws.QPOS], table.index[i, laws.DOF]
        for a in angles:
            for w in velocities:
                qpos, qvel = init.qpos.copy(), np.zeros_like(init.qvel)
                qpos[q_adr], qvel[v_adr] = np.deg2rad(a), np.deg2rad(w)
                act = pm.muscle_params[:, mus.AMIN].copy()
                plant.set_state(qpos=qpos[None], qvel=qvel[None], activation=act[None])
                plant.update_sensors()
                o = plant.device_out[0, i]
                out.append(CurvePoint(table.names[i], float(a), float(w), float(o[laws.OUT_MOMENT]),
                                      float(o[laws.OUT_FORCE])))
    return out


def format_csv(points: list[CurvePoint]) -> str:
    lines = ["device,angle_deg,velocity_deg_s,moment_Nm,force_N"]
    lines += [f"{p.device},{p.angle:.10g},{p.velocity:.10g},{p.moment:.10g},{p.force:.10g}" for p in points]
    return "\n".join(lines) + "\n"

"""Inverse dynamics of a recording: the internal joint moments that explain the recorded motion and ground reaction
forces, as a gait lab computes them from marker trajectories and force plates.

Per sample, MuJoCo's ``mj_inverse`` gives the generalised forces ``M(q) qdd + c(q, qd) - passive`` from the recorded
positions, velocities and accelerations (``<dof>``, ``<dof>_u``, ``<dof>_acc``); the generalised forces of the
recorded ground reaction forces are taken off. Each leg's force (``leg<i>_<side>.grf_x`` / ``.grf_y`` [N]) acts at
the floor point below its centre of pressure (``.cop_x``), with the couple ``.moment_z`` (sagittal) and
``.free_moment`` (vertical), on the leg's foot body. What remains is, per joint coordinate, the internal moment [N m]
(or force [N] for a slide joint) in the coordinate's own sign convention, and per root coordinate the residual, which
is zero when the recording is consistent.

In a scone-py simulation the internal moments are the sum of what muscles (``<dof>.muscle_moment``), devices
(``<dof>.device_moment``) and limit forces (``<dof>.limit_torque``) applied: :func:`applied_moments` gives that sum
for comparison.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class ModelInfo:
    """What the analysis needs of a scenario's model: the MuJoCo model, each recorded leg's foot body, and the body
    mass [kg]."""

    mj: object
    foot_bodies: dict  # "leg0_l" -> body id
    mass: float
    muscle_table: np.ndarray | None = None  # (n_muscles, 8) as scone_py.model.muscles.derived_table
    muscles: tuple = ()


def model_info(scenario_file, overrides=None) -> ModelInfo:
    """The :class:`ModelInfo` of a scenario file."""
    import mujoco

    from scone_py.model import muscles as mus
    from scone_py.plant.compile import compile_model
    from scone_py.scenario.load import load_scenario

    model = load_scenario(scenario_file, overrides=overrides).model
    pm = compile_model(model)[0]
    mj = pm.mj
    legs = model.names.legs(model.settings.leg_upper_body)
    feet = {f"leg{leg.index}_{leg.side}": mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, leg.foot_body)
            for leg in legs}
    return ModelInfo(mj, feet, float(pm.mass), mus.derived_table(pm.muscle_params), tuple(pm.muscles))


def joint_moments(info: ModelInfo, channels: dict) -> dict[str, np.ndarray]:
    """``<dof>`` -> internal generalised force per sample [N m or N] of every coordinate (root coordinates give the
    residual). In a model whose joints are coupled to a coordinate (an OpenSim 3 knee's translations), the
    dynamics are inverted without the coupling constraints and each coupled joint's force is added to its
    coordinate's through the coupling (mjcf.onto_coordinates): the coordinate's moment as OpenSim's inverse
    dynamics gives it."""
    import copy

    import mujoco

    from scone_py.model.mjcf import joint_couplings, onto_coordinates

    mj = info.mj
    coupled = bool(joint_couplings(mj))
    if coupled:
        mj = copy.copy(mj)
        mj.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    d = mujoco.MjData(mj)
    t = np.asarray(channels["time"])
    n = t.size
    names = [mj.joint(j).name for j in range(mj.njnt)]
    for _j, name in enumerate(names):
        if name not in channels or f"{name}_acc" not in channels:
            raise KeyError(f"the recording has no position / acceleration channels of coordinate {name}")
    qa = np.array([mj.jnt_qposadr[j] for j in range(mj.njnt)])
    va = np.array([mj.jnt_dofadr[j] for j in range(mj.njnt)])
    Q = np.stack([np.asarray(channels[k], dtype=float) for k in names], axis=1)
    U = np.stack([np.asarray(channels[f"{k}_u"], dtype=float) for k in names], axis=1)
    A = np.stack([np.asarray(channels[f"{k}_acc"], dtype=float) for k in names], axis=1)
    legs = [(leg, body) for leg, body in info.foot_bodies.items() if f"{leg}.grf_x" in channels]
    out = np.zeros((n, mj.nv))
    grf = np.zeros((mj.nv,))
    for i in range(n):
        d.qpos[qa], d.qvel[va], d.qacc[va] = Q[i], U[i], A[i]
        mujoco.mj_inverse(mj, d)
        tau = d.qfrc_inverse.copy()
        grf[:] = 0.0
        for leg, body in legs:
            fx, fy = float(channels[f"{leg}.grf_x"][i]), float(channels[f"{leg}.grf_y"][i])
            if fx == 0.0 and fy == 0.0:
                continue
            point = np.array([float(channels[f"{leg}.cop_x"][i]), 0.0, 0.0])
            torque = np.array([0.0, float(channels.get(f"{leg}.free_moment", np.zeros(n))[i]),
                               float(channels.get(f"{leg}.moment_z", np.zeros(n))[i])])
            mujoco.mj_applyFT(mj, d, np.array([fx, fy, 0.0]), torque, point, body, grf)
        out[i] = tau - grf
    if coupled:
        qpos = np.zeros((n, mj.nq))
        qpos[:, qa] = Q
        out = onto_coordinates(mj, qpos, out)
    return {name: out[:, va[j]] for j, name in enumerate(names)}


def applied_moments(channels: dict) -> dict[str, np.ndarray]:
    """``<dof>`` -> the generalised force that muscles, devices and limit forces applied (from the recorded
    ``.muscle_moment``, ``.device_moment`` and ``.limit_torque`` channels), for the joint coordinates that have a
    muscle moment channel."""
    out = {}
    for key in channels:
        if key.endswith(".muscle_moment"):
            dof = key[:-len(".muscle_moment")]
            total = np.asarray(channels[key], dtype=float).copy()
            for extra in (".device_moment", ".limit_torque"):
                if dof + extra in channels:
                    total += np.asarray(channels[dof + extra], dtype=float)
            out[dof] = total
    return out


def contact_events(channels: dict, threshold: float = 0.05) -> np.ndarray:
    """Times [s] at which a leg's vertical load crosses ``threshold`` body weights (touch-down and lift-off)."""
    t = np.asarray(channels["time"])
    times = []
    for key in channels:
        if key.endswith(".grf_norm_y"):
            on = np.asarray(channels[key]) >= threshold
            times += t[1:][on[1:] != on[:-1]].tolist()
    return np.array(sorted(times))

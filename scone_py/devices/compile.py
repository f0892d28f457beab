"""From built device blocks to the plant: model edits (added masses) and the device table of the force kernel.

``add_masses(pm, block)`` merges each :class:`~scone_py.scenario.blocks.devices.AddedMass` into its segment;
``compile_devices(blocks, pm)`` returns the :class:`DeviceTable` for a batch (one model block per simulation, whose
device values may differ where they are optimisation parameters).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from scone_py.core.errors import SconeError
from scone_py.devices import laws


def device_blocks(model_block) -> list:
    return [c for c in model_block.children if c.category == "Device"]


def merged_inertia(mass, com, inertia, quat, part_mass, part_com, part_inertia):
    """Mass [kg], centre of mass [m] (body frame), principal inertia [kg m^2] and its orientation (quaternion) of
    a segment with a rigid part added: parallel-axis theorem about the new centre of mass."""
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat, dtype=float))
    R = R.reshape(3, 3)
    total = mass + part_mass
    c = (mass * np.asarray(com) + part_mass * np.asarray(part_com)) / total

    def shifted(m, I_body, r):
        d = np.asarray(r, dtype=float) - c
        return I_body + m * (d @ d * np.eye(3) - np.outer(d, d))

    I = shifted(mass, R @ np.diag(inertia) @ R.T, com) + shifted(part_mass, np.diag(part_inertia), part_com)
    off = I - np.diag(np.diag(I))
    if np.abs(off).max() <= 1e-12 * max(np.abs(I).max(), 1e-12):
        return total, c, np.diag(I).copy(), np.array([1.0, 0.0, 0.0, 0.0])
    w, V = np.linalg.eigh(I)
    if np.linalg.det(V) < 0:
        V[:, 0] = -V[:, 0]
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, V.reshape(-1))
    return total, c, w, q


def add_masses(pm, model_block) -> list[dict]:
    """Merge the model block's AddedMass parts into pm's segments (in place); returns what changed, per part."""
    m = pm.mj
    report = []
    for dev in device_blocks(model_block):
        if dev.type_name != "AddedMass":
            continue
        v = dev.settings
        for side in dev.sides:
            name = f"{v.body}_{side}"
            b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
            if b < 0:
                raise SconeError(f"AddedMass: the plant has no body '{name}'", dev.node.key_loc)
            pos = m.body_ipos[b].copy() if v.position is None else np.array(v.position, dtype=float)
            before = float(m.body_mass[b])
            mass, com, inertia, quat = merged_inertia(m.body_mass[b], m.body_ipos[b], m.body_inertia[b],
                                                      m.body_iquat[b], v.mass, pos, v.inertia)
            m.body_mass[b], m.body_ipos[b], m.body_inertia[b], m.body_iquat[b] = mass, com, inertia, quat
            report.append({"body": name, "mass_before": before, "mass": float(mass)})
    if report:
        mujoco.mj_setConst(m, mujoco.MjData(m))
    return report


@dataclass
class DeviceTable:
    """The torque devices of a batch: channel names, integer rows (``laws.N_INDEX`` columns) and per-simulation
    parameters (nsim, n_devices, ``laws.N_PARAMS``)."""

    names: list[str] = field(default_factory=list)  # "<name>_<side>"
    dofs: list[str] = field(default_factory=list)
    types: list[str] = field(default_factory=list)
    index: np.ndarray = field(default_factory=lambda: np.zeros((0, laws.N_INDEX), dtype=np.int64))
    params: np.ndarray = field(default_factory=lambda: np.zeros((1, 0, laws.N_PARAMS)))

    def __len__(self) -> int:
        return len(self.names)

    def motor_rows(self) -> np.ndarray:
        """Rows of the joint motors (laws.MOTOR), in the order of the model's motors."""
        return np.array([i for i, t in enumerate(self.types) if t == "JointMotor"], dtype=np.int64)


LAWS = {"LinearAfo": laws.LINEAR, "RangeOfMotionLimit": laws.LINEAR, "ViscoelasticAfo": laws.VISCOELASTIC,
        "ExponentialAfo": laws.EXPONENTIAL, "PointToPointAfo": laws.POINT_TO_POINT}


def _is_below(m, body: int, joint: int) -> bool:
    """Whether ``body`` moves with ``joint`` (is the joint's body or one of its descendants)."""
    jb = int(m.jnt_bodyid[joint])
    while body > 0:
        if body == jb:
            return True
        body = int(m.body_parentid[body])
    return False


def _muscle_points(pm, muscle: str) -> tuple[int, int]:
    """Site ids of the first and last path point of a muscle's tendon."""
    m = pm.mj
    t = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, muscle)
    if t < 0:
        raise SconeError(f"the plant has no muscle path '{muscle}'")
    adr, num = int(m.tendon_adr[t]), int(m.tendon_num[t])
    sites = [int(m.wrap_objid[k]) for k in range(adr, adr + num) if m.wrap_type[k] == mujoco.mjtWrap.mjWRAP_SITE]
    return sites[0], sites[-1]


def _site(pm, body: str, point) -> int:
    """The site that load_mjcf added for an explicit device point (see device_site_requests)."""
    s = mujoco.mj_name2id(pm.mj, mujoco.mjtObj.mjOBJ_SITE, site_name(body, point))
    if s < 0:
        raise SconeError(f"internal: no device site on {body} at {tuple(point)}")
    return s


def device_site_requests(model_block) -> list[tuple[str, tuple[float, float, float]]]:
    """(body, point) pairs that explicit point-to-point devices need as sites."""
    out = []
    for dev in device_blocks(model_block):
        if dev.type_name == "PointToPointAfo":
            v = dev.settings
            for side in dev.sides:
                for b, p in (("body1", "point1"), ("body2", "point2")):
                    if getattr(v, b):
                        out.append((f"{getattr(v, b)}_{side}", tuple(float(x) for x in getattr(v, p))))
    return out


def site_name(body: str, point) -> str:
    return f"__device:{body}:{point[0]:.6g},{point[1]:.6g},{point[2]:.6g}"


def compile_devices(blocks: list, pm) -> DeviceTable:
    """The device table of a batch: ``blocks`` holds each simulation's built model block."""
    m = pm.mj
    per_sim = [[d for d in device_blocks(b) if d.type_name in LAWS] for b in blocks]
    first = per_sim[0]
    table = DeviceTable()
    rows, prm = [], []
    for k, dev in enumerate(first):
        v = dev.settings
        for side in dev.sides:
            name = f"{v.name}_{side}"
            if name in table.names:
                raise SconeError(f"two devices are named '{v.name}' on side {side}", dev.node.key_loc,
                                 "give each device its own name = ...")
            dof = f"{v.dof}_{side}"
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, dof)
            if j < 0:
                raise SconeError(f"{dev.type_name}: the plant has no coordinate '{dof}'", dev.node.key_loc)
            if m.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
                raise SconeError(f"{dev.type_name}: '{dof}' is not a rotational coordinate", dev.node.key_loc)
            row = np.zeros(laws.N_INDEX, dtype=np.int64)
            row[laws.LAW] = LAWS[dev.type_name]
            row[laws.QPOS], row[laws.DOF], row[laws.JOINT] = m.jnt_qposadr[j], m.jnt_dofadr[j], j
            if dev.type_name == "PointToPointAfo":
                muscle = f"{v.muscle}_{side}"
                s1, s2 = _muscle_points(pm, muscle) if not (v.body1 and v.body2) else (-1, -1)
                if v.body1:
                    s1 = _site(pm, f"{v.body1}_{side}", v.point1)
                if v.body2:
                    s2 = _site(pm, f"{v.body2}_{side}", v.point2)
                row[laws.SITE1], row[laws.SITE2] = s1, s2
                b1, b2 = int(m.site_bodyid[s1]), int(m.site_bodyid[s2])
                row[laws.BODY1], row[laws.BODY2] = b1, b2
                row[laws.BELOW1], row[laws.BELOW2] = _is_below(m, b1, j), _is_below(m, b2, j)
                if v.length == "fiber_length":
                    if muscle not in pm.muscles:
                        raise SconeError(f"PointToPointAfo: the plant has no muscle '{muscle}'", dev.node.key_loc)
                    row[laws.MUSCLE], row[laws.LENGTH_MODE] = pm.muscles.index(muscle), laws.FIBER_LENGTH
                else:
                    row[laws.LENGTH_MODE] = laws.DISTANCE
            rows.append(row)
            table.names.append(name)
            table.dofs.append(dof)
            table.types.append(dev.type_name)
            sim_values = []
            for devs in per_sim:
                if len(devs) != len(first) or devs[k].type_name != dev.type_name:
                    raise SconeError("the simulations of a batch must have the same devices")
                p = np.zeros(laws.N_PARAMS)
                vals = devs[k].law_params(side)
                p[:len(vals)] = vals
                sim_values.append(p)
            prm.append(sim_values)
    return _with_motors(table, rows, prm, pm, len(blocks))


def motor_table(pm, nsim: int) -> DeviceTable:
    """The device table of a model's joint motors alone (a plant built without a scenario's devices)."""
    return _with_motors(DeviceTable(), [], [], pm, nsim)


def _with_motors(table: DeviceTable, rows: list, prm: list, pm, nsim: int) -> DeviceTable:
    """The table with the model's joint motors appended after the scenario's devices (input 0), and its arrays."""
    m = pm.mj
    for motor in pm.motors:
        row = np.zeros(laws.N_INDEX, dtype=np.int64)
        row[laws.LAW] = laws.MOTOR
        j = motor.joint
        row[laws.QPOS], row[laws.DOF], row[laws.JOINT] = m.jnt_qposadr[j], m.jnt_dofadr[j], j
        rows.append(row)
        table.names.append(f"{motor.name}_motor")
        table.dofs.append(motor.name)
        table.types.append("JointMotor")
        p = np.zeros(laws.N_PARAMS)
        p[:len(laws.MOTOR_COLUMNS)] = (0.0, motor.stiffness, motor.damping, motor.target, motor.max_torque)
        prm.append([p] * nsim)
    if rows:
        table.index = np.array(rows, dtype=np.int64)
        table.params = np.ascontiguousarray(np.transpose(np.array(prm), (1, 0, 2)))
    else:
        table.params = np.zeros((nsim, 0, laws.N_PARAMS))
    return table

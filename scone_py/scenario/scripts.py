"""User scripts of ScriptController and ScriptMeasure blocks: SCONE's Lua scripts (through ``lupa``, the ``script``
extra) and Python scripts, with one API (a subset of SCONE's ``sconelua/lua_api.h``).

A script defines ``init(model, par, side)`` (optional), ``update(model, time)`` (a controller's is required; returns
whether to stop the simulation), ``result(model)`` (a measure's, required) and ``store_data(frame)`` (optional).
Each simulation runs its own copy of the script (its own globals). ``init`` runs when the scenario is built, so
that the parameters it creates (``par:create_from_mean_std``, ``par:create_from_string``) are optimisation
parameters like any other; the model it sees then knows its names (actuators, muscles, coordinates, bodies) but not
its state. From the first control step on, the same handles read the simulation's state (``bind``).

Every property of the block is also a string in the script's ``scone`` table (``scone.target_body``), as in SCONE.
A script is code that the scenario's author chose to run: scone-py runs it as it is, with the rights of the user
running scone-py (docs/scripts.md). No other scenario key runs code.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from scone_py.core.errors import SconeError


class ScriptError(SconeError):
    """An error raised by or about a user script, located in the script when the line is known."""


class Vec3(tuple):
    """A 3-vector (x, y, z) with SCONE's vec3 operations."""

    def __new__(cls, x=0.0, y=0.0, z=0.0):
        return super().__new__(cls, (float(x), float(y), float(z)))

    x = property(lambda v: v[0])
    y = property(lambda v: v[1])
    z = property(lambda v: v[2])

    def __add__(self, o):
        return Vec3(self[0] + o[0], self[1] + o[1], self[2] + o[2])

    def __sub__(self, o):
        return Vec3(self[0] - o[0], self[1] - o[1], self[2] - o[2])

    def __mul__(self, k):
        return Vec3(self[0] * k, self[1] * k, self[2] * k)

    __rmul__ = __mul__

    def __neg__(self):
        return Vec3(-self[0], -self[1], -self[2])

    def length(self) -> float:
        return math.sqrt(self.squared_length())

    def squared_length(self) -> float:
        return self[0] * self[0] + self[1] * self[1] + self[2] * self[2]

    def normalized(self) -> Vec3:
        n = self.length()
        return self * (1.0 / n) if n > 0 else Vec3()

    def dot_product(self, o) -> float:
        return self[0] * o[0] + self[1] * o[1] + self[2] * o[2]

    def cross_product(self, o) -> Vec3:
        return Vec3(self[1] * o[2] - self[2] * o[1], self[2] * o[0] - self[0] * o[2], self[0] * o[1] - self[1] * o[0])


class _Handle:
    """Base of the objects a script gets: a model part, read through the model's bound state."""

    _what = "object"

    def __getattr__(self, name: str):
        if name.startswith("_"):
            raise AttributeError(name)
        raise ScriptError(f"{self._what}:{name}() is not in scone-py's script API yet",
                          hint="docs/scripts.md lists the functions scripts can call")


class _Part(_Handle):
    """A numbered, named part of the model (an actuator, a coordinate)."""

    def __init__(self, model: ScriptModel, index: int, name: str):
        self._model, self._i, self._name = model, index, name

    def name(self) -> str:
        return self._name


class ScriptActuator(_Part):
    """An actuator (every muscle of a planar model): ``add_input`` adds to its excitation this control step."""

    _what = "actuator"

    def add_input(self, value: float) -> None:
        self._model.state().add_input(self._i, float(value))

    def input(self) -> float:
        return self._model.state().input(self._i)

    def min_input(self) -> float:
        return self._model.state().muscle("min_input", self._i)

    def max_input(self) -> float:
        return self._model.state().muscle("max_input", self._i)


class ScriptMuscle(ScriptActuator):
    """A muscle: its state as the plant computes it (lengths [m], velocities [m/s], forces [N], normalised by
    optimal fibre length, maximal isometric force)."""

    _what = "muscle"
    _QUANTITIES = ("excitation", "activation", "fiber_length", "normalized_fiber_length", "optimal_fiber_length",
                   "fiber_velocity", "normalized_fiber_velocity", "tendon_length", "tendon_slack_length",
                   "muscle_tendon_length", "force", "normalized_force", "active_fiber_force", "max_isometric_force")



def _delayed_muscle_sensor(quantity: str):
    def create(self, delay) -> ScriptDelayedSensor:
        return self._model.delayed_sensor(("muscle", quantity, self._i), self._name, delay)

    create.__name__ = f"create_delayed_{quantity}_sensor"
    return create


#: SCONE's delayed muscle sensors (MuscleForceSensor, ...): what each reads, normalised as SCONE's sensors are
DELAYED_MUSCLE_SENSORS = {"force": "normalized_force", "length": "normalized_fiber_length",
                          "velocity": "normalized_fiber_velocity", "activation": "activation"}
for _kind, _q in DELAYED_MUSCLE_SENSORS.items():
    setattr(ScriptMuscle, f"create_delayed_{_kind}_sensor", _delayed_muscle_sensor(_q))


def _create_delayed_actuator(self, delay) -> ScriptDelayedActuator:
    return self._model.delayed_actuator(self._i, self._name, delay)


ScriptMuscle.create_delayed_actuator = _create_delayed_actuator  # type: ignore[attr-defined]


def _muscle_quantity(quantity: str):
    def read(self) -> float:
        return self._model.state().muscle(quantity, self._i)

    read.__name__ = quantity
    return read


for _q in ScriptMuscle._QUANTITIES:
    setattr(ScriptMuscle, _q, _muscle_quantity(_q))


class ScriptDof(_Part):
    """A coordinate: position [rad or m], velocity, the limit force's moment [N m]."""

    _what = "dof"

    def position(self) -> float:
        return self._model.state().dof("position", self._i)

    def velocity(self) -> float:
        return self._model.state().dof("velocity", self._i)

    def limit_torque(self) -> float:
        return self._model.state().dof("limit_torque", self._i)

    def is_rotational(self) -> bool:
        return not self._name.endswith(("_tx", "_ty", "_tz"))

    def create_delayed_position_sensor(self, delay) -> ScriptDelayedSensor:
        return self._model.delayed_sensor(("dof", "position", self._i), self._name, delay)

    def create_delayed_velocity_sensor(self, delay) -> ScriptDelayedSensor:
        return self._model.delayed_sensor(("dof", "velocity", self._i), self._name, delay)


class ScriptDelayedSensor(_Handle):
    """A sensor read with a neural delay (SCONE's LuaDelayedSensor): ``value()`` is the sensor's value
    ``delay_buffer_size()`` control steps ago (the first value before that)."""

    _what = "delayed sensor"

    def __init__(self, model: ScriptModel, channel: int, size: int):
        self._model, self._channel, self._size = model, channel, size

    def value(self) -> float:
        return self._model.delays.sensor_value(self._channel)

    def delay_buffer_size(self) -> int:
        return self._size


class ScriptDelayedActuator(_Handle):
    """An actuator input with a neural delay (SCONE's LuaDelayedActuator): what ``add_input(u)`` adds this control
    step reaches the actuator ``delay_buffer_size()`` control steps later."""

    _what = "delayed actuator"

    def __init__(self, model: ScriptModel, channel: int, size: int):
        self._model, self._channel, self._size = model, channel, size

    def add_input(self, value) -> None:
        self._model.delays.add_actuator_input(self._channel, float(value))

    def delay_buffer_size(self) -> int:
        return self._size


def delay_buffer_size(delay: float, control_step: float) -> int:
    """Control steps of a one-way delay [s] (SCONE's GetDelaySampleSize of the two-way delay 2 * delay: the
    nearest whole number of steps, at least 1)."""
    return max(1, int(math.floor(max(1.0, 0.5 * (2.0 * delay) / control_step) + 0.5)))


class DelayLines:
    """The delay buffers of one simulation's script (SCONE's DelayedSensorGroup / DelayedActuatorGroup): per
    channel a ring of ``size`` values with SCONE's circular-buffer rule (front: the oldest value kept, back: the one
    being written; advancing a full ring drops its front). The batch calls :meth:`before_update` and
    :meth:`after_update` around the script's update() each control step (SCONE's Model::UpdateControlValues)."""

    def __init__(self):
        self.sensors: list[tuple] = []  # (key, size): key = ("muscle" | "dof", quantity, index)
        self.actuators: list[tuple] = []  # (muscle index, size)
        self._rings: list[list] = []  # per sensor then per actuator channel: [values, in, out]

    def add_sensor(self, key: tuple, size: int) -> int:
        for k, (other, n) in enumerate(self.sensors):
            if other == key:
                if n != size:
                    raise ScriptError(f"a delayed sensor of the same quantity cannot have different delays "
                                      f"({n} and {size} control steps)")
                return k
        self.sensors.append((key, size))
        return len(self.sensors) - 1

    def add_actuator(self, muscle: int, size: int) -> int:
        for k, (other, n) in enumerate(self.actuators):
            if other == muscle:
                if n != size:
                    raise ScriptError(f"a delayed actuator cannot have different delays ({n} and {size} control "
                                      "steps)")
                return k
        self.actuators.append((muscle, size))
        return len(self.actuators) - 1

    def reset(self) -> None:
        self._rings = [[[0.0] * n, 0, 0] for _, n in self.sensors + self.actuators]

    @staticmethod
    def _advance(ring: list) -> None:
        n = len(ring[0])
        ring[1] = (ring[1] + 1) % n
        if ring[1] == ring[2]:
            ring[2] = (ring[2] + 1) % n

    def sensor_value(self, k: int) -> float:
        ring = self._rings[k]
        return ring[0][ring[2]]

    def add_actuator_input(self, k: int, value: float) -> None:
        ring = self._rings[len(self.sensors) + k]
        ring[0][ring[1]] += value

    def _write_sensors(self, state) -> None:
        for (key, _), ring in zip(self.sensors, self._rings):
            kind, quantity, i = key
            ring[0][ring[1]] = state.muscle(quantity, i) if kind == "muscle" else state.dof(quantity, i)

    def _actuators(self):
        return zip(self.actuators, self._rings[len(self.sensors):])

    def before_update(self, state, first: bool) -> None:
        """Before the script's update(): at t > 0 each delayed actuator's oldest input goes to its actuator, its
        ring advances and the new slot starts at 0; at t = 0 the slots start at 0 and the sensors take the
        current values."""
        if not self._rings:
            self.reset()
        for (muscle, _), ring in self._actuators():
            if not first:
                state.add_input(muscle, ring[0][ring[2]])
                self._advance(ring)
            ring[0][ring[1]] = 0.0
        if first:
            self._write_sensors(state)

    def after_update(self, state, first: bool) -> None:
        """After the script's update(): at t > 0 the sensor rings advance and take the current values; at t = 0
        what the script added goes to the actuators at once."""
        if first:
            for (muscle, _), ring in self._actuators():
                state.add_input(muscle, ring[0][ring[2]])
            return
        for ring in self._rings[:len(self.sensors)]:
            self._advance(ring)
        self._write_sensors(state)


class ScriptBody(_Handle):
    """A body: centre of mass position [m] and velocity [m/s] (world frame), a point's position and velocity
    (point in the body's frame), orientation as a rotation vector [rad] and angular velocity [rad/s]."""

    _what = "body"

    def __init__(self, model: ScriptModel, name: str):
        self._model, self._name = model, name

    def name(self) -> str:
        return self._name

    def mass(self) -> float:
        return self._model.state().body_mass(self._name)

    def com_pos(self) -> Vec3:
        return Vec3(*self._model.state().body_point(self._name, None)[0])

    def com_vel(self) -> Vec3:
        return Vec3(*self._model.state().body_point(self._name, None)[1])

    def point_pos(self, point) -> Vec3:
        return Vec3(*self._model.state().body_point(self._name, tuple(point))[0])

    def point_vel(self, point) -> Vec3:
        return Vec3(*self._model.state().body_point(self._name, tuple(point))[1])

    def ang_pos(self) -> Vec3:
        return Vec3(*self._model.state().body_rotation_vector(self._name))

    def ang_vel(self) -> Vec3:
        return Vec3(*self._model.state().body_point(self._name, None)[2])

    def contact_force(self) -> Vec3:
        """The ground contact force on the body [N] (world frame): the sum over its contact spheres (SCONE's
        Body::GetContactForce; zero for a body without contact spheres)."""
        return Vec3(*self._model.state().body_contact(self._name)[0])

    def contact_point(self) -> Vec3:
        """Where that force acts [m] (world frame): its centre of pressure on the ground, as the legs' (zero
        without vertical force)."""
        return Vec3(*self._model.state().body_contact(self._name)[1])

    def add_external_force(self, *xyz) -> None:
        """Add a force [N] (world frame; x, y, z or a vec3) that stays until its opposite is added."""
        self._model.state().add_external(self._name, "force", _vector(xyz))

    def add_external_moment(self, *xyz) -> None:
        """Add a moment [N m] (world frame; x, y, z or a vec3) that stays until its opposite is added."""
        self._model.state().add_external(self._name, "moment", _vector(xyz))


def _vector(xyz: tuple) -> tuple[float, float, float]:
    """(x, y, z) from three numbers or one vector."""
    v = tuple(xyz[0]) if len(xyz) == 1 else xyz
    if len(v) != 3:
        raise ScriptError(f"a vector needs x, y and z, not {len(v)} value(s)")
    return tuple(float(x) for x in v)  # type: ignore[return-value]


class ScriptControllerHandle(_Handle):
    """The controller a ScriptController's script gets (SCONE's LuaController): its name and the control parameters
    of the reflexes it contains (their gains, offsets and C0, named as their parameters: ``S11111.soleus.KF``),
    which the script may read and set while the simulation runs (Tutorial 6c), and its child controllers, which
    it may disable and enable again (``set_child_enabled(i, false)``: their reflexes give nothing from that control
    step on, for that simulation)."""

    _what = "controller"

    def __init__(self, name: str, build_values: dict[str, float] | None = None, children: list | None = None):
        self._name = name
        self._controller, self._s, self._rows = None, 0, None
        #: per child controller: (name, (its reflex rows, its block type)); rows once bound
        self._children = [(n, (None, t)) for n, t in (children or [])]
        #: while the scenario is built (init): the reflexes' values by control-parameter name
        self._build_values = dict(build_values or {})
        self._names = list(self._build_values)

    def bind(self, controller, s: int, rows: set, children: list | None = None) -> None:
        """The compiled controller (scone_py.controllers.compile.CompiledController), the simulation's index, the
        reflex rows under this ScriptController and per child controller its (name, (reflex rows, type))."""
        self._controller, self._s, self._rows = controller, s, rows
        if children is not None:
            self._children = list(children)
        self._names = [n for n, entries in controller.control_parameters.items()
                       if any(r in rows for _, r, _ in entries)]

    def name(self) -> str:
        return self._name

    def get_control_parameter_names(self) -> list:
        return list(self._names)

    def get_control_parameter(self, name: str) -> float:
        if self._controller is None:
            value = self._build_values.get(str(name))
        else:
            value = self._controller.control_parameter(self._s, str(name), self._rows)
        if value is None:
            raise ScriptError(f"controller:get_control_parameter('{name}'): no such control parameter",
                              hint="controller:get_control_parameter_names() lists them")
        return value

    def set_control_parameter(self, name: str, value) -> int:
        if self._controller is None:
            raise ScriptError("controller:set_control_parameter() runs in update(), not init()")
        return self._controller.set_control_parameter(self._s, str(name), float(value), self._rows)

    # -- child controllers (SCONE's LuaController child_count, child, set_child_enabled, is_child_enabled) --------
    def child_count(self) -> int:
        return len(self._children)

    def _child(self, i, what: str) -> tuple:
        k = int(i)
        if not 1 <= k <= len(self._children):
            raise ScriptError(f"controller:{what}({i}): child index out of range 1..{len(self._children)} (Lua "
                              "counts from 1)")
        return self._children[k - 1]

    def child(self, i) -> ScriptChildController:
        name, _ = self._child(i, "child")
        return ScriptChildController(self, int(i), name)

    def set_child_enabled(self, i, enabled) -> None:
        name, (rows, kind) = self._child(i, "set_child_enabled")
        if self._controller is None:
            raise ScriptError("controller:set_child_enabled() runs in update(), not init()")
        if not rows:
            raise ScriptError(f"controller:set_child_enabled({i}): child '{name}' ({kind}) has no reflexes; "
                              "scone-py enables and disables a ScriptController's reflex controllers")
        self._controller.set_rows_enabled(self._s, rows, bool(enabled))

    def is_child_enabled(self, i) -> bool:
        name, (rows, _) = self._child(i, "is_child_enabled")
        table = self._controller.row_enabled if self._controller is not None else None
        return table is None or not rows or bool(all(table[self._s, r] for r in rows))


class ScriptChildController(_Handle):
    """A child controller of a ScriptController, as ``controller:child(i)`` gives it (SCONE's LuaController):
    ``name()``, ``enable(b)``, ``enabled()``."""

    _what = "child controller"

    def __init__(self, parent: ScriptControllerHandle, index: int, name: str):
        self._parent, self._index, self._name = parent, index, name

    def name(self) -> str:
        return self._name

    def enable(self, enabled) -> None:
        self._parent.set_child_enabled(self._index, enabled)

    def enabled(self) -> bool:
        return self._parent.is_child_enabled(self._index)


class _BuildState:
    """The model's state while the scenario is built: only the clock (0) and the duration are known."""

    def __init__(self, max_duration: float):
        self._max_duration = max_duration

    def time(self) -> float:
        return 0.0

    def __getattr__(self, name: str):
        if name.startswith("_"):
            raise AttributeError(name)
        raise ScriptError("a script's init() can ask the model for its names, not its state",
                          hint="read the state in update(); scone-py runs init() while it builds the scenario")


class ScriptModel(_Handle):
    """The model a script sees (SCONE's LuaModel): its parts by 1-based index or by name, the clock, the centre of
    mass. Its state comes from ``bind(state)`` (scone_py.simulation.scripting.ScriptState)."""

    _what = "model"

    def __init__(self, names, max_duration: float, neural_delays: dict | None = None,
                 control_step: float | None = None):
        self._names = names
        self._state = _BuildState(max_duration)
        #: the model's neural_delays block: name -> two-way delay [s]
        self._neural_delays = dict(neural_delays or {})
        self._control_step = control_step
        #: the delayed sensors and actuators the script made; None where its block cannot have them
        self.delays: DelayLines | None = DelayLines()
        self._muscles = [ScriptMuscle(self, i, n) for i, n in enumerate(names.muscles)]
        self._dofs = [ScriptDof(self, i, n) for i, n in enumerate(names.dofs)]
        self._bodies = [ScriptBody(self, n) for n in names.bodies]

    def bind(self, state) -> None:
        self._state = state

    def state(self):
        return self._state

    @staticmethod
    def _at(items: list, i, what: str):
        k = int(i)
        if not 1 <= k <= len(items):
            raise ScriptError(f"{what} index {i} is out of range 1..{len(items)} (Lua counts from 1)")
        return items[k - 1]

    @staticmethod
    def _named(items: list, name: str, what: str):
        for h in items:
            if h.name() == name:
                return h
        raise ScriptError(f"the model has no {what} '{name}'")

    def time(self) -> float:
        return self._state.time()

    def delta_time(self) -> float:
        return self._state.delta_time()

    def max_duration(self) -> float:
        return self._state.max_duration()

    def com_pos(self) -> Vec3:
        return Vec3(*self._state.com_position())

    def com_vel(self) -> Vec3:
        return Vec3(*self._state.com_velocity())

    def mass(self) -> float:
        return self._state.mass()

    def gravity(self) -> Vec3:
        return Vec3(*self._state.gravity())

    def actuator_count(self) -> int:
        return len(self._muscles)

    def actuator(self, i) -> ScriptActuator:
        return self._at(self._muscles, i, "actuator")

    def find_actuator(self, name: str) -> ScriptActuator:
        return self._named(self._muscles, name, "actuator")

    muscle_count, muscle, find_muscle = actuator_count, actuator, find_actuator

    def dof_count(self) -> int:
        return len(self._dofs)

    def dof(self, i) -> ScriptDof:
        return self._at(self._dofs, i, "dof")

    def find_dof(self, name: str) -> ScriptDof:
        return self._named(self._dofs, name, "dof")

    def body_count(self) -> int:
        return len(self._bodies)

    def body(self, i) -> ScriptBody:
        return self._at(self._bodies, i, "body")

    def find_body(self, name: str) -> ScriptBody:
        return self._named(self._bodies, name, "body")

    def find_body_index(self, name: str) -> int:
        return [b.name() for b in self._bodies].index(self.find_body(name).name()) + 1

    # -- neural delays (SCONE's neural_delays block of the model: two-way delays) ----------------------------------
    def find_two_way_neural_delay(self, name: str) -> float:
        """The model's neural_delays entry of ``name`` [s], 0 where it has none."""
        return float(self._neural_delays.get(str(name), 0.0))

    def find_one_way_neural_delay(self, name: str) -> float:
        return 0.5 * self.find_two_way_neural_delay(name)

    def _delay_size(self, delay, what: str, sensor: bool) -> int:
        if self.delays is None:
            raise ScriptError(f"{what}: delayed sensors and actuators belong to a ScriptController's script",
                              hint="create them in the init() of a ScriptController")
        if self._control_step is None:
            raise ScriptError(f"{what}: the model's control step is not known here")
        delay = float(delay)
        if sensor and not delay > 0.0:
            raise ScriptError(f"{what}: invalid neural delay {delay} (a delayed sensor needs a positive delay)")
        return delay_buffer_size(delay, self._control_step)

    def delayed_sensor(self, key: tuple, name: str, delay) -> ScriptDelayedSensor:
        size = self._delay_size(delay, f"the delayed {key[1]} sensor of {name}", True)
        return ScriptDelayedSensor(self, self.delays.add_sensor(key, size), size)

    def delayed_actuator(self, muscle: int, name: str, delay) -> ScriptDelayedActuator:
        size = self._delay_size(delay, f"the delayed actuator of {name}", False)
        return ScriptDelayedActuator(self, self.delays.add_actuator(muscle, size), size)

    def _muscle_index(self, name: str) -> int:
        return self._muscles.index(self.find_muscle(name))

    def create_delayed_muscle_force_sensor(self, muscle: str, delay) -> ScriptDelayedSensor:
        return self.delayed_sensor(("muscle", "normalized_force", self._muscle_index(muscle)), muscle, delay)

    def create_delayed_muscle_length_sensor(self, muscle: str, delay) -> ScriptDelayedSensor:
        return self.delayed_sensor(("muscle", "normalized_fiber_length", self._muscle_index(muscle)), muscle, delay)

    def create_delayed_muscle_velocity_sensor(self, muscle: str, delay) -> ScriptDelayedSensor:
        return self.delayed_sensor(("muscle", "normalized_fiber_velocity", self._muscle_index(muscle)), muscle,
                                   delay)

    def create_delayed_muscle_activation_sensor(self, muscle: str, delay) -> ScriptDelayedSensor:
        return self.delayed_sensor(("muscle", "activation", self._muscle_index(muscle)), muscle, delay)

    def create_delayed_muscle_actuator(self, muscle: str, delay) -> ScriptDelayedActuator:
        return self.delayed_actuator(self._muscle_index(muscle), muscle, delay)


class ScriptParams(_Handle):
    """``par``: optimisation parameters a script creates, named after the block's parameter prefix."""

    _what = "par"

    def __init__(self, params, node):
        self._params, self._node = params, node

    def create_from_mean_std(self, name: str, mean, std, lo=-1e15, hi=1e15) -> float:
        return self._params.get_value(str(name), float(mean), float(std), float(lo), float(hi))

    def create_from_string(self, name: str, spec) -> float:
        from scone_py.scenario.params import ParamSpecError, parse_spec

        full = self._params.full_name(str(name))
        existing = self._params.try_get(full)
        if existing is not None:
            return existing
        try:
            info = parse_spec(str(spec), self._params.options, full)
        except ParamSpecError as e:
            raise ScriptError(f"par:create_from_string('{name}', '{spec}'): {e}", self._node.key_loc) from None
        return self._params.get_value(str(name), info.mean, info.std, info.min, info.max)

    def get(self, name: str) -> float:
        v = self._params.try_get(self._params.full_name(str(name)))
        if v is None:
            raise ScriptError(f"par:get('{name}'): no such parameter")
        return v


class ScriptFrame(_Handle):
    """``frame`` of store_data: values recorded as channels of the .sto."""

    _what = "frame"

    def __init__(self, time: float):
        self._time = time
        self.values: dict[str, float] = {}

    def set_value(self, name: str, value) -> None:
        self.values[str(name)] = float(value)

    def set_bool(self, name: str, value) -> None:
        self.values[str(name)] = 1.0 if value else 0.0

    def set_vec3(self, name: str, v) -> None:
        for axis, x in zip("xyz", v):
            self.values[f"{name}_{axis}"] = float(x)

    def time(self) -> float:
        return self._time


class SconeNamespace:
    """The ``scone`` table of a script: the block's properties (strings) and the log functions."""

    def __init__(self, properties: dict[str, str], log):
        self._log = log
        self.__dict__.update(properties)

    def trace(self, *msg):
        self._log("trace", msg)

    def debug(self, *msg):
        self._log("debug", msg)

    def info(self, *msg):
        self._log("info", msg)

    def warning(self, *msg):
        self._log("warning", msg)

    def error(self, *msg):
        raise ScriptError(" ".join(str(m) for m in msg))


# -- the two languages ------------------------------------------------------------------------------------------------

_LUA_PRELUDE = r"""
local py_kind, py_call, py_message, VEC3, py_len, py_at = ...
vec3 = {}
vec3.__index = vec3
function vec3.new(a, b, c, d)
  if a == vec3 then a, b, c = b, c, d end
  return setmetatable({ x = a or 0, y = b or 0, z = c or 0 }, vec3)
end
vec3.__add = function(u, v) return vec3.new(u.x + v.x, u.y + v.y, u.z + v.z) end
vec3.__sub = function(u, v) return vec3.new(u.x - v.x, u.y - v.y, u.z - v.z) end
vec3.__unm = function(u) return vec3.new(-u.x, -u.y, -u.z) end
vec3.__mul = function(u, v)
  if type(u) == "number" then return vec3.new(u * v.x, u * v.y, u * v.z) end
  if type(v) == "number" then return vec3.new(v * u.x, v * u.y, v * u.z) end
  return u.x * v.x + u.y * v.y + u.z * v.z
end
vec3.__eq = function(u, v) return u.x == v.x and u.y == v.y and u.z == v.z end
vec3.__tostring = function(u) return u.x .. " " .. u.y .. " " .. u.z end
function vec3:squared_length() return self.x * self.x + self.y * self.y + self.z * self.z end
function vec3:length() return math.sqrt(self:squared_length()) end
function vec3:normalize()
  local n = self:length()
  if n > 0 then self.x, self.y, self.z = self.x / n, self.y / n, self.z / n end
  return n
end
function vec3:dot_product(v) return self.x * v.x + self.y * v.y + self.z * v.z end
function vec3:cross_product(v)
  return vec3.new(self.y * v.z - self.z * v.y, self.z * v.x - self.x * v.z, self.x * v.y - self.y * v.x)
end
function vec3:clear() self.x, self.y, self.z = 0, 0, 0 end
local proxies = setmetatable({}, { __mode = "k" })
local wrap
local function to_lua(v)
  local k = py_kind(v)
  if k == "handle" then return wrap(v) end
  if k == "list" then
    local t = {}
    for i = 1, py_len(v) do t[i] = to_lua(py_at(v, i - 1)) end
    return t
  end
  return v
end
local function to_py(v)
  if getmetatable(v) == vec3 then return { v.x, v.y, v.z, [0] = VEC3 } end
  if type(v) == "table" and rawget(v, "__py") ~= nil then return rawget(v, "__py") end
  return v
end
wrap = function(obj)
  local p = setmetatable({ __py = obj }, { __index = function(t, key)
    local f = function(self, ...)
      local n = select("#", ...)
      local args = { ... }
      for i = 1, n do args[i] = to_py(args[i]) end
      local ok, out, y, z, w = pcall(py_call, obj, key, table.unpack(args, 1, n))
      if not ok then error(py_message(out), 2) end  -- level 2: the script's line that called
      if out == VEC3 then return vec3.new(y, z, w) end
      return to_lua(out)
    end
    rawset(t, key, f)
    return f
  end })
  return p
end
return wrap, to_lua
"""


class _LuaScript:
    """A Lua script in its own Lua state (lupa)."""

    language = "Lua"

    def __init__(self, path: Path, source: str, scone: SconeNamespace, node):
        try:
            import lupa
        except ImportError:
            raise SconeError(f"{path.name} is a Lua script, and running Lua scripts needs the lupa package",
                             node.key_loc, "pip install 'scone-py[script]' (or pip install lupa)") from None
        self.path, self.node = path, node
        self._lupa = lupa
        self.lua = lupa.LuaRuntime(unpack_returned_tuples=True, register_eval=False)
        self._wrap, self._to_lua = self.lua.execute(_LUA_PRELUDE, _kind, _call, _message, _VEC3, len, _at)
        g = self.lua.globals()
        table = self.lua.table()
        for k, v in vars(scone).items():
            if not k.startswith("_"):
                table[k] = v
        for name in ("trace", "debug", "info", "warning", "error"):
            table[name] = getattr(scone, name)
        g.scone = table
        g.package.path = str(path.parent / "?.lua")
        self._run(lambda: self.lua.execute(source, name=f"@{path.name}"))
        self.functions = {n: g[n] for n in ("init", "update", "result", "store_data") if g[n] is not None}
        self._proxies: dict[int, tuple] = {}

    def _run(self, fn):
        try:
            return fn()
        except self._lupa.LuaError as e:
            raise _located(self.path, str(e), self.node) from None

    def call(self, name: str, *args):
        """Call a script function; the handles passed (the model, the frame, par) are wrapped once each and kept
        alive for the script's life."""
        lua_args = []
        for a in args:
            if isinstance(a, _Handle):
                proxy = self._proxies.get(id(a))
                if proxy is None or proxy[0] is not a:
                    proxy = self._proxies[id(a)] = (a, self._wrap(a))
                a = proxy[1]
            lua_args.append(a)
        f = self.functions[name]
        return self._run(lambda: f(*lua_args))


class _PythonScript:
    """A Python script: its module-level code run in a namespace of its own."""

    language = "Python"

    def __init__(self, path: Path, source: str, scone: SconeNamespace, node):
        self.path, self.node = path, node
        self.namespace: dict[str, Any] = {"__name__": f"scone_script_{path.stem}", "__file__": str(path),
                                          "scone": scone, "vec3": Vec3}
        try:
            code = compile(source, str(path), "exec")
        except SyntaxError as e:
            raise ScriptError(f"{path.name}:{e.lineno}: {e.msg}", node.key_loc) from None
        self._run(lambda: exec(code, self.namespace))
        self.functions = {n: self.namespace[n] for n in ("init", "update", "result", "store_data")
                          if callable(self.namespace.get(n))}
        self._arity: dict[str, int] = {}

    def _run(self, fn):
        try:
            return fn()
        except SconeError:
            raise
        except Exception as e:  # the user's code: say where, never a traceback of ours
            import traceback

            tb = [f for f in traceback.extract_tb(e.__traceback__) if f.filename == str(self.path)]
            where = f"{self.path.name}:{tb[-1].lineno}" if tb else self.path.name
            raise ScriptError(f"{where}: {type(e).__name__}: {e}", self.node.key_loc) from None

    def call(self, name: str, *args):
        """Call a script function with as many of ``args`` as it takes (SCONE passes more than most scripts use,
        which Lua drops)."""
        f = self.functions[name]
        n = self._arity.get(name)
        if n is None:
            import inspect

            try:
                ps = inspect.signature(f).parameters.values()
                n = len(args) if any(p.kind == p.VAR_POSITIONAL for p in ps) else sum(
                    p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) for p in ps)
            except (TypeError, ValueError):
                n = len(args)
            self._arity[name] = n
        return self._run(lambda: f(*args[:n]))


#: the first of the values a Python call returns to Lua for a vector (then x, y, z): lupa unpacks a returned tuple
#: into several Lua values, so no short-lived Python object crosses into Lua (lupa keys the objects it hands Lua
#: by identity, and a freed object's identity is reused)
_VEC3 = "\x00vec3"


def _kind(v) -> str | None:
    if isinstance(v, _Handle):
        return "handle"
    return "list" if isinstance(v, list) else None


def _at(v, i):
    return v[int(i)]


def _call(obj, name, *args):
    """obj.name(*args) for Lua: a vec3 argument (a table tagged _VEC3 at index 0) becomes a Vec3."""
    if any(hasattr(a, "values") and not isinstance(a, (str, bytes)) for a in args):
        args = tuple(Vec3(a[1], a[2], a[3]) if hasattr(a, "values") and a[0] == _VEC3 else a for a in args)
    out = getattr(obj, name)(*args)
    return (_VEC3, *out) if isinstance(out, Vec3) else out


def _message(error) -> str:
    """The text of an error a Python call raised inside Lua (lupa hands pcall the exception, or its text)."""
    if isinstance(error, SconeError):
        return error.message + (f" ({error.hint})" if error.hint else "")
    if isinstance(error, BaseException):
        return f"{type(error).__name__}: {error}"
    if isinstance(error, tuple) and len(error) >= 2 and isinstance(error[1], BaseException):
        return _message(error[1])
    return str(error)


def _located(path: Path, message: str, node) -> ScriptError:
    """A Lua error ('file.lua:12: message', maybe with a traceback) as a ScriptError naming the script's line."""
    first = message.strip().splitlines()[0] if message.strip() else message
    return ScriptError(f"error in {path.name}: {first}", node.key_loc if node is not None else None,
                       "fix the script; its line is given after its name")


class Script:
    """One simulation's copy of a block's script: loaded, its ``init`` run with the block's parameters."""

    def __init__(self, path: Path, properties: dict[str, str], names, max_duration: float, node, required: str,
                 log=None, neural_delays: dict | None = None, control_step: float | None = None):
        self.path = Path(path)
        self.messages: list[tuple[str, str]] = []
        self._log = log or (lambda level, msg: self.messages.append((level, " ".join(str(m) for m in msg))))
        scone = SconeNamespace(properties, self._log)
        source = self.path.read_text()
        kind = _LuaScript if self.path.suffix.lower() == ".lua" else _PythonScript
        self.impl = kind(self.path, source, scone, node)
        if required not in self.impl.functions:
            raise ScriptError(f"{self.path.name} has no function {required}(), which a script of this block needs",
                              node.key_loc, f"define {required}(...) in the script")
        self.model = ScriptModel(names, max_duration, neural_delays, control_step) if names is not None else None
        self._frame = ScriptFrame(0.0)
        self._params = None
        #: files the script uses besides itself (the block's external_files), copied with it into results folders
        self.external_files: list[Path] = []
        #: what init() and update() get after their SCONE arguments (a ScriptController's: its controller)
        self.extra_args: tuple = ()

    @property
    def language(self) -> str:
        return self.impl.language

    def has(self, name: str) -> bool:
        return name in self.impl.functions

    def init(self, params, side: int, node) -> None:
        if self.has("init"):
            self._params = ScriptParams(params, node)  # kept: the script may keep par
            self.impl.call("init", self.model, self._params, float(side), *self.extra_args)

    def update(self, time: float) -> bool:
        return bool(self.impl.call("update", self.model, float(time), *self.extra_args))

    def result(self) -> float:
        value = self.impl.call("result", self.model)
        try:
            return float(value)
        except (TypeError, ValueError):
            raise ScriptError(f"{self.path.name}: result() returned {value!r}, not a number") from None

    def store_data(self, time: float) -> dict[str, float]:
        if not self.has("store_data"):
            return {}
        frame = self._frame
        frame._time, frame.values = time, {}  # one frame object for the script's life (see _VEC3)
        self.impl.call("store_data", frame)
        return frame.values

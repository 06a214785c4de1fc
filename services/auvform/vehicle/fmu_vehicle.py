"""Run a vehicle FMU in-process with fmpy, with a per-tick path that calls the FMU's C functions directly.

fmpy loads the FMU and walks it through instantiation and initialization; after that, ``set_inputs``,
``step`` and the output readers call ``fmi2SetReal``/``fmi2DoStep``/``fmi2GetReal`` through ctypes with
value-reference and value arrays built once, so a control tick converts no Python lists.
"""

from __future__ import annotations

import ctypes
import math
import shutil
import threading
import weakref
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any

from auvform.errors import FmuError
from auvform.state import BodyVelocity, Pose
from auvform.vehicle.description import read_builtin_description
from auvform.vehicle.model_spec import CURRENT_COMPONENT_ROLES, CURRENT_POLAR_ROLES

POSE_NAMES: tuple[str, ...] = ("x", "y", "z", "phi", "theta", "psi")
VELOCITY_NAMES: tuple[str, ...] = ("u", "v", "w", "p", "q", "r")
ACTUATOR_NAMES: tuple[str, ...] = ("rudder", "stern", "rpm")

_FMI2_OK, _FMI2_WARNING, _FMI2_ERROR = 0, 1, 3
_STATUS_NAMES = ("ok", "warning", "discard", "error", "fatal", "pending")

# fmpy changes the process-wide working directory while it loads a shared library.
_LOAD_LOCK = threading.Lock()
_NO_PARAMETERS: Mapping[str, float] = MappingProxyType({})

_c_uint_p = ctypes.POINTER(ctypes.c_uint)
_c_int_p = ctypes.POINTER(ctypes.c_int)


def c_function(dll: ctypes.CDLL, name: str, restype: Any, *argtypes: Any) -> Any:
    """A fresh ctypes function object, so fmpy's own argtypes on the shared one do not matter.

    Without ``argtypes`` the caller must pass ctypes objects; the per-tick functions are bound that way
    because ctypes' argument conversion costs more than the FMI call itself.
    """
    function = dll._FuncPtr((name, dll))
    function.restype = restype
    if argtypes:
        function.argtypes = argtypes
    return function


def _check_archive(path: Path) -> None:
    if not path.is_file():
        raise FmuError(f"FMU not found: {path}")
    if not zipfile.is_zipfile(path):
        raise FmuError(f"{path} is not an FMU: it is not a zip archive")
    with zipfile.ZipFile(path) as archive:
        if "modelDescription.xml" not in archive.namelist():
            raise FmuError(f"{path} is not an FMU: the archive has no modelDescription.xml")


class FmuVehicle:
    """One of the built-in FMI 2.0 co-simulation vehicle FMUs (Remus100, Unicycle) stepped from Python
    (a foreign FMU is a `MappedVehicle`).

    ``parameters`` maps variable names to values and is applied at initialization;
    ``input_names`` fixes the order of the values passed to ``set_inputs``.
    """

    def __init__(
        self,
        path: Path,
        parameters: Mapping[str, float] = _NO_PARAMETERS,
        *,
        instance_name: str = "vehicle",
        start_time: float = 0.0,
        input_names: Sequence[str] = ("u_ref", "r_ref", "z_ref"),
    ) -> None:
        from fmpy import extract
        from fmpy.fmi2 import FMU2Slave

        self.path = Path(path)
        self.instance_name = instance_name
        self.start_time = float(start_time)
        self._parameters = dict(parameters)
        self._messages: list[str] = []
        self._slave: Any = None
        _check_archive(self.path)

        with _LOAD_LOCK:
            try:
                self.model_description = read_builtin_description(self.path)
            except Exception as exc:
                raise FmuError(f"{self.path}: cannot read modelDescription.xml: {exc}") from exc
            if self.model_description.coSimulation is None:
                raise FmuError(f"{self.path} is not a co-simulation FMU")
            self.model_identifier: str = self.model_description.coSimulation.modelIdentifier
            try:
                unzip_dir = extract(str(self.path))
            except Exception as exc:
                raise FmuError(f"{self.path}: cannot extract the FMU: {exc}") from exc
            self._cleanup = weakref.finalize(self, shutil.rmtree, unzip_dir, True)
            try:
                self._slave = FMU2Slave(
                    guid=self.model_description.guid,
                    unzipDirectory=unzip_dir,
                    modelIdentifier=self.model_identifier,
                    instanceName=instance_name,
                )
            except Exception as exc:
                self._cleanup()
                raise FmuError(f"{self.path}: cannot load the {self.model_identifier} binary: {exc}") from exc

        try:
            self._prepare(input_names)
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------------------------------
    # Setup

    def _prepare(self, input_names: Sequence[str]) -> None:
        """Index the variables, bind the C functions, instantiate and initialize."""
        self._variables = {v.name: v for v in self.model_description.modelVariables}
        self._check_parameters()
        self._bind_functions()
        self._input_vrs, self._input_values = self._input_arrays(input_names)
        self.input_names: tuple[str, ...] = tuple(input_names)
        self._pose_vrs, self._pose_values = self._output_arrays(POSE_NAMES)
        self._velocity_vrs, self._velocity_values = self._output_arrays(VELOCITY_NAMES)
        self._has_actuators = all(name in self._variables for name in ACTUATOR_NAMES)
        all_names = POSE_NAMES + VELOCITY_NAMES + (ACTUATOR_NAMES if self._has_actuators else ())
        self._all_vrs, self._all_values = self._output_arrays(all_names)
        self._missing_actuators = () if self._has_actuators else (0.0, 0.0, 0.0)
        self._current_polar, self._current_vrs = self._current_variables()
        self._current_values = (ctypes.c_double * 2)()
        self._c_two = ctypes.c_size_t(2)
        # Arguments of the raw per-tick calls, converted once.
        self._n_inputs = len(self.input_names)
        self._c_n_inputs = ctypes.c_size_t(self._n_inputs)
        self._c_n_all = ctypes.c_size_t(len(all_names))
        self._c_six = ctypes.c_size_t(6)
        self._c_time = ctypes.c_double()
        self._c_dt = ctypes.c_double()
        self._c_false = ctypes.c_int(0)  # noSetFMUStatePriorToCurrentPoint

        # The callbacks must outlive the instance: keep references on self.
        from fmpy import calloc, free
        from fmpy.fmi2 import (
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            self._slave.instantiate(callbacks=self._callbacks)
        except Exception as exc:
            raise self._error("fmi2Instantiate", detail=str(exc)) from exc
        self._component = ctypes.c_void_p(self._slave.component)
        self._initialize()

    def _log(self, _env: Any, _name: bytes, status: int, _category: bytes, message: bytes) -> None:
        # The FMUs hand over finished text with '%' doubled (they cannot assume a formatting logger).
        text = message.decode("utf-8", "replace").replace("%%", "%")
        self._messages.append(f"[{_STATUS_NAMES[status] if 0 <= status < 6 else status}] {text}")

    def _error(self, function: str, status: int | None = None, detail: str = "") -> FmuError:
        parts = [f"{self.model_identifier} ({self.instance_name}): {function} failed"]
        if status is not None:
            parts[0] += f" with status {_STATUS_NAMES[status] if 0 <= status < 6 else status}"
        logged = "; ".join(self._messages)
        self._messages.clear()
        if logged:
            parts.append(logged)
        elif detail:
            parts.append(detail)
        return FmuError(": ".join(parts))

    def _check_parameters(self) -> None:
        valid = sorted(n for n, v in self._variables.items() if v.causality == "parameter")
        for name, value in self._parameters.items():
            variable = self._variables.get(name)
            if variable is None or variable.causality != "parameter":
                raise FmuError(
                    f"{self.model_identifier}: unknown parameter {name!r}; "
                    f"valid parameters: {', '.join(valid)}"
                )
            if variable.type == "Integer" and not float(value).is_integer():
                raise FmuError(f"{self.model_identifier}: parameter {name!r} is an Integer (got {value!r})")

    def _bind_functions(self) -> None:
        dll = self._slave.dll
        c_int, c_void_p, c_size_t = ctypes.c_int, ctypes.c_void_p, ctypes.c_size_t
        # Per-tick functions, raw: called with (c_void_p, c_uint array, c_size_t, c_double array) and
        # (c_void_p, c_double, c_double, c_int) objects made once in _prepare.
        self._set_real = c_function(dll, "fmi2SetReal", c_int)
        self._get_real = c_function(dll, "fmi2GetReal", c_int)
        self._do_step = c_function(dll, "fmi2DoStep", c_int)
        self._set_integer = c_function(dll, "fmi2SetInteger", c_int, c_void_p, _c_uint_p, c_size_t, _c_int_p)

    def _input_arrays(self, names: Sequence[str]) -> tuple[Any, Any]:
        inputs = sorted(n for n, v in self._variables.items() if v.causality == "input")
        for name in names:
            variable = self._variables.get(name)
            if variable is None or variable.causality != "input" or variable.type != "Real":
                raise FmuError(
                    f"{self.model_identifier}: {name!r} is not a Real input; inputs: {', '.join(inputs)}"
                )
        vrs = (ctypes.c_uint * len(names))(*(self._variables[n].valueReference for n in names))
        return vrs, (ctypes.c_double * len(names))()

    def _current_variables(self) -> tuple[bool, Any]:
        """Which variables take the current: the inputs current_north and current_east (False), else the
        tunable parameters current_speed and current_direction (True); (False, None) if neither."""
        def settable(name: str, causality: str, variability: str | None = None) -> bool:
            v = self._variables.get(name)
            return v is not None and v.causality == causality and (variability is None
                                                                    or v.variability == variability)

        for names, polar, causality, variability in (
                (CURRENT_COMPONENT_ROLES, False, "input", None),
                (CURRENT_POLAR_ROLES, True, "parameter", "tunable")):
            if all(settable(n, causality, variability) for n in names):
                return polar, (ctypes.c_uint * 2)(*(self._variables[n].valueReference for n in names))
        return False, None

    @property
    def feels_current(self) -> bool:
        """Whether the FMU has variables that take an ocean current (see `set_current`)."""
        return self._current_vrs is not None

    def set_current(self, north: float, east: float) -> None:
        """The water's velocity over ground (m/s, NED) for the next steps: the FMU's current inputs, or
        its tunable current_speed and current_direction (set between steps, as FMI allows for tunable
        parameters). FmuError if it has neither, or refuses the value (out of its declared range)."""
        if self._current_vrs is None:
            raise FmuError(f"{self.model_identifier}: no variables take an ocean current (inputs "
                           "current_north, current_east or tunable current_speed, current_direction)")
        values = self._current_values
        if self._current_polar:
            values[0] = math.hypot(north, east)
            values[1] = math.atan2(east, north)
        else:
            values[0] = north
            values[1] = east
        status = self._set_real(self._component, self._current_vrs, self._c_two, values)
        if status > _FMI2_WARNING:
            raise self._error(f"setting the current ({north:g}, {east:g}) m/s north, east", status)

    def _output_arrays(self, names: Sequence[str]) -> tuple[Any, Any]:
        missing = [n for n in names if n not in self._variables]
        if missing:
            raise FmuError(f"{self.path} is not a vehicle FMU: it lacks the outputs {', '.join(missing)}")
        vrs = (ctypes.c_uint * len(names))(*(self._variables[n].valueReference for n in names))
        return vrs, (ctypes.c_double * len(names))()

    def _initialize(self) -> None:
        """Apply the parameters and run the FMU through initialization."""
        slave = self._slave
        for name, value in self._parameters.items():
            variable = self._variables[name]
            vr = (ctypes.c_uint * 1)(variable.valueReference)
            if variable.type == "Integer":
                status = self._set_integer(self._component, vr, 1, (ctypes.c_int * 1)(int(value)))
            else:
                value_array = (ctypes.c_double * 1)(float(value))
                status = self._set_real(self._component, vr, ctypes.c_size_t(1), value_array)
            if status > _FMI2_WARNING:
                raise self._error(f"setting {name} = {value!r}", status)
        for function, call in (
            ("fmi2SetupExperiment", lambda: slave.setupExperiment(startTime=self.start_time)),
            ("fmi2EnterInitializationMode", slave.enterInitializationMode),
            ("fmi2ExitInitializationMode", slave.exitInitializationMode),
        ):
            try:
                call()
            except Exception as exc:
                raise self._error(function, detail=str(exc)) from exc
        self._time = self.start_time

    # ------------------------------------------------------------------------------------------
    # Per-tick API

    @property
    def time(self) -> float:
        """Simulation time of the FMU (s)."""
        return self._time

    def set_inputs(self, *values: float) -> None:
        """Set the inputs, in ``input_names`` order; a NaN or infinite value raises FmuError."""
        buffer = self._input_values
        if len(values) != self._n_inputs:
            raise FmuError(f"set_inputs expects {self._n_inputs} values ({', '.join(self.input_names)})")
        buffer[:] = values
        status = self._set_real(self._component, self._input_vrs, self._c_n_inputs, buffer)
        if status > _FMI2_WARNING:
            raise self._error("fmi2SetReal", status)

    def step(self, dt: float) -> None:
        """Advance the FMU by ``dt`` seconds from its current time."""
        self._c_time.value = self._time
        self._c_dt.value = dt
        status = self._do_step(self._component, self._c_time, self._c_dt, self._c_false)
        if status > _FMI2_WARNING:
            raise self._error(f"fmi2DoStep(t={self._time}, dt={dt})", status)
        # The FMU computes its time the same way (t + dt), so both stay bit-identical.
        self._time += dt

    def _read(self, vrs: Any, count: Any, values: Any) -> list[float]:
        status = self._get_real(self._component, vrs, count, values)
        if status > _FMI2_WARNING:
            raise self._error("fmi2GetReal", status)
        out: list[float] = values[:]
        return out

    def pose(self) -> Pose:
        """The current NED pose."""
        x, y, z, phi, theta, psi = self._read(self._pose_vrs, self._c_six, self._pose_values)
        return Pose(self._time, x, y, z, psi, phi, theta)

    def velocity(self) -> BodyVelocity:
        """The current body-frame velocity."""
        return BodyVelocity(*self._read(self._velocity_vrs, self._c_six, self._velocity_values))

    def state_tuple(self) -> tuple[float, ...]:
        """All outputs at once: x y z phi theta psi, u v w p q r, rudder stern rpm (zeros if none).

        The per-tick fast path: one fmi2GetReal into a preallocated array and no objects built.
        """
        status = self._get_real(self._component, self._all_vrs, self._c_n_all, self._all_values)
        if status > _FMI2_WARNING:
            raise self._error("fmi2GetReal", status)
        # Slicing a ctypes array is done in C; unpacking it with * goes element by element.
        return tuple(self._all_values[:]) + self._missing_actuators

    # ------------------------------------------------------------------------------------------
    # Life cycle

    def close(self) -> None:
        """Free the FMU instance and delete its extracted files; safe to call twice."""
        slave, self._slave = self._slave, None
        if slave is not None and slave.component is not None:
            slave.fmi2FreeInstance(slave.component)
            slave.component = None
        if slave is not None:
            slave.freeLibrary()
        self._cleanup()

    def __enter__(self) -> FmuVehicle:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

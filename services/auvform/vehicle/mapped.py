"""Step any vehicle FMU (FMI 2.0 or 3.0; co-simulation, or model exchange) through its role mapping.

`MappedVehicle` offers what the agent needs of a vehicle (`set_inputs`, `step`, `state_tuple`,
`pose`), converting the autopilot commands into the FMU's variables, units and frame and its outputs
back into NED and SI units (`auvform.vehicle.mapping`). fmpy instantiates and initializes the FMU;
per tick, the values go through the FMU's set/get/step functions directly, with value-reference and
value arrays built once (as `auvform.vehicle.fmu_vehicle.FmuVehicle` does for the project's own FMI 2
FMUs, which also skips the conversions). A model exchange FMU is integrated by fmpy's CVode solver
(BDF, relative tolerance `ME_RELATIVE_TOLERANCE`, steps of at most the control period), restarted at
each control tick (the inputs jump there) and at the FMU's time, state and step events.
"""

from __future__ import annotations

import contextlib
import ctypes
import shutil
import threading
import weakref
from collections.abc import Mapping
from typing import Any

from auvform.errors import FmuError
from auvform.state import BodyVelocity, Pose
from auvform.vehicle.mapping import (
    ResolvedModel,
    commands_from_ned,
    current_in_frame,
    read_description,
    start_values,
    state_to_ned,
)
from auvform.vehicle.model_spec import INPUT_ROLES, OUTPUT_ROLES

_LOAD_LOCK = threading.Lock()  # fmpy changes the working directory while it loads a library
_NO_ACTUATORS = (0.0, 0.0, 0.0)
ME_RELATIVE_TOLERANCE = 1e-8
# fmi2Status / fmi3Status values (the same in both standards).
FMI_ERROR = 3
FMI_FATAL = 4


class _HeldInputs:
    """The solver's input hook: inputs are held over a control tick and set before it."""

    def apply(self, time: float, continuous: bool = True, discrete: bool = True,
              after_event: bool = False) -> None:
        """Nothing to do: `MappedVehicle.set_inputs` sets them."""


class MappedVehicle:
    """One instance of a mapped vehicle FMU.

    `initial` is the vehicle's initial NED state (x y z psi u, SI), written to the parameters the
    mapping names for it; `parameters` sets further FMU parameters by name, in the FMU's own units.
    """

    def __init__(self, model: ResolvedModel, parameters: Mapping[str, float] = {}, *,
                 initial: Mapping[str, float] | None = None, instance_name: str = "vehicle",
                 start_time: float = 0.0) -> None:
        from fmpy import extract
        from fmpy.simulation import instantiate_fmu

        self.model = model
        self.instance_name = instance_name
        self.start_time = float(start_time)
        self._time = self.start_time
        self._fmu: Any = None
        self._fmi3 = not model.fmi_version.startswith("2")
        self._me = model.interface == "ModelExchange"
        self._solver: Any = None
        self._next_event: float | None = None
        # What `close` may still call (the FMI state machine): fmiTerminate only once initialised and
        # before any call failed with an error; nothing at all after a fatal one.
        self._initialized = False
        self._worst_status = 0
        md = read_description(model.path, validate=model.builtin is None)
        self.model_description = md
        variables = {v.name: v for v in md.modelVariables}
        self._variables = variables
        with _LOAD_LOCK:
            unzip_dir = extract(str(model.path))
            self._cleanup = weakref.finalize(self, shutil.rmtree, unzip_dir, True)
            try:
                self._fmu = instantiate_fmu(unzip_dir, md, fmi_type=model.interface)
            except Exception as exc:
                self._cleanup()
                raise FmuError(f"{model.path.name} ({instance_name}): cannot instantiate: {exc}") from exc
        try:
            self._fmu.instanceName = instance_name
            self._start_values = (start_values(model, initial, parameters) if initial is not None
                                  else dict(parameters))
            self._input_roles = tuple(r for r in INPUT_ROLES if r in model.inputs)
            self._input_vrs = [variables[model.inputs[r]].valueReference for r in self._input_roles]
            self._input_scale = [model.scale[model.inputs[r]] for r in self._input_roles]
            self._output_roles = tuple(model.outputs)
            self._output_vrs = [variables[model.outputs[r]].valueReference for r in self._output_roles]
            self._output_scale = [model.scale[model.outputs[r]] for r in self._output_roles]
            self._current_roles = tuple(model.current)
            self._current_vrs = [variables[model.current[r]].valueReference for r in self._current_roles]
            self._current_scale = [model.scale[model.current[r]] for r in self._current_roles]
            self._bind()
            self._initialize()
        except BaseException:
            self.close()
            raise

    def _bind(self) -> None:
        """The per-tick C functions, raw, and their argument arrays (see FmuVehicle._bind_functions)."""
        from auvform.vehicle.fmu_vehicle import c_function

        dll, c_int = self._fmu.dll, ctypes.c_int
        prefix, real = ("fmi3", "Float64") if self._fmi3 else ("fmi2", "Real")
        self._c_set = c_function(dll, f"{prefix}Set{real}", c_int)
        self._c_get = c_function(dll, f"{prefix}Get{real}", c_int)
        self._c_step = None if self._me else c_function(dll, f"{prefix}DoStep", c_int)
        self._c_component = ctypes.c_void_p(self._fmu.component)
        n_in, n_out = len(self._input_vrs), len(self._output_vrs)
        self._c_in_vrs = (ctypes.c_uint * n_in)(*self._input_vrs)
        self._c_in = (ctypes.c_double * n_in)()
        self._c_n_in = ctypes.c_size_t(n_in)
        self._c_out_vrs = (ctypes.c_uint * n_out)(*self._output_vrs)
        self._c_out = (ctypes.c_double * n_out)()
        self._c_n_out = ctypes.c_size_t(n_out)
        self._c_cur_vrs = (ctypes.c_uint * len(self._current_vrs))(*self._current_vrs)
        self._c_cur = (ctypes.c_double * len(self._current_vrs))()
        self._c_n_cur = ctypes.c_size_t(len(self._current_vrs))
        self._c_time, self._c_dt = ctypes.c_double(), ctypes.c_double()
        # FMI 3 doStep's flags and last successful time; FMI 2 takes an fmi2Boolean (int).
        self._c_flags = [ctypes.c_bool() for _ in range(3)]
        self._c_last = ctypes.c_double()
        self._c_no_rollback = ctypes.c_bool(False) if self._fmi3 else ctypes.c_int(0)
        self._unscaled = all(s == 1.0 for s in self._output_scale)
        absent = len(self._output_roles)  # index of the 0.0 that ned_state appends
        self._ned_slots = None if self.model.frame != "NED" else [
            self._output_roles.index(r) if r in self._output_roles else absent for r in OUTPUT_ROLES]

    def _check(self, status: int, call: str) -> None:
        if status > 1:  # fmi2Warning / fmi3Warning = 1
            self._worst_status = max(self._worst_status, status)
            raise FmuError(f"{self.model.path.name} ({self.instance_name}): {call} failed with status "
                           f"{status}")

    def _set(self, name: str, value: float) -> None:
        variable = self._variables[name]
        fmu, vr = self._fmu, [variable.valueReference]
        if variable.type in ("Integer", "Int32"):
            (fmu.setInt32 if self._fmi3 else fmu.setInteger)(vr, [int(value)])
        elif variable.type == "Boolean":
            fmu.setBoolean(vr, [bool(value)])
        else:
            (fmu.setFloat64 if self._fmi3 else fmu.setReal)(vr, [float(value)])

    def _initialize(self) -> None:
        fmu = self._fmu
        try:
            if not self._fmi3:
                fmu.setupExperiment(startTime=self.start_time)
            for name, value in self._start_values.items():
                self._set(name, value)
            if self._fmi3:
                fmu.enterInitializationMode(startTime=self.start_time)
            else:
                fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            if self._me:
                self._discrete_update()
                fmu.enterContinuousTimeMode()
        except Exception as exc:
            self._note_failure(exc)
            raise FmuError(f"{self.model.path.name} ({self.instance_name}): initialization failed: {exc}") \
                from exc
        self._initialized = True
        self._time = self.start_time
        if self._me:
            self._start_solver()

    # ------------------------------------------------------------------------------------------
    # Model exchange

    def _discrete_update(self) -> None:
        """Event iteration (FMI 2 newDiscreteStates / FMI 3 updateDiscreteStates) until it settles."""
        update = self._fmu.updateDiscreteStates if self._fmi3 else self._fmu.newDiscreteStates
        needed, terminate = True, False
        while needed and not terminate:
            needed, terminate, _, _, defined, next_time = update()
        if terminate:
            raise FmuError(f"{self.model.path.name} ({self.instance_name}): the FMU asked to terminate "
                           f"at t = {self._time:g}")
        self._next_event = next_time if defined else None

    def _start_solver(self) -> None:
        from fmpy.sundials import CVodeSolver

        md, fmu = self.model_description, self._fmu
        self._solver = CVodeSolver(
            nx=md.numberOfContinuousStates, nz=md.numberOfEventIndicators,
            get_x=fmu.getContinuousStates, set_x=fmu.setContinuousStates,
            get_dx=fmu.getContinuousStateDerivatives if self._fmi3 else fmu.getDerivatives,
            get_z=fmu.getEventIndicators, get_nominals=fmu.getNominalsOfContinuousStates,
            set_time=fmu.setTime, input=_HeldInputs(), startTime=self._time, maxStep=1.0,
            relativeTolerance=ME_RELATIVE_TOLERANCE)

    def _integrate(self, dt: float) -> None:
        """Integrate a model exchange FMU over one control tick, handling its events."""
        fmu, solver = self._fmu, self._solver
        solver.reset(self._time)  # the inputs were just set: the right-hand side jumped
        end = self._time + dt
        time = self._time
        needs_completed = bool(getattr(self.model_description.modelExchange, "needsCompletedIntegratorStep",
                                       True))
        while end - time > 1e-12 * max(1.0, abs(end)):
            target = end
            if self._next_event is not None and time < self._next_event < end:
                target = self._next_event
            state_event, _, time = solver.step(time, target)
            fmu.setTime(time)
            step_event = terminate = False
            if needs_completed:
                step_event, terminate = fmu.completedIntegratorStep()
            if terminate:
                raise FmuError(f"{self.model.path.name} ({self.instance_name}): the FMU asked to terminate "
                               f"at t = {time:g}")
            time_event = (self._next_event is not None
                          and abs(time - self._next_event) <= 1e-12 * max(1.0, time))
            if state_event or step_event or time_event:
                fmu.enterEventMode()
                self._discrete_update()
                fmu.enterContinuousTimeMode()
                solver.reset(time)
        fmu.setTime(end)

    @property
    def time(self) -> float:
        """Simulation time of the FMU (s)."""
        return self._time

    def set_inputs(self, u_ref: float, r_ref: float, z_ref: float) -> None:
        """The autopilot commands: surge speed (m/s), yaw rate (rad/s, NED) and depth (m, down)."""
        in_frame = dict(zip(INPUT_ROLES, commands_from_ned(self.model.frame, u_ref, r_ref, z_ref),
                            strict=True))
        self._c_in[:] = [in_frame[r] / s for r, s in zip(self._input_roles, self._input_scale, strict=True)]
        if self._fmi3:
            status = self._c_set(self._c_component, self._c_in_vrs, self._c_n_in, self._c_in, self._c_n_in)
        else:
            status = self._c_set(self._c_component, self._c_in_vrs, self._c_n_in, self._c_in)
        if status > 1:
            self._check(status, f"setting the inputs ({', '.join(self.model.inputs.values())})")

    @property
    def feels_current(self) -> bool:
        """Whether the mapping has variables that take an ocean current (its `current` roles)."""
        return bool(self._current_roles)

    def set_current(self, north: float, east: float) -> None:
        """The water's velocity over ground (m/s, NED) for the next steps, through the current roles (in
        the FMU's units and frame); FmuError if the mapping has none or the FMU refuses the value."""
        if not self._current_roles:
            raise FmuError(f"{self.model.path.name} ({self.instance_name}): no variables take an ocean "
                           "current: map the roles current_north/current_east or current_speed/"
                           "current_direction (model.current)")
        in_frame = current_in_frame(self.model.frame, self.model.current, north, east)
        scaled = zip(self._current_roles, self._current_scale, strict=True)
        self._c_cur[:] = [in_frame[r] / s for r, s in scaled]
        component, vrs, n, values = self._c_component, self._c_cur_vrs, self._c_n_cur, self._c_cur
        if self._fmi3:
            status = self._c_set(component, vrs, n, values, n)
        else:
            status = self._c_set(component, vrs, n, values)
        if status > 1:
            self._check(status, f"setting the current ({', '.join(self.model.current.values())})")

    def step(self, dt: float) -> None:
        """Advance the FMU by `dt` seconds."""
        if self._me:
            try:
                self._integrate(dt)
            except FmuError:
                raise
            except Exception as exc:
                self._note_failure(exc)
                raise FmuError(f"{self.model.path.name} ({self.instance_name}): integrating from "
                               f"t = {self._time} over {dt} s failed: {exc}") from exc
        else:
            self._c_time.value, self._c_dt.value = self._time, dt
            assert self._c_step is not None  # co-simulation
            if self._fmi3:
                event, terminate, early = self._c_flags
                status = self._c_step(self._c_component, self._c_time, self._c_dt, self._c_no_rollback,
                                      ctypes.byref(event), ctypes.byref(terminate), ctypes.byref(early),
                                      ctypes.byref(self._c_last))
                if status <= 1 and terminate.value:
                    raise FmuError(f"{self.model.path.name} ({self.instance_name}): the FMU asked to "
                                   f"terminate at t = {self._time + dt:g}")
            else:
                status = self._c_step(self._c_component, self._c_time, self._c_dt, self._c_no_rollback)
            if status > 1:
                self._check(status, f"doStep(t={self._time}, dt={dt})")
        self._time += dt

    def _read_outputs(self) -> list[float]:
        """The mapped outputs in the order of `_output_roles`, in SI units and the FMU's frame."""
        n, out = self._c_n_out, self._c_out
        if self._fmi3:
            status = self._c_get(self._c_component, self._c_out_vrs, n, out, n)
        else:
            status = self._c_get(self._c_component, self._c_out_vrs, n, out)
        if status > 1:
            self._check(status, "reading the outputs")
        if self._unscaled:
            return out[:]
        return [v * s for v, s in zip(out[:], self._output_scale, strict=True)]

    def role_values(self) -> dict[str, float]:
        """The mapped outputs by role, in SI units and the FMU's frame."""
        return dict(zip(self._output_roles, self._read_outputs(), strict=True))

    def ned_state(self) -> tuple[float, ...]:
        """x y z phi theta psi u v w p q r in NED and SI units."""
        values = self._read_outputs()
        if self._ned_slots is not None:  # NED: each role straight into its slot, absent ones 0
            values.append(0.0)
            return tuple([values[i] for i in self._ned_slots])
        return state_to_ned(self.model.frame, dict(zip(self._output_roles, values, strict=True)))

    def state_tuple(self) -> tuple[float, ...]:
        """All outputs: x y z phi theta psi, u v w p q r (NED, SI), then zeros for rudder stern rpm."""
        return self.ned_state() + _NO_ACTUATORS

    def pose(self) -> Pose:
        """The current NED pose."""
        x, y, z, phi, theta, psi = self.ned_state()[:6]
        return Pose(self._time, x, y, z, psi, phi, theta)

    def velocity(self) -> BodyVelocity:
        """The current body-frame velocity (forward-right-down)."""
        return BodyVelocity(*self.ned_state()[6:])

    def get_state(self) -> Any:
        """An opaque FMU state (fmi2GetFMUstate / fmi3GetFMUState), for `set_state`."""
        try:
            return (self._fmu.getFMUState if self._fmi3 else self._fmu.getFMUstate)(), self._time
        except Exception as exc:
            self._note_failure(exc)
            raise

    def set_state(self, state: Any) -> None:
        """Restore a state returned by `get_state`."""
        handle, time = state
        try:
            (self._fmu.setFMUState if self._fmi3 else self._fmu.setFMUstate)(handle)
        except Exception as exc:
            self._note_failure(exc)
            raise
        self._time = time
        if self._me:
            self._solver.reset(time)

    def _note_failure(self, exc: Exception) -> None:
        """Remember how badly an FMI call through fmpy failed (its FMICallException's status); any
        other exception inside an FMI sequence leaves the instance in an unknown state: an error."""
        status = getattr(exc, "status", None)
        self._worst_status = max(self._worst_status, status if isinstance(status, int) and status > 1
                                 else FMI_ERROR)

    def close(self) -> None:
        """End and free the instance as far as its state allows, and delete its extracted files; safe
        to call twice.

        FMI 2 and 3 allow fmiTerminate only on an initialised instance, and after a call returned
        fmiError only fmiFreeInstance (or a reset); after fmiFatal no call at all, so the instance and
        its library are left to the process's end. A third-party FMU called out of its state may
        crash the process (PythonFMU's do).
        """
        fmu, self._fmu = self._fmu, None
        self._solver = None
        if fmu is not None and self._worst_status < FMI_FATAL:
            try:
                if self._initialized and self._worst_status < FMI_ERROR:
                    with contextlib.suppress(Exception):  # refusing to terminate does not stop the freeing
                        fmu.terminate()
                fmu.freeInstance()
            finally:
                fmu.freeLibrary()
        self._cleanup()

    def __enter__(self) -> MappedVehicle:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

"""The XML and the C variable tables agree, and the glue enforces causality, variability and ranges.

Driven through fmpy's own FMU2Slave (an FMI master independent of FmuVehicle), so these tests exercise
the glue the way any other tool would.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)


class Master:
    """One raw FMU instance plus the messages its logger received."""

    def __init__(self, path) -> None:
        from fmpy import calloc, free

        self.description = read_model_description(str(path))
        self.unzip_dir = extract(str(path))
        self.slave = FMU2Slave(guid=self.description.guid, unzipDirectory=self.unzip_dir,
                               modelIdentifier=self.description.coSimulation.modelIdentifier)
        self.messages: list[str] = []
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(
            lambda _env, _name, _status, _cat, message: self.messages.append(message.decode()))
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.slave.instantiate(callbacks=self.callbacks)
        self.variables = {v.name: v for v in self.description.modelVariables}

    def rejects(self, call, *args) -> str:
        """Run a call that must fail; return the logged message and reset the instance."""
        self.messages.clear()
        with pytest.raises(FMICallException):
            call(*args)
        self.slave.reset()
        assert self.messages, "an error must come with a message"
        return self.messages[-1]

    def initialize(self) -> None:
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()


@pytest.fixture(params=["Remus100", "Unicycle"])
def master(request, fmu_dir) -> Iterator[Master]:
    m = Master(fmu_dir / f"{request.param}.fmu")
    yield m
    m.slave.freeInstance()


def test_start_values_and_value_references(master):
    vrs = [v.valueReference for v in master.description.modelVariables]
    assert len(set(vrs)) == len(vrs)
    for v in master.description.modelVariables:
        if v.causality in ("parameter", "input") and v.type == "Real":
            assert master.slave.getReal([v.valueReference]) == [float(v.start)], v.name
        elif v.type == "Integer":
            assert master.slave.getInteger([v.valueReference]) == [int(v.start)], v.name


def test_every_parameter_range_is_enforced_under_its_own_name(master):
    checked = 0
    for v in master.description.modelVariables:
        if v.causality != "parameter":
            continue
        setter = master.slave.setInteger if v.type == "Integer" else master.slave.setReal
        cast = int if v.type == "Integer" else float
        low, high = cast(v.min), cast(v.max)
        span = max(1, abs(high - low)) if v.type == "Integer" else max(1e-6, abs(high - low) * 1e-3)
        for bad in (low - span, high + span):
            message = master.rejects(setter, [v.valueReference], [bad])
            assert message.startswith(f"fmi2Set{v.type}: {v.name} = "), message
            assert "is out of range" in message
        setter([v.valueReference], [cast(v.start)])
        checked += 1
    assert checked >= 13  # Unicycle has 13 parameters, Remus100 more


def test_outputs_cannot_be_set_and_inputs_must_be_finite(master):
    x, u_ref = master.variables["x"], master.variables["u_ref"]
    assert master.rejects(master.slave.setReal, [x.valueReference], [1.0]) == (
        "fmi2SetReal: x is an output and cannot be set")
    assert master.rejects(master.slave.setReal, [u_ref.valueReference], [math.nan]) == (
        "fmi2SetReal: u_ref must be finite (got nan)")
    message = master.rejects(master.slave.getReal, [10_000])
    assert message == "fmi2GetReal: 10000 is not a value reference of a Real variable"


def test_fixed_parameters_are_frozen_after_initialization(master):
    master.initialize()
    h = master.variables["h_internal"]
    message = master.rejects(master.slave.setReal, [h.valueReference], [0.01])
    assert message == (
        "fmi2SetReal: h_internal is a fixed parameter and can only be set before the end of initialization"
    )


def test_wrong_calling_sequence_is_reported(master):
    message = master.rejects(master.slave.doStep, 0.0, 0.1)
    assert message == "fmi2DoStep is not allowed in the instantiated state"
    master.initialize()
    message = master.rejects(master.slave.doStep, 5.0, 0.1)
    assert message.startswith("fmi2DoStep: communication point 5 does not match the FMU time 0")


def test_tunable_current_can_change_during_the_run(fmu_dir):
    master = Master(fmu_dir / "Remus100.fmu")
    try:
        master.initialize()
        speed, direction = master.variables["current_speed"], master.variables["current_direction"]
        master.slave.setReal([speed.valueReference, direction.valueReference], [0.4, math.pi / 2])
        for k in range(600):
            master.slave.doStep(k * 0.1, 0.1)
        y = master.variables["y"]
        assert master.slave.getReal([y.valueReference])[0] > 15.0  # carried east at about 0.4 m/s
        mass = master.variables["mass"]
        assert mass.causality == "calculatedParameter"
        assert master.slave.getReal([mass.valueReference])[0] == pytest.approx(
            4.0 / 3.0 * math.pi * 1026.0 * 0.8 * 0.095**2)
    finally:
        master.slave.freeInstance()

"""Vehicle-test fixtures: both FMUs built once per session, vehicle factories and a small flight loop."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import fmpy
import pytest
from fmpy.fmi2 import FMU2Slave

from auvform.state import BodyVelocity, Pose
from auvform.vehicle import FmuVehicle, build_fmus

OUTPUTS = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")


class Actuators(NamedTuple):
    """Actual actuator states of a vehicle (fins in rad, propeller in rpm); zeros for kinematic models."""

    rudder: float
    stern: float
    rpm: float


@dataclass(frozen=True)
class Sample:
    """One recorded communication point of a flight."""

    t: float
    pose: Pose
    velocity: BodyVelocity
    actuators: Actuators


@pytest.fixture(scope="session")
def built_fmus(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """Both FMUs, built once for the session into a private directory (what build_fmus returned)."""
    return build_fmus(tmp_path_factory.mktemp("vehicle-fmus"))


@pytest.fixture(scope="session")
def fmu_dir(built_fmus: list[Path]) -> Path:
    return built_fmus[0].parent


@pytest.fixture(scope="session")
def remus_fmu(fmu_dir: Path) -> Path:
    return fmu_dir / "Remus100.fmu"


@pytest.fixture(scope="session")
def unicycle_fmu(fmu_dir: Path) -> Path:
    return fmu_dir / "Unicycle.fmu"


VehicleFactory = Callable[..., FmuVehicle]


def _factory(path: Path) -> Iterator[VehicleFactory]:
    opened: list[FmuVehicle] = []

    def make(input_names: Sequence[str] = ("u_ref", "r_ref", "z_ref"), **parameters: float) -> FmuVehicle:
        vehicle = FmuVehicle(path, parameters, input_names=input_names)
        opened.append(vehicle)
        return vehicle

    yield make
    for vehicle in opened:
        vehicle.close()


@pytest.fixture
def remus(remus_fmu: Path) -> Iterator[VehicleFactory]:
    """Open Remus100 instances, e.g. ``remus(("rudder_cmd", "stern_cmd", "rpm_cmd"), control_mode=0)``."""
    yield from _factory(remus_fmu)


@pytest.fixture
def unicycle(unicycle_fmu: Path) -> Iterator[VehicleFactory]:
    """Open Unicycle instances with the given parameters; closed after the test."""
    yield from _factory(unicycle_fmu)


def fly(
    vehicle: FmuVehicle,
    inputs: Callable[[float], Sequence[float]] | Sequence[float],
    duration: float,
    dt: float = 0.1,
) -> list[Sample]:
    """Step ``vehicle`` for ``duration`` s, setting ``inputs`` (constant, or a function of t) each step."""
    samples = []
    for _ in range(round(duration / dt)):
        values = inputs(vehicle.time) if callable(inputs) else inputs
        vehicle.set_inputs(*values)
        vehicle.step(dt)
        samples.append(Sample(vehicle.time, vehicle.pose(), vehicle.velocity(), actuators_of(vehicle)))
    return samples


def actuators_of(vehicle: FmuVehicle) -> Actuators:
    """The actuator outputs, the end of the per-tick state (all zero for an FMU without actuators)."""
    return Actuators(*vehicle.state_tuple()[12:15])


@pytest.fixture(scope="session")
def actuators() -> Callable[[FmuVehicle], Actuators]:
    """`actuators_of`, as a fixture."""
    return actuators_of


class RawFmu:
    """A vehicle FMU driven through fmpy's own FMI 2 calls, for what the FMU itself does (saving,
    restoring and serializing its state, reset) that the simulator's wrapper does not use."""

    def __init__(self, path: Path, tmp: Path, **parameters: float) -> None:
        md = fmpy.read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(path), str(tmp)),
                               modelIdentifier=md.coSimulation.modelIdentifier, instanceName="raw")
        self.slave.instantiate()
        self.parameters = parameters
        self.initialize()

    def initialize(self) -> None:
        for name, value in self.parameters.items():
            self.slave.setReal([self.vr[name]], [value])
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()
        self.t = 0.0

    def outputs(self) -> tuple[float, ...]:
        return tuple(self.slave.getReal([self.vr[n] for n in OUTPUTS]))

    def fly(self, inputs: Sequence[float], duration: float, dt: float = 0.1) -> list[tuple[float, ...]]:
        """(u_ref, r_ref, z_ref) held for `duration`; the outputs after each step."""
        out = []
        for _ in range(round(duration / dt)):
            self.slave.setReal([self.vr[n] for n in ("u_ref", "r_ref", "z_ref")], list(inputs))
            self.slave.doStep(self.t, dt)
            self.t += dt
            out.append(self.outputs())
        return out

    def save(self) -> bytes:
        state = self.slave.getFMUState()
        data = bytes(self.slave.serializeFMUState(state))
        self.slave.freeFMUState(state)
        return data

    def restore(self, data: bytes) -> None:
        state = self.slave.deserializeFMUState(data)
        self.slave.setFMUState(state)
        self.slave.freeFMUState(state)
        self.t = self.slave.getRealStatus(2)  # fmi2LastSuccessfulTime


@pytest.fixture
def raw_fmu(tmp_path: Path) -> Iterator[Callable[..., RawFmu]]:
    """Open RawFmu instances of an FMU file with the given Real parameters; freed after the test."""
    opened: list[RawFmu] = []

    def make(path: Path, **parameters: float) -> RawFmu:
        fmu = RawFmu(path, tmp_path / f"raw{len(opened)}", **parameters)
        opened.append(fmu)
        return fmu

    yield make
    for fmu in opened:
        fmu.slave.freeInstance()


@pytest.fixture(scope="session")
def simulate() -> Callable[..., list[Sample]]:
    """The ``fly`` loop, as a fixture (test modules cannot import each other)."""
    return fly

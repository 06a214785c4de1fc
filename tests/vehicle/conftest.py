"""Vehicle-test fixtures: both FMUs built once per session, vehicle factories and a small flight loop."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import pytest

from auvform.state import Actuators, BodyVelocity, Pose
from auvform.vehicle import FmuVehicle, build_fmus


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
        samples.append(Sample(vehicle.time, vehicle.pose(), vehicle.velocity(), vehicle.actuators()))
    return samples


@pytest.fixture(scope="session")
def simulate() -> Callable[..., list[Sample]]:
    """The ``fly`` loop, as a fixture (test modules cannot import each other)."""
    return fly

"""Vehicles in a current move over ground with their water velocity plus the current: the REMUS 100
(its tunable current parameters, set between steps), the Unicycle (its current inputs), FMI 3 builds
and a third-party FMU through the mapping's current roles."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from auvform.config.schema import ModelMapping
from auvform.errors import ConfigError, FmuError
from auvform.vehicle import FmuVehicle, fmu_path
from auvform.vehicle.mapped import MappedVehicle
from auvform.vehicle.mapping import resolve_model

DT = 0.1


def _over_ground_velocity(vehicle, u_ref: float, seconds: float, settle_s: float) -> tuple[float, float]:
    """Mean (north, east) velocity over ground over `seconds` after `settle_s`, holding u_ref, r_ref 0."""
    for _ in range(round(settle_s / DT)):
        vehicle.set_inputs(u_ref, 0.0, 5.0)
        vehicle.step(DT)
    start = vehicle.pose()
    for _ in range(round(seconds / DT)):
        vehicle.set_inputs(u_ref, 0.0, 5.0)
        vehicle.step(DT)
    end = vehicle.pose()
    return (end.x - start.x) / seconds, (end.y - start.y) / seconds


@pytest.mark.parametrize("fmi", [2, 3])
def test_a_remus100_at_zero_commanded_speed_drifts_with_a_uniform_current(fmi: int) -> None:
    direction = math.radians(60.0)
    north, east = 0.3 * math.cos(direction), 0.3 * math.sin(direction)
    if fmi == 2:
        vehicle = FmuVehicle(fmu_path("Remus100"), {"z0": 5.0, "psi0": 0.3})
    else:
        model = resolve_model(ModelMapping(builtin="Remus100", fmi=3))
        assert model.current == {"current_speed": "current_speed", "current_direction": "current_direction"}
        vehicle = MappedVehicle(model, initial={"x": 0.0, "y": 0.0, "z": 5.0, "psi": 0.3, "u": 0.0})
    with vehicle:
        vehicle.set_current(north, east)
        vn, ve = _over_ground_velocity(vehicle, 0.0, seconds=100.0, settle_s=200.0)
    assert math.hypot(vn, ve) == pytest.approx(0.3, abs=1e-3)
    assert math.atan2(ve, vn) == pytest.approx(direction, abs=1e-2)


def test_a_cruising_remus100_moves_with_its_water_velocity_plus_the_current() -> None:
    with FmuVehicle(fmu_path("Remus100"), {"z0": 5.0, "u0": 1.5}) as still:
        vn0, ve0 = _over_ground_velocity(still, 1.5, seconds=60.0, settle_s=60.0)
    with FmuVehicle(fmu_path("Remus100"), {"z0": 5.0, "u0": 1.5}) as carried:
        carried.set_current(0.0, 0.3)  # a beam current from port, towards east
        vn, ve = _over_ground_velocity(carried, 1.5, seconds=60.0, settle_s=60.0)
    assert vn == pytest.approx(vn0, abs=0.02)  # heading held: still 1.5 m/s along north through the water
    assert ve - ve0 == pytest.approx(0.3, abs=0.01)


def test_the_unicycle_is_carried_exactly_by_its_current_inputs() -> None:
    with FmuVehicle(fmu_path("Unicycle"), {"u0": 1.0, "psi0": 0.0}) as v:
        for _ in range(100):
            v.set_current(-0.2, 0.25)
            v.set_inputs(1.0, 0.0, 0.0)
            v.step(DT)
        p = v.pose()
    assert p.x == pytest.approx(10.0 * (1.0 - 0.2), abs=1e-9)
    assert p.y == pytest.approx(10.0 * 0.25, abs=1e-9)


def test_a_zero_current_steps_the_unicycle_and_remus100_bit_for_bit_as_still_water() -> None:
    for model in ("Unicycle", "Remus100"):
        tracks = []
        for set_zero in (False, True):
            with FmuVehicle(fmu_path(model), {"u0": 1.0, "z0": 2.0}) as v:
                track = []
                for k in range(300):
                    if set_zero:
                        v.set_current(0.0, 0.0)
                    v.set_inputs(1.2, 0.05 if k > 100 else 0.0, 3.0)
                    v.step(DT)
                    track.append(v.state_tuple())
                tracks.append(track)
        assert tracks[0] == tracks[1], model


@pytest.mark.parametrize(("model", "current", "variable"), [
    ("Unicycle", (6.0, 0.0), "current_north"),
    ("Remus100", (0.0, 3.5), "current_speed"),
    ("Unicycle", (math.nan, 0.0), "current_north"),
])
def test_a_current_out_of_the_fmus_range_is_refused_with_its_variable(model, current, variable) -> None:
    with FmuVehicle(fmu_path(model)) as v, pytest.raises(FmuError, match=variable):
        v.set_current(*current)


@pytest.fixture(scope="module")
def drift_fmu(byo_fmu) -> Path:
    return byo_fmu("DriftAuv")


def _drift_mapping(fmu: Path, **current: str) -> ModelMapping:
    direction_unit = {"water_towards_deg": "deg"} if "current_direction" in current else {}
    return ModelMapping(fmu=str(fmu), inputs={"u_ref": "speed_set", "r_ref": "turn_set", "z_ref": "up_set"},
                        outputs={"x": "east", "y": "north", "z": "up", "psi": "yaw_deg", "u": "speed"},
                        initial={"x": "east0", "y": "north0", "z": "up0", "psi": "yaw0", "u": "speed0"},
                        current=current, units={"turn_set": "deg/s", "yaw_deg": "deg", "yaw0": "deg",
                                                **direction_unit}, frame="ENU")


def test_a_third_party_fmu_feels_the_current_through_its_roles_in_its_units_and_frame(drift_fmu) -> None:
    model = resolve_model(_drift_mapping(drift_fmu, current_speed="water_speed",
                                         current_direction="water_towards_deg"))
    with MappedVehicle(model, initial={"x": 0.0, "y": 0.0, "z": 5.0, "psi": 0.0, "u": 0.0}) as v:
        assert v.feels_current
        v.set_current(0.1, 0.2)  # NED: 0.1 m/s north, 0.2 m/s east
        for _ in range(50):
            v.set_inputs(0.0, 0.0, 5.0)
            v.step(DT)
        p = v.pose()
    assert (p.x, p.y) == pytest.approx((0.5, 1.0), abs=1e-9)


def test_current_roles_must_be_inputs_or_tunable_parameters_and_come_in_pairs(drift_fmu) -> None:
    with pytest.raises(ConfigError) as exc:
        resolve_model(_drift_mapping(drift_fmu, current_speed="east", current_direction="water_towards_deg"))
    assert exc.value.field == "model.current.current_speed" and "input or tunable" in exc.value.detail
    with pytest.raises(ConfigError) as exc:
        resolve_model(_drift_mapping(drift_fmu, current_speed="water_speed"))
    assert exc.value.field == "model.current.current_direction"
    unmapped = resolve_model(_drift_mapping(drift_fmu))
    assert unmapped.current == {}
    with MappedVehicle(unmapped) as v:
        assert not v.feels_current
        with pytest.raises(FmuError, match="no variables take an ocean current"):
            v.set_current(0.1, 0.0)

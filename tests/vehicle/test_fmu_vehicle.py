"""FmuVehicle: loading, parameters, error reporting, the per-tick API, state handling, life cycle."""

from __future__ import annotations

import math
import tempfile
import zipfile

import fmpy
import pytest
from fmpy.validation import validate_fmu

from auvform.errors import FmuError
from auvform.vehicle import FmuVehicle


@pytest.mark.parametrize("model", ["Remus100", "Unicycle"])
def test_fmus_validate_cleanly(fmu_dir, model):
    assert validate_fmu(str(fmu_dir / f"{model}.fmu")) == []


@pytest.mark.parametrize("model", ["Remus100", "Unicycle"])
def test_fmus_run_under_fmpy_simulate(fmu_dir, model):
    result = fmpy.simulate_fmu(str(fmu_dir / f"{model}.fmu"), stop_time=20.0, output_interval=0.5,
                               start_values={"u0": 1.5, "u_ref": 1.5, "z_ref": 1.0}, output=["x", "z", "u"])
    assert result["time"][-1] == pytest.approx(20.0)
    assert result["u"][-1] == pytest.approx(1.5, rel=0.01)
    assert result["x"][-1] == pytest.approx(30.0, rel=0.01)
    assert result["z"][-1] == pytest.approx(1.0, abs=0.1)


def test_missing_file(tmp_path):
    with pytest.raises(FmuError, match=r"FMU not found: .*nothing\.fmu"):
        FmuVehicle(tmp_path / "nothing.fmu")


def test_archive_that_is_not_a_zip(tmp_path):
    path = tmp_path / "broken.fmu"
    path.write_bytes(b"this is not a zip archive")
    with pytest.raises(FmuError, match=r"broken\.fmu is not an FMU: it is not a zip archive"):
        FmuVehicle(path)


def test_zip_without_model_description(tmp_path):
    path = tmp_path / "empty.fmu"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("binaries/linux64/x.so", b"")
    with pytest.raises(FmuError, match=r"empty\.fmu is not an FMU: the archive has no modelDescription\.xml"):
        FmuVehicle(path)


def test_unknown_parameter_is_named_with_the_valid_ones(remus_fmu):
    with pytest.raises(FmuError, match=r"unknown parameter 'h_step'; valid parameters: .*h_internal"):
        FmuVehicle(remus_fmu, {"h_step": 0.01})
    with pytest.raises(FmuError, match="unknown parameter 'x'"):  # an output, not a parameter
        FmuVehicle(remus_fmu, {"x": 1.0})


def test_unknown_input_name(unicycle_fmu):
    inputs = "current_east, current_north, r_ref, u_ref, z_ref"
    with pytest.raises(FmuError, match=f"'rpm_cmd' is not a Real input; inputs: {inputs}"):
        FmuVehicle(unicycle_fmu, input_names=("rpm_cmd",))


@pytest.mark.parametrize(
    ("parameters", "message"),
    [
        ({"h_internal": -0.01}, r"h_internal = -0\.01 is out of range \[0\.0001, 0\.05\]"),
        ({"control_mode": 7}, r"control_mode = 7 is out of range \[0, 1\]"),
        ({"control_mode": 0.5}, r"parameter 'control_mode' is an Integer"),
        ({"rho": math.nan}, r"rho must be finite \(got nan\)"),
        ({"u0": 2.9}, r"u0 = 2\.9 m/s needs 17\d\d rpm in trim, more than rpm_max = 1525"),
        ({"h_internal": 0.05, "T_fin": 0.06}, r"h_internal \(0\.05 s\) must not exceed half of T_fin"),
        ({"length": 0.3}, r"length \(0\.3 m\) must be at least twice the diameter"),
    ],
)
def test_bad_parameters_are_reported(remus_fmu, parameters, message):
    with pytest.raises(FmuError, match=message):
        FmuVehicle(remus_fmu, parameters)


def test_nan_input_fails_with_the_fmu_message_and_reset_recovers(remus, remus_fmu, raw_fmu):
    vehicle = remus(u0=1.0)
    with pytest.raises(FmuError, match=r"fmi2SetReal: r_ref must be finite \(got nan\)"):
        vehicle.set_inputs(1.0, math.nan, 0.0)
    # fmi2Error leaves the instance in the error state until it is reset or restored.
    with pytest.raises(FmuError, match="fmi2DoStep is not allowed in the error state"):
        vehicle.step(0.1)
    fmu = raw_fmu(remus_fmu, u0=1.0)
    with pytest.raises(Exception, match="fmi2SetReal"):
        fmu.fly((1.0, math.nan, 0.0), 0.1)
    fmu.slave.reset()
    fmu.initialize()
    assert fmu.fly((1.0, 0.0, 0.0), 0.1)[-1][6] == pytest.approx(1.0, rel=1e-3)


def test_infinite_input_and_bad_step_size(unicycle):
    with pytest.raises(FmuError, match=r"u_ref must be finite \(got inf\)"):
        unicycle().set_inputs(math.inf, 0.0, 0.0)
    with pytest.raises(FmuError, match=r"communication step size must be finite and >= 0 \(got -0\.1\)"):
        unicycle().step(-0.1)
    with pytest.raises(FmuError, match=r"set_inputs expects 3 values"):
        unicycle().set_inputs(1.0, 2.0)


def test_actuator_inputs_and_outputs(remus, simulate, actuators):
    vehicle = remus(("rpm_cmd", "rudder_cmd"), control_mode=0)
    simulate(vehicle, (1200.0, 0.1), 5.0)
    act = actuators(vehicle)
    assert act.rpm == pytest.approx(1200.0 * (1.0 - math.exp(-5.0)), rel=1e-3)
    assert act.rudder == pytest.approx(0.1, rel=1e-6)
    assert act.stern == 0.0


def test_state_tuple_matches_the_typed_readers(remus, unicycle, simulate, remus_fmu, raw_fmu):
    for vehicle in (remus(u0=1.0), unicycle(u0=1.0)):
        simulate(vehicle, (1.3, 0.05, 1.0), 3.0)
        pose, vel = vehicle.pose(), vehicle.velocity()
        expected = (pose.x, pose.y, pose.z, pose.phi, pose.theta, pose.psi,
                    vel.u, vel.v, vel.w, vel.p, vel.q, vel.r)
        assert vehicle.state_tuple()[:12] == expected
    assert unicycle().state_tuple()[12:] == (0.0, 0.0, 0.0)  # no actuators
    # The actuators, read through fmpy from an FMU flown the same way.
    vehicle, fmu = remus(u0=1.0), raw_fmu(remus_fmu, u0=1.0)
    simulate(vehicle, (1.3, 0.05, 1.0), 3.0)
    fmu.fly((1.3, 0.05, 1.0), 3.0)
    actuators = tuple(fmu.slave.getReal([fmu.vr[n] for n in ("rudder", "stern", "rpm")]))
    assert vehicle.state_tuple()[12:] == actuators


def test_time_follows_start_time_and_steps(unicycle_fmu):
    with FmuVehicle(unicycle_fmu, start_time=100.0) as vehicle:
        assert vehicle.time == 100.0
        for _ in range(10):
            vehicle.step(0.1)
        assert vehicle.time == pytest.approx(101.0)
        assert vehicle.pose().t == vehicle.time


def test_the_fmus_refuse_a_foreign_serialized_state(remus_fmu, unicycle_fmu, raw_fmu):
    remus = raw_fmu(remus_fmu)
    state = remus.save()
    for fmu, data in ((remus, state[:-8]), (remus, bytes(len(state))), (raw_fmu(unicycle_fmu), state)):
        with pytest.raises(Exception, match="fmi2DeSerializeFMUstate"):
            fmu.restore(data)


def test_close_removes_the_extracted_files_and_is_idempotent(unicycle_fmu, tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # where fmpy extracts the archive
    with FmuVehicle(unicycle_fmu) as vehicle:
        assert len(list(tmp_path.iterdir())) == 1
        vehicle.step(0.1)
    assert list(tmp_path.iterdir()) == []
    vehicle.close()


def test_instances_are_independent(unicycle, simulate):
    a, b = unicycle(u0=1.0), unicycle(u0=2.0)
    simulate(a, (1.0, 0.1, 0.0), 5.0)
    simulate(b, (2.0, -0.1, 0.0), 5.0)
    assert a.velocity().u == 1.0 and b.velocity().u == 2.0
    assert a.pose().y > 0.0 > b.pose().y

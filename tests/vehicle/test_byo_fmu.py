"""Bring your own vehicle FMU: mappings checked against the FMU, FMI 3 builds, and `auvsim check-fmu`.

The third-party FMU is built here with PythonFMU, an exporter independent of this project, from
tests/data/byo/KinAuv.py: its own variable names, degrees and ENU.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest
from fmpy.validation import validate_fmu

from auvform.config.loader import load_mission
from auvform.config.schema import ModelMapping
from auvform.errors import ConfigError
from auvform.onboard import factory
from auvform.vehicle.fmu_build import build_fmus, fmi3_model_description
from auvform.vehicle.mapped import MappedVehicle
from auvform.vehicle.mapping import resolve_model

DATA = Path(__file__).parents[1] / "data" / "byo"

# The mapping as a vehicle's `model:` block of a mission (see `_mission`).
KIN_MAPPING = "\n" + textwrap.indent((DATA / "KinAuv.model.yaml").read_text(), " " * 6)


@pytest.fixture(scope="session")
def kin_fmu(byo_fmu) -> Path:
    return byo_fmu("KinAuv")


def _build_me_fmu(name: str, out: Path) -> Path:
    """tests/data/byo/<name>: a hand-written model exchange FMU (FMI 2 or 3), compiled here."""
    import fmpy

    from auvform.vehicle.fmu_build import compiler, fmi_headers_dir

    source = DATA / name
    fmi3 = 'fmiVersion="3.0"' in (source / "modelDescription.xml").read_text()
    library = out / f"{name}{fmpy.sharedLibraryExtension}"
    subprocess.run([*compiler(), "-std=c99", "-O2", "-fPIC", "-shared", f"-I{fmi_headers_dir()}",
                    str(source / f"{name}.c"), "-o", str(library), "-lm"], check=True, timeout=120)
    path = out / f"{name}.fmu"
    with zipfile.ZipFile(path, "w") as archive:
        archive.write(source / "modelDescription.xml", "modelDescription.xml")
        platform = fmpy.platform_tuple if fmi3 else fmpy.platform
        archive.write(library, f"binaries/{platform}/{library.name}")
    return path


@pytest.fixture(scope="session", params=["MeVehicle", "MeVehicle3"])
def me_fmu(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The same kinematic vehicle as an FMI 2.0 and an FMI 3.0 model exchange FMU."""
    return _build_me_fmu(request.param, tmp_path_factory.mktemp(request.param))


@pytest.fixture(scope="session")
def anchored_fmu(byo_fmu) -> Path:
    return byo_fmu("Anchored")


def _mission(kin_fmu: Path, model_yaml: str = KIN_MAPPING, parameters: str = "") -> Path:
    text = f"""
name: byo
timing: {{duration_s: 10}}
vehicles:
  - id: leader
    role: leader
    model:{model_yaml}
    initial: {{x: 3, y: 4, z: 5, psi: pi/2, u: 1.0}}
{parameters}
leader_trajectory: {{type: line, heading: pi/2, speed: 1.0, depth: 5}}
"""
    path = kin_fmu.parent.parent / "mission.yaml"
    path.write_text(text)
    return path


def test_a_mapping_loads_with_the_fmu_beside_the_mission_and_converts_frames_and_units(kin_fmu):
    mission = load_mission(_mission(kin_fmu))
    spec = mission.leader
    assert isinstance(spec.model, ModelMapping) and Path(spec.model.fmu).is_absolute()
    limits = factory.vehicle_limits(spec)
    assert (limits.u_max, limits.r_max, limits.u_cruise) == (2.0, 0.17, 1.0)
    vehicle = factory.make_vehicle(spec)
    try:
        # NED (3, 4, 5) heading east is ENU (4, 3, -5) with yaw 0 deg.
        raw = vehicle.role_values()
        assert (raw["x"], raw["y"], raw["z"], raw["psi"]) == pytest.approx((4.0, 3.0, -5.0, 0.0))
        x, y, z, _, _, psi = vehicle.state_tuple()[:6]
        assert (x, y, z, psi) == pytest.approx((3.0, 4.0, 5.0, math.pi / 2))
        for _ in range(10):  # turn to starboard (NED r > 0) at 0.1 rad/s for 1 s
            vehicle.set_inputs(1.0, 0.1, 5.0)
            vehicle.step(0.1)
        assert vehicle.pose().psi == pytest.approx(math.pi / 2 + 0.1)
        assert vehicle.pose().z == pytest.approx(5.0)
    finally:
        vehicle.close()


@pytest.mark.parametrize(("mapping", "field", "text"), [
    ("\n      fmu: models/missing.fmu", "model.fmu", "no FMU at"),
    ("\n      fmu: mission.yaml", "model.fmu", "not an FMU"),
    (KIN_MAPPING.replace("u_ref: speed_set", "u_ref: speed_sp"), "model.inputs.u_ref", "'speed_sp'"),
    (KIN_MAPPING.replace("u_ref: speed_set", "u_ref: speed"), "model.inputs.u_ref", "causality output"),
    (KIN_MAPPING.replace("x: east,", "x: east0,"), "model.outputs.x", "causality parameter"),
    (KIN_MAPPING.replace("psi: yaw_deg,", ""), "model.outputs.psi", "is required"),
    (KIN_MAPPING.replace("z: up0,", "z: up,"), "model.initial.z", "causality output"),
    (KIN_MAPPING.replace("yaw0: deg", "yaw0: m"), "model.units.yaw0", "does not suit role psi"),
    (KIN_MAPPING.replace("yaw0: deg", "heading: deg"), "model.units.heading", "not a variable"),
    (KIN_MAPPING.replace("yaw0: deg", "yaw0: grad"), "model.units.yaw0", "must be one of"),
    (KIN_MAPPING.replace("u_ref: speed_set", "surge: speed_set"), "model.inputs.surge", "unknown role"),
    (KIN_MAPPING.replace("frame: ENU", "frame: NWU"), "model.frame", "must be one of"),
    (KIN_MAPPING.replace("limits: {u_min: 0.0, u_max: 2.0, r_max: 0.17}", "limits: {u_max: 2.0}"),
     "model.limits.r_max", "plan_r_max or r_max"),
])
def test_each_mapping_error_names_the_field_and_the_variable(kin_fmu, mapping, field, text):
    path = _mission(kin_fmu, mapping)
    with pytest.raises(ConfigError) as err:
        factory.vehicle_limits(load_mission(path).leader)
    assert err.value.field == f"vehicles[leader].{field}"
    assert text in err.value.detail


def test_unknown_parameters_are_refused_at_load(kin_fmu):
    path = _mission(kin_fmu, parameters="    parameters: {speed_mx: 3}")
    with pytest.raises(ConfigError, match=r"parameters.speed_mx: KinAuv.fmu has no parameter 'speed_mx'"):
        load_mission(path)


def test_validate_exits_2_naming_the_variable(kin_fmu):
    path = _mission(kin_fmu, KIN_MAPPING.replace("u: speed}", "u: surge}"))
    result = subprocess.run([sys.executable, "-m", "auvform.cli", "validate", str(path)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert "vehicles[leader].model.outputs.u" in result.stderr and "'surge'" in result.stderr
    assert "Traceback" not in result.stderr


def test_fmi3_builds_of_both_models_pass_fmpy_validation_and_step_like_fmi2(tmp_path):
    fmi2 = build_fmus(tmp_path, fmi=2)
    fmi3 = build_fmus(tmp_path, fmi=3)
    assert [p.name for p in fmi3] == ["Remus100-fmi3.fmu", "Unicycle-fmi3.fmu"]
    for path in (*fmi2, *fmi3):
        assert validate_fmu(str(path)) == [], path
    for p2, p3 in zip(fmi2, fmi3, strict=True):
        tracks = []
        for path in (p2, p3):
            model = resolve_model(ModelMapping(fmu=str(path)))
            with MappedVehicle(model, {"u0": 1.0}, instance_name="t") as vehicle:
                track = []
                for k in range(300):
                    vehicle.set_inputs(1.2, 0.05 if k > 100 else 0.0, 3.0)
                    vehicle.step(0.1)
                    track.append(vehicle.state_tuple())
                tracks.append(track)
        assert tracks[0] == tracks[1], p3.name


def test_the_fmi3_description_keeps_value_references_and_adds_time():
    xml = (Path(__file__).parents[2] / "fmus" / "Unicycle" / "modelDescription.xml").read_bytes()
    out = fmi3_model_description(xml).decode()
    assert 'fmiVersion="3.0"' in out and 'causality="independent"' in out
    assert '<Output valueReference="8" dependencies="14"' in out  # w depends on z_ref, by value reference


def _check(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "auvform.cli", "check-fmu", *args], capture_output=True,
                          text=True, timeout=300)


def test_check_fmu_passes_a_good_third_party_fmu_with_its_mission_mapping(kin_fmu):
    result = _check(str(kin_fmu), "--mission", str(_mission(kin_fmu)), "--vehicle", "leader", "--json")
    assert result.returncode == 0, result.stdout + result.stderr
    report = json.loads(result.stdout)
    assert report["can_fly"]
    by_check = {f["check"]: f for f in report["findings"]}
    assert by_check["determinism"]["level"] == "ok"
    assert "reached 1.000 m/s" in by_check["speed probe"]["message"]
    assert by_check["depth probe"]["level"] == "ok"
    assert "steady yaw rate 0.0850 rad/s" in by_check["turn probe"]["message"]  # half of r_max


def test_check_fmu_warns_about_a_heading_in_degrees_declared_as_radians(kin_fmu):
    flags = ["--frame", "ENU", "--input", "u_ref=speed_set", "--input", "r_ref=turn_set",
             "--input", "z_ref=up_set", "--output", "x=east", "--output", "y=north", "--output", "z=up",
             "--output", "psi=yaw_deg", "--output", "u=speed", "--yaw-rate", "0.1"]
    result = _check(str(kin_fmu), *flags)
    assert result.returncode == 0, result.stdout  # a warning: it can fly, but probably not as meant
    assert "WARN units: yaw_deg (psi) reaches 12, beyond 2 pi: is it in degrees?" in result.stdout


def test_check_fmu_fails_a_vehicle_that_does_not_move(anchored_fmu):
    result = _check(str(anchored_fmu))
    assert result.returncode == 1
    assert "FAIL speed probe" in result.stdout and "does not move" in result.stdout
    assert result.stdout.strip().endswith("cannot fly")


def test_check_fmu_fails_a_file_that_is_not_an_fmu(tmp_path):
    path = tmp_path / "vehicle.fmu"
    path.write_text("not a zip")
    result = _check(str(path))
    assert result.returncode == 1
    assert result.stdout.splitlines()[0] == f"FAIL archive: {path} is not an FMU (not a zip archive)"


def test_builtin_models_take_their_limits_from_the_fmu_parameters(tmp_path):
    mission = load_mission(Path(__file__).parents[2] / "mission" / "formation_change_acoustic.yaml")
    remus = mission.leader
    limits = factory.vehicle_limits(remus)
    assert (limits.u_min, limits.u_max, limits.r_max, limits.u_cruise) == (0.5, 2.4, 0.09, 1.5)
    slow = dataclasses.replace(remus, parameters={"r_max": 0.03})
    assert factory.vehicle_limits(slow).r_max == 0.03  # the mission's r_max reaches the planner too


def test_a_model_exchange_fmu_is_integrated_by_fmpys_solver(me_fmu):
    assert validate_fmu(str(me_fmu)) == []
    model = resolve_model(ModelMapping(fmu=str(me_fmu)))
    assert model.interface == "ModelExchange"
    with MappedVehicle(model, {"u0": 1.0}, initial=None, instance_name="me") as vehicle:
        rate = 0.1
        for _ in range(100):  # a circle of radius 10 m at 1 m/s, from the origin heading north
            vehicle.set_inputs(1.0, rate, 0.0)
            vehicle.step(0.1)
        x, y, _, _, _, psi = vehicle.state_tuple()[:6]
    t = 10.0
    assert psi == pytest.approx(rate * t, abs=1e-9)
    # CVode at a relative tolerance of 1e-8, restarted every tick: a few 1e-5 m after 10 m of arc.
    assert (x, y) == pytest.approx((math.sin(rate * t) / rate, (1 - math.cos(rate * t)) / rate), abs=5e-5)


def test_check_fmu_passes_a_model_exchange_fmu(me_fmu):
    result = _check(str(me_fmu))
    assert result.returncode == 0, result.stdout
    assert "model exchange" in result.stdout and "steady yaw rate 0.0500 rad/s" in result.stdout


def test_a_model_exchange_fmu_has_one_variable_per_value_reference_and_reads_back_its_parameters(me_fmu):
    import fmpy
    from fmpy.fmi2 import FMU2Model
    from fmpy.fmi3 import FMU3Model

    description = fmpy.read_model_description(str(me_fmu))
    refs = [v.valueReference for v in description.modelVariables]
    assert len(refs) == len(set(refs))
    parameters = {v.valueReference: float(v.start) for v in description.modelVariables
                  if v.causality == "parameter"}
    unzipped = fmpy.extract(str(me_fmu))
    kind = FMU3Model if description.fmiVersion.startswith("3") else FMU2Model
    fmu = kind(guid=description.guid if kind is FMU2Model else description.instantiationToken,
               unzipDirectory=unzipped, modelIdentifier=description.modelExchange.modelIdentifier,
               instanceName="readback")
    fmu.instantiate()
    try:
        get = fmu.getReal if kind is FMU2Model else fmu.getFloat64
        assert get(list(parameters)) == list(parameters.values())
    finally:
        fmu.freeInstance()


@pytest.mark.parametrize("frame", ["NED", "ENU"])
def test_frame_conversions_round_trip(frame):
    from auvform.vehicle.mapping import commands_from_ned, initial_from_ned, state_to_ned

    start = initial_from_ned(frame, 3.0, -4.0, 5.0, 2.5, 1.2)
    ned = state_to_ned(frame, start)
    assert ned[:6] == pytest.approx((3.0, -4.0, 5.0, 0.0, 0.0, 2.5))
    assert ned[6] == 1.2
    u, r, z = commands_from_ned(frame, 1.0, 0.1, 7.0)
    assert (u, abs(r), abs(z)) == (1.0, 0.1, 7.0) and (r < 0) == (z < 0) == (frame == "ENU")


def test_a_builtin_fmi2_mapping_takes_the_fast_path_and_limits_from_the_mission(tmp_path):
    from auvform.vehicle import FmuVehicle

    path = tmp_path / "m.yaml"
    path.write_text("""
name: builtin
vehicles:
  - id: leader
    role: leader
    model: {builtin: Unicycle, limits: {u_max: 2.0, turn_radius_min: 10.0}}
leader_trajectory: {type: line}
""")
    spec = load_mission(path).leader
    vehicle = factory.make_vehicle(spec)
    try:
        assert isinstance(vehicle, FmuVehicle)
    finally:
        vehicle.close()
    limits = factory.vehicle_limits(spec)
    assert (limits.u_min, limits.u_max, limits.u_cruise) == (0.0, 2.0, 1.0)  # u_min from the FMU
    assert limits.r_max == pytest.approx(0.1)  # 1 m/s cruise on a 10 m radius, below the FMU's 1 rad/s


def test_check_fmu_without_a_mission_probes_at_the_fmus_cruise_speed_and_half_its_yaw_cap(remus_fmu):
    # Remus100 declares plan_u_cruise 1.5 m/s and plan_r_max 0.09 rad/s (README, planner limits).
    result = _check(str(remus_fmu), "--json")
    assert result.returncode == 0, result.stdout + result.stderr
    by_check = {f["check"]: f for f in json.loads(result.stdout)["findings"]}
    assert by_check["speed probe"]["message"].startswith("u_ref 1.5 m/s: reached 1.500 m/s")
    assert by_check["turn probe"]["message"].startswith("r_ref 0.045 rad/s: steady yaw rate 0.0450 rad/s")


@pytest.fixture
def fmi_calls(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """The end-of-life FMI calls (terminate, freeInstance) made on FMI 2 co-simulation FMUs, in order."""
    from fmpy.fmi2 import FMU2Slave

    calls: list[str] = []
    for name in ("terminate", "freeInstance"):
        original = getattr(FMU2Slave, name)

        def spy(self, *args, _original=original, _name=name):
            calls.append(_name)
            return _original(self, *args)

        monkeypatch.setattr(FMU2Slave, name, spy)
    return calls


def test_a_healthy_instance_is_terminated_then_freed(byo_fmu, fmi_calls):
    model = resolve_model(ModelMapping(fmu=str(byo_fmu("Failing"))))
    with MappedVehicle(model, instance_name="ok") as vehicle:
        vehicle.set_inputs(1.0, 0.0, 0.0)
        vehicle.step(0.1)
    assert fmi_calls == ["terminate", "freeInstance"]


@pytest.mark.parametrize(("fail_at", "failure", "calls"), [
    (0.25, "doStep.*status 2", ["terminate", "freeInstance"]),  # fmi2Discard: stepFailed, may terminate
    (-1.0, "status 4 \\(fatal\\)", []),  # fmi2Fatal: no FMI call may follow, not even a free
], ids=["discard-in-doStep", "fatal-in-initialisation"])
def test_an_instance_whose_call_failed_gets_only_the_calls_its_state_allows(byo_fmu, fmi_calls, fail_at,
                                                                            failure, calls):
    """PythonFMU returns fmi2Discard where its do_step returns False and fmi2Fatal where its
    initialisation raises; an instance called out of its state may crash the process."""
    from auvform.errors import FmuError

    model = resolve_model(ModelMapping(fmu=str(byo_fmu("Failing"))))
    with (pytest.raises(FmuError, match=failure),
          MappedVehicle(model, {"fail_at": fail_at}, instance_name="failing") as vehicle):
        for _ in range(10):
            vehicle.set_inputs(1.0, 0.0, 0.0)
            vehicle.step(0.1)
    assert fmi_calls == calls


def test_failed_initialisations_leave_the_process_alive(byo_fmu):
    """Freeing PythonFMU instances after their fmi2Fatal corrupted the process: 20 such instances
    crashed it every time (the rare -11 of a run whose vehicle fails at initialisation). The script
    ends as the processes that load FMUs do (`cli.entry`): without the interpreter's teardown, in
    which PythonFMU's code aborts now and then on its own."""
    script = textwrap.dedent(f"""
        import os

        from auvform.config.schema import ModelMapping
        from auvform.errors import FmuError
        from auvform.vehicle.mapped import MappedVehicle
        from auvform.vehicle.mapping import resolve_model

        model = resolve_model(ModelMapping(fmu={str(byo_fmu("Failing"))!r}))
        for i in range(50):
            try:
                MappedVehicle(model, {{"fail_at": -1.0}}, instance_name=f"failing{{i}}")
            except FmuError:
                pass
        print("alive", flush=True)
        os._exit(0)
    """)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert (result.returncode, result.stdout.strip()) == (0, "alive"), result.stderr[-2000:]


@pytest.mark.parametrize("dt", ["0", "-1", "nan"])
def test_check_fmu_refuses_a_control_period_that_is_not_positive(unicycle_fmu, dt):
    result = _check(str(unicycle_fmu), "--dt", dt)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr and result.stdout == ""
    assert result.stderr.splitlines()[-1] == (f"auvsim check-fmu: error: argument --dt: must be a finite "
                                              f"number > 0 (got {dt!r})")


def test_check_fmu_of_a_folder_says_it_is_one(tmp_path):
    result = _check(str(tmp_path))
    assert result.returncode == 2
    message = f"auvsim check-fmu: error: FILE.fmu: {tmp_path} is a folder, not an FMU"
    assert result.stderr.splitlines() == [message]


@pytest.mark.parametrize(("args", "message"), [
    (("--speed", "0"), "argument --speed: must be a finite number > 0 (got '0')"),
    (("--yaw-rate", "0"), "argument --yaw-rate: must be a finite number other than 0 (got '0')"),
    (("--input", "garbage"), "--input: expected ROLE=VARIABLE, got 'garbage'"),
])
def test_check_fmu_refuses_probes_it_would_replace_and_malformed_roles(unicycle_fmu, args, message):
    # A zero speed or yaw rate was silently replaced by the default probe's; a malformed role exited 1.
    result = _check(str(unicycle_fmu), *args)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr and result.stdout == ""
    assert result.stderr.splitlines()[-1] == f"auvsim check-fmu: error: {message}"


def test_check_fmu_takes_a_right_turn_probe(unicycle_fmu):
    result = _check(str(unicycle_fmu), "--yaw-rate", "-0.05")
    assert result.returncode == 0, result.stderr
    assert "r_ref -0.05 rad/s" in result.stdout

"""One start-up check (`onboard.factory.vehicle_start`): `auvsim validate`, `auvsim run` (both
transports, before any process starts) and the agent refuse the same vehicle with the same message.

The vehicle is a bring-your-own FMU (PythonFMU's KinAuv, tests/data/byo) that has no planner-limit
parameters, in a mission that gives no `model.limits`: only the vehicle's own start-up can tell.
"""

from __future__ import annotations

import math
import textwrap
import time
from pathlib import Path

import pytest

from auvform.config.loader import load_mission
from auvform.errors import ConfigError
from auvform.onboard import factory
from auvform.onboard.agent import Agent

DATA = Path(__file__).parents[1] / "data" / "byo"
# The KinAuv mapping without its `limits:` line: the FMU has no plan_u_max / u_max parameter.
MAPPING = "".join(line for line in (DATA / "KinAuv.model.yaml").read_text().splitlines(keepends=True)
                  if not line.startswith("limits:"))
KIN = "\n" + textwrap.indent(MAPPING, " " * 6)
MESSAGE = ("vehicles[skim].model.limits.u_max: the FMU has no parameter plan_u_max or u_max: "
           "give the limit in the mission")

MISSION = f"""
name: no-limits
seed: 1
timing: {{duration_s: 20, control_dt_s: 0.1}}
vehicles:
  - id: leader
    role: leader
    model: Remus100
    initial: {{x: 0, y: 0, z: 5, psi: 0, u: 1.0}}
  - id: skim
    role: follower
    model:{KIN}
    leader: leader
    initial: {{x: -2, y: 5, z: 5, psi: 0, u: 1.0}}
    formation: {{l_d: 4, alpha_d: pi/2}}
leader_trajectory: {{type: line, start: [0, 0], heading: 0, speed: 1.0, depth: 5}}
channel: perfect
"""


@pytest.fixture
def no_limits(byo_fmu, mission_file) -> Path:
    """The mission, in a folder of this test's own (its path marks the test's processes)."""
    return mission_file(MISSION, models=byo_fmu("KinAuv").parent)


def test_validate_refuses_the_vehicle_naming_model_limits(no_limits: Path, auvsim) -> None:
    res = auvsim("validate", str(no_limits))
    assert res.returncode == 2, res.stdout + res.stderr
    assert res.stderr.strip() == f"auvsim validate: error: {no_limits}: {MESSAGE}"
    assert "ok" not in res.stdout


def test_the_same_mission_with_the_limits_given_validates(no_limits: Path, auvsim) -> None:
    res = auvsim("validate", str(no_limits), "--set", "vehicles.1.model.limits.u_max=2",
                 "--set", "vehicles.1.model.limits.r_max=0.17")
    assert res.returncode == 0, res.stderr
    assert ": ok (2 vehicles" in res.stdout


@pytest.mark.parametrize("transport", ["zenoh", "inproc"])
def test_run_refuses_it_before_starting_any_process(transport: str, no_limits: Path, tmp_path: Path,
                                                    auvsim, processes_with) -> None:
    out = tmp_path / "run"
    started = time.monotonic()
    res = auvsim("run", str(no_limits), "--out", str(out), "--quiet", "--transport", transport, timeout=60)
    elapsed = time.monotonic() - started
    assert res.returncode == 2, res.stderr
    assert res.stderr.strip() == f"auvsim run: error: {no_limits}: {MESSAGE}"
    assert elapsed < 15.0
    assert not out.exists()  # nothing written
    assert processes_with(str(no_limits)) == []


def test_the_agent_makes_the_same_check(no_limits: Path) -> None:
    # The agent process calls vehicle_start before it opens a session; Agent() without one calls it too.
    mission = load_mission(no_limits)
    with pytest.raises(ConfigError) as raised:
        factory.vehicle_start(mission, "skim")
    assert str(raised.value) == MESSAGE
    with pytest.raises(ConfigError) as raised:
        Agent(mission, "skim", vehicle=None)  # fails before it looks at the vehicle
    assert str(raised.value) == MESSAGE


def test_an_agent_flies_the_pieces_vehicle_start_built(missions_dir: Path) -> None:
    mission = load_mission(missions_dir / "formation_change_acoustic.yaml")
    start = factory.vehicle_start(mission, "f1")
    vehicle = factory.make_vehicle(start.spec)
    try:
        agent = Agent(mission, "f1", vehicle, start=start)
        assert agent.controller is start.controller and agent.guidance is None
        assert start.limits is not None and start.limits.u_max > 0
        leader = factory.vehicle_start(mission, "leader")
        assert leader.controller is None and leader.guidance is not None
    finally:
        vehicle.close()


@pytest.mark.parametrize("model", ["Unicycle", "Remus100"])
def test_an_unknown_parameter_of_a_built_in_model_names_the_vehicle(model: str, missions_dir: Path) -> None:
    # `parameters:` is a field of the vehicle, beside `model:`: the message says whose it is.
    mission = load_mission(missions_dir / "formation_change.yaml",
                           [f"vehicles.f1.model={model}", "vehicles.f1.parameters.foo=1"])
    with pytest.raises(ConfigError) as raised:
        factory.check_vehicles(mission)
    assert raised.value.field == "vehicles[f1].parameters.foo"
    assert f"{model}-" in raised.value.detail and "has no parameter 'foo'" in raised.value.detail


def test_validate_names_every_vehicle_that_cannot_start(missions_dir: Path, auvsim) -> None:
    mission = missions_dir / "formation_change.yaml"
    overrides = ["vehicles.f1.parameters.foo=1", "vehicles.f3.parameters.bar=1"]
    res = auvsim("validate", str(mission), *(a for o in overrides for a in ("--set", o)))
    assert res.returncode == 2, res.stdout + res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 2, lines
    assert "vehicles[f1].parameters.foo: " in lines[0] and "vehicles[f3].parameters.bar: " in lines[1]
    with pytest.raises(ConfigError) as raised:  # `run` and the agents stop at the first
        factory.check_vehicles(load_mission(mission, overrides))
    assert raised.value.field == "vehicles[f1].parameters.foo"


@pytest.mark.parametrize(("trajectory", "field", "message"), [
    ("{type: blended, segments: [{type: line, length: 10}, {type: line, length: 0}]}",
     "leader_trajectory.segments[1].length", "must be a positive finite length in metres (got 0.0)"),
    ("{type: blended, segments: [{type: curve, radius: 0, angle: 1}]}",
     "leader_trajectory.segments[0].radius", "must be a positive finite radius in metres (got 0.0)"),
    ("{type: waypoints, waypoints: [[0, 0], [0, 0]]}",
     "leader_trajectory.waypoints[1]", "repeats the previous waypoint (got (0.0, 0.0))"),
    ("{type: quintic, points: [{t: 0, x: 0, y: 0, vx: 1, vy: 0}, {t: 10, x: 1, y: 1, vx: 1, vy: 0}, "
     "{t: 5, x: 2, y: 2, vx: 1, vy: 0}]}",
     "leader_trajectory.points[2].t", "times must increase (got 5.0 after 10.0)"),
])
def test_a_leader_trajectory_that_cannot_be_flown_names_its_full_field(missions_dir: Path, trajectory: str,
                                                                        field: str, message: str) -> None:
    mission = load_mission(missions_dir / "paper" / "straight_1m.yaml", [f"leader_trajectory={trajectory}"])
    with pytest.raises(ConfigError) as info:
        factory.check_vehicles(mission)
    assert (info.value.field, info.value.detail) == (field, message)


@pytest.mark.parametrize(("overrides", "field", "message"), [
    (["vehicles.f1.initial.x=1e8"], "vehicles[f1].initial.x",
     "x0 = 1e+08 is outside the range the Unicycle FMU declares for it, [-1e+07, 1e+07]"),
    (["vehicles.f1.model=Remus100", "vehicles.f1.initial.u=3.5"], "vehicles[f1].initial.u",
     "u0 = 3.5 is outside the range the Remus100 FMU declares for it, [0, 3]"),
    (["vehicles.f2.parameters.tau_r=0"], "vehicles[f2].parameters.tau_r",
     "tau_r = 0 is outside the range the Unicycle FMU declares for it, [0.001, 100]"),
])
def test_a_start_value_outside_the_fmus_range_names_its_field(missions_dir: Path, overrides: list[str],
                                                               field: str, message: str) -> None:
    # The FMU refuses it too, but only once the run has started and its log is open.
    mission = load_mission(missions_dir / "formation_change.yaml", overrides)
    with pytest.raises(ConfigError) as info:
        factory.check_vehicles(mission)
    assert (info.value.field, info.value.detail) == (field, message)


def test_a_mapped_fmus_start_ranges_apply_in_its_own_frame_and_units() -> None:
    import dataclasses as dc

    from auvform.vehicle.fmu_build import fmu_path
    from auvform.vehicle.mapping import ResolvedModel, check_start_values

    # The Unicycle read as an ENU vehicle whose heading is in degrees: north (x) goes to its y0, and
    # a heading of 0.2 rad (11.5 degrees) is 90 - 11.5 = 78.5 "degrees", outside its +-2 pi.
    enu = ResolvedModel(path=fmu_path("Unicycle"), fmi_version="2.0", interface="CoSimulation",
                        model_identifier="Unicycle", inputs={}, outputs={},
                        initial={"x": "x0", "y": "y0", "z": "z0", "psi": "psi0", "u": "u0"},
                        scale={"x0": 1.0, "y0": 1.0, "z0": 1.0, "psi0": math.pi / 180, "u0": 1.0},
                        frame="ENU")
    start = {"x": 2e7, "y": 0.0, "z": 0.0, "psi": 0.2, "u": 1.0}
    with pytest.raises(ConfigError, match=r"^v\.initial\.x: y0 = 2e\+07 is outside the range Unicycle"):
        check_start_values(enu, start, {}, "v")
    with pytest.raises(ConfigError, match=r"^v\.initial\.psi: psi0 = 78\.5\d* is outside"):
        check_start_values(enu, {**start, "x": 0.0}, {}, "v")
    z_up = dc.replace(enu, scale={**enu.scale, "psi0": 1.0})
    with pytest.raises(ConfigError, match=r"^v\.initial\.z: z0 = -1 is outside the range"):
        check_start_values(z_up, {**start, "x": 0.0, "z": 1.0, "psi": 1.5}, {}, "v")

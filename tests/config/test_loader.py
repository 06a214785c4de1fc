"""The mission loader: typed objects, defaults, overrides, and errors that name the field."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from auvform.config.loader import (
    Problem,
    apply_overrides,
    load_mission,
    load_mission_data,
    mission_from_data,
    mission_problems,
    parse_angle,
    validate,
)
from auvform.errors import ConfigError

# Every shipped mission file (study files, which list sweeps over a mission, are tested with the studies).
MISSIONS = sorted(p for p in (Path(__file__).parents[2] / "mission").rglob("*.yaml")
                  if "sweeps" not in (yaml.safe_load(p.read_text()) or {}))


def _raw() -> dict:
    return yaml.safe_load((Path(__file__).parents[2] / "mission" / "formation_change.yaml").read_text())


@pytest.mark.parametrize("path", MISSIONS, ids=lambda p: p.stem)
def test_every_shipped_mission_loads(path: Path) -> None:
    mission = load_mission(path)
    assert mission.leader.role == "leader"
    assert all(f.formation is not None for f in mission.followers)


def test_angles_accept_radians_pi_expressions_and_degrees() -> None:
    assert parse_angle(0.5, "a") == 0.5
    assert parse_angle("pi/2", "a") == pytest.approx(math.pi / 2)
    assert parse_angle("-3*pi/4", "a") == pytest.approx(-3 * math.pi / 4)
    assert parse_angle("90deg", "a") == pytest.approx(math.pi / 2)
    with pytest.raises(ConfigError, match="expected an angle"):
        parse_angle("north", "a")


@pytest.mark.parametrize("text", ["1e400deg", "nandeg", "-infdeg", math.inf, math.nan, "inf"])
def test_an_angle_that_is_not_finite_is_refused_by_name(text: object) -> None:
    with pytest.raises(ConfigError, match=r"^a: expected a finite angle, got "):
        parse_angle(text, "a")


def test_defaults_are_filled_in() -> None:
    m = mission_from_data(_raw())
    f1 = m.vehicle("f1")
    assert f1.controller.kind == "lalpha" and f1.controller.kv == 1.0 and f1.controller.kw == 10.0
    assert f1.estimator.kind == "paper"
    assert m.timing.mode == "lockstep"
    assert f1.formation.alpha_d == pytest.approx(math.pi / 2)


def test_overrides_by_path_and_by_vehicle_id() -> None:
    m = mission_from_data(_raw(), ["vehicles.f1.formation.l_d=3", "timing.duration_s=250",
                                   "channel.loss.model=bernoulli", "channel.loss.p=0.1"])
    assert m.vehicle("f1").formation.l_d == 3.0
    assert m.timing.duration_s == 250.0
    assert m.channel.loss.p == pytest.approx(0.1)


def test_override_does_not_touch_the_input() -> None:
    raw = _raw()
    apply_overrides(raw, ["timing.duration_s=10"])
    assert raw["timing"]["duration_s"] == 300


def test_seed_argument_overrides_the_file() -> None:
    assert mission_from_data(_raw(), seed=99).seed == 99


@pytest.mark.parametrize(
    ("override", "field", "message"),
    [
        ("vehicles.f1.formation.l_d=-2", "vehicles[f1].formation.l_d", "must be > 0"),
        ("vehicles.f1.controller.kw=.nan", "vehicles[f1].controller.kw", "finite"),
        ("vehicles.f1.leader=nobody", "vehicles[f1].leader", "no vehicle 'nobody'"),
        ("vehicles.f2.model=Submarine", "vehicles[f2].model", "must be one of"),
        ("timing.duration_s=abc", "timing.duration_s", "expected a number"),
        ("channel.loss.p=1.5", "channel.loss.p", "p"),
        ("vehicles.f1.colour=red", "vehicles[f1].colour", "unknown field"),
        ("timing.duration_s=250.05", "timing.duration_s", "whole number of control steps"),
        ("timing.duration_s=150", "inflection_points[1].at.t", "after the end of the mission"),
        ("timing.control_dt_s=0.0005", "timing.control_dt_s", "whole number of milliseconds"),
        ("timing.place_check_s=0", "timing.place_check_s", "must be > 0"),
        ("recording.flush_s=-1", "recording.flush_s", "must be >= 0"),
        ("seed=-1", "seed", "must be an integer >= 0 (got -1)"),
        ("vehicles.f1.controller={kind: desai, desai_d: 0}", "vehicles[f1].controller.desai_d",
         "must be > 0"),
        ("vehicles.f3.id=f\u00e9", "vehicles[f\u00e9].id", "letters, digits"),  # the log's ids are ASCII
    ],
)
def test_bad_values_name_the_field(override: str, field: str, message: str) -> None:
    with pytest.raises(ConfigError) as info:
        mission_from_data(_raw(), [override], source="m.yaml")
    assert info.value.field == field
    assert message in str(info.value)
    assert str(info.value).startswith("m.yaml: ")


def test_cycle_in_leader_chain_is_rejected() -> None:
    with pytest.raises(ConfigError, match="cycle"):
        mission_from_data(_raw(), ["vehicles.f1.leader=f2", "vehicles.f2.leader=f1"])


def test_a_cycle_that_a_fallback_leader_would_make_is_rejected() -> None:
    # f1 follows f2; f2 falls back to f1 when the leader is lost: the two would follow each other.
    with pytest.raises(ConfigError) as info:
        mission_from_data(_raw(), ["vehicles.f1.leader=f2", "vehicles.f2.fallback_leader=f1"])
    assert info.value.field == "vehicles[f2].fallback_leader"
    assert "leader chain has a cycle: f1 -> f2 -> f1" in info.value.detail
    # f2 falling back to f1, which follows the leader: no cycle.
    mission_from_data(_raw(), ["vehicles.f2.fallback_leader=f1"])


def test_an_override_path_with_an_empty_part_is_refused() -> None:
    for text in ("timing..duration_s=1", ".timing.duration_s=1", "timing.=1"):
        with pytest.raises(ConfigError, match="empty part in the path"):
            mission_from_data(_raw(), [text])
    with pytest.raises(ConfigError, match="empty path"):
        mission_from_data(_raw(), ["=1"])


def test_numbers_in_exponent_notation_are_numbers() -> None:
    # YAML 1.1 (PyYAML) reads 1e-3 and 4e0 as strings: a float needs a dot there, which people omit.
    m = mission_from_data(_raw(), ["channel.preset=fsk_600", "channel.loss.model=bernoulli",
                                   "channel.loss.p=1e-3", "channel.tdma.cycle_s=8e0",
                                   "vehicles.f1.formation.l_d=4E0", "timing.duration_s=+2.5e2"])
    assert (m.channel.loss.p, m.vehicle("f1").formation.l_d, m.timing.duration_s) == (0.001, 4.0, 250.0)
    assert m.channel.tdma is not None and m.channel.tdma.slot_s == 2.0
    with pytest.raises(ConfigError, match=r"formation\.l_d: must be a finite number \(got '1e999'\)"):
        mission_from_data(_raw(), ["vehicles.f1.formation.l_d=1e999"])
    with pytest.raises(ConfigError, match="expected a number, got '4'"):  # a quoted number stays text
        mission_from_data(_raw(), ["vehicles.f1.formation.l_d='4'"])


def test_a_negative_seed_argument_is_rejected_as_the_file_s_would_be() -> None:
    with pytest.raises(ConfigError, match=r"seed: must be an integer >= 0 \(got -5\)"):
        mission_from_data(_raw(), seed=-5)


def test_a_leader_cycle_made_by_an_inflection_point_is_rejected() -> None:
    raw = _raw()
    raw["inflection_points"].append({"at": {"t": 250}, "leaders": {"f1": "f2", "f2": "f1"}})
    with pytest.raises(ConfigError) as info:
        mission_from_data(raw)
    assert info.value.field == "inflection_points[2].leaders"
    assert "leader chain has a cycle: f1 -> f2 -> f1" in info.value.detail
    # In effect from the time it fires: a change listed first but firing later is checked after the others.
    raw = _raw()
    raw["inflection_points"][:0] = [{"at": {"t": 80}, "leaders": {"f1": "f2"}},
                                    {"at": {"t": 50}, "leaders": {"f2": "f1"}}]
    with pytest.raises(ConfigError) as info:
        mission_from_data(raw)
    assert info.value.field == "inflection_points[0].leaders"
    # A shape puts every follower back behind the fleet's leader: no cycle across it.
    raw = _raw()
    raw["inflection_points"][:0] = [{"at": {"t": 50}, "leaders": {"f1": "f2"}}]
    raw["inflection_points"].append({"at": {"t": 250}, "leaders": {"f2": "f1"}})
    assert len(mission_from_data(raw).inflection_points) == 4


def test_yaml_syntax_error_names_the_line(tmp_path: Path) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text("name: x\nvehicles: [\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: line \d+"):
        load_mission(p)


def test_missing_file_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read mission file"):
        load_mission(tmp_path / "nope.yaml")


def test_exactly_one_leader() -> None:
    with pytest.raises(ConfigError, match="vehicles: exactly one vehicle must have role leader"):
        mission_from_data(_raw(), ["vehicles.leader.role=follower", "vehicles.leader.leader=f1",
                                   "vehicles.leader.formation.l_d=2", "vehicles.leader.formation.alpha_d=0"])


def test_star_override_reaches_every_vehicle_the_leader_too() -> None:
    m = mission_from_data(_raw(), ["vehicles.*.navigation.kind=dead_reckoning",
                                   "vehicles.*.navigation.heading_bias_sigma=2deg"])
    assert len(m.vehicles) == 4
    assert [v.navigation.heading_bias_sigma for v in m.vehicles] == [pytest.approx(math.radians(2))] * 4


def test_role_selector_reaches_the_vehicles_of_one_role() -> None:
    m = mission_from_data(_raw(), ["vehicles.role=follower.estimator.kind=hold",
                                   "vehicles.role=follower.navigation.kind=dead_reckoning",
                                   "vehicles.role=leader.guidance=los"])
    assert {f.estimator.kind for f in m.followers} == {"hold"} and len(m.followers) == 3
    assert {f.navigation.kind for f in m.followers} == {"dead_reckoning"}
    assert m.leader.navigation.kind == "perfect" and m.leader.estimator.kind == "paper"
    assert m.leader.guidance == "los" and {f.guidance for f in m.followers} == {"ideal"}
    with pytest.raises(ConfigError, match=r"--set vehicles.role=boss: no list item with role boss"):
        mission_from_data(_raw(), ["vehicles.role=boss.estimator.kind=hold"])
    with pytest.raises(ConfigError, match=r"--set timing.role=x: role=x selects items of a list"):
        mission_from_data(_raw(), ["timing.role=x.duration_s=1"])


@pytest.mark.parametrize(("override", "message"), [
    ("vehicles.*.estimator.kind=hold", "--set vehicles.*.estimator.kind: vehicles[leader] is the leader, "
     "which has no estimator: select the followers with vehicles.role=follower.estimator.kind"),
    ("vehicles.*.controller={kv: 2}", "--set vehicles.*.controller: vehicles[leader] is the leader, "
     "which has no controller: select the followers with vehicles.role=follower.controller"),
    ("vehicles.*.guidance=los", "--set vehicles.*.guidance: vehicles[f1] is a follower, "
     "which has no guidance: select the leader with vehicles.role=leader.guidance"),
])
def test_star_setting_a_field_of_one_role_names_the_vehicle_and_the_role_selector(override: str,
                                                                                    message: str) -> None:
    with pytest.raises(ConfigError) as exc:
        mission_from_data(_raw(), [override])
    assert str(exc.value) == f"<mission>: {message}"


def test_a_field_of_the_other_role_in_the_file_is_an_error() -> None:
    raw = _raw()
    raw["vehicles"][0]["estimator"] = {"kind": "hold"}
    raw["vehicles"][1]["guidance"] = "los"
    _, problems = mission_problems(raw)
    assert [str(p) for p in problems] == [
        "vehicles[leader].estimator: only a follower uses it (this vehicle is the leader)",
        "vehicles[f1].guidance: only the leader uses it (this vehicle is a follower)"]


def test_tdma_cycle_sets_the_slot_length() -> None:
    m = mission_from_data(_raw(), ["channel.preset=micromodem_psk", "channel.tdma.cycle_s=8"])
    assert m.channel.tdma is not None
    assert m.channel.tdma.slot_s == pytest.approx(2.0)


def test_validate_reports_every_problem_with_its_field_path(tmp_path: Path) -> None:
    raw = _raw()
    raw["timing"]["duration_s"] = "long"
    raw["vehicles"][1]["colour"] = "red"
    raw["vehicles"][2]["formation"]["alpha_d"] = "north"
    raw["vehicles"][3]["initial"] = {"z": -1}
    raw["leader_trajectory"]["speed"] = 0
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw))
    problems = validate(path)
    f1, f2, f3 = (raw["vehicles"][i]["id"] for i in (1, 2, 3))
    assert {p.path for p in problems} == {
        "timing.duration_s", f"vehicles[{f1}].colour", f"vehicles[{f2}].formation.alpha_d",
        f"vehicles[{f3}].initial.z", "leader_trajectory.speed"}
    assert all(isinstance(p, Problem) and p.message for p in problems)
    # `run` (load_mission) stops at the first problem and says there are more.
    with pytest.raises(ConfigError, match=r"and 4 more problem\(s\)"):
        load_mission(path)


def test_validate_of_a_good_mission_gives_it_and_no_problems() -> None:
    path = Path(__file__).parents[2] / "mission" / "formation_change.yaml"
    assert validate(path, ["timing.duration_s=100", "inflection_points.1.at.t=90"]) == []
    mission, problems = mission_problems(yaml.safe_load(path.read_text()), ["timing.duration_s=100",
                                                                             "inflection_points.1.at.t=90"])
    assert problems == [] and mission is not None and mission.timing.duration_s == 100.0


def test_cross_checks_are_all_reported() -> None:
    _, problems = mission_problems(_raw(), ["vehicles.f1.leader=nobody", "vehicles.f2.fallback_leader=f2",
                                            "timing.duration_s=250.05"])
    assert [p.path for p in problems] == ["vehicles[f1].leader", "vehicles[f2].fallback_leader",
                                          "timing.duration_s"]


@pytest.mark.parametrize(("content", "message"), [
    (b"name: x\n\xff\xfe\x00binary", "not UTF-8 text"),
    (b"\x89PNG\r\n\x1a\n\x00\x00", "not UTF-8 text"),
    (b"name: [x\n  - : :\n", "not valid YAML"),
    (b"name: x\n\x07bell\n", "not valid YAML"),
    (b"[" * 5000, "not valid YAML"),
])
def test_a_file_that_is_not_utf8_or_not_yaml_is_one_config_error_naming_it(
        tmp_path: Path, content: bytes, message: str) -> None:
    path = tmp_path / "m.yaml"
    path.write_bytes(content)
    with pytest.raises(ConfigError, match=message) as info:
        load_mission(path)
    assert str(info.value).startswith(f"{path}: ") and "\n" not in str(info.value)
    problems = validate(path)
    assert len(problems) == 1 and message in problems[0].message


def test_a_key_given_twice_is_an_error_naming_both_lines(tmp_path: Path) -> None:
    text = (Path(__file__).parents[2] / "mission" / "formation_change.yaml").read_text()
    assert "\nseed: 1\n" in text
    path = tmp_path / "m.yaml"
    path.write_text(text.replace("\nseed: 1\n", "\nseed: 1\nseed: 2\n"))
    line = text[:text.index("\nseed: 1\n")].count("\n") + 2
    with pytest.raises(ConfigError) as info:
        load_mission(path)
    assert str(info.value) == (f"{path}: line {line + 1}: not valid YAML: duplicate key 'seed' (first on "
                               f"line {line})")
    with pytest.raises(ConfigError, match="line 1: not valid YAML: duplicate key 'l_d'"):
        load_mission_data("formation: {l_d: 2, alpha_d: 1, l_d: 3}\n", "m.yaml")
    # A merge key's values are overridden by the mapping's own, as YAML means: not a duplicate.
    data = load_mission_data("base: &b {l_d: 2, alpha_d: 1}\nf: {<<: *b, l_d: 3}\n", "m.yaml")
    assert data["f"] == {"l_d": 3, "alpha_d": 1}


def test_yaml_aliases_are_bounded_and_named_by_line() -> None:
    bomb = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{n}: &{n} [{', '.join([f'*{p}'] * 10)}]\n" for p, n in zip("abcd", "bcde", strict=True))
    with pytest.raises(ConfigError, match=r"^m.yaml: line 5: refused: its aliases expand to more than"):
        load_mission_data(bomb + "name: *e\n", "m.yaml")
    with pytest.raises(ConfigError, match=r"^m.yaml: line 1: an alias refers to the collection it is in"):
        load_mission_data("a: &a [1, *a]\n", "m.yaml")
    # Below the bound, a shared anchor is ordinary YAML.
    assert load_mission_data("a: &a [1, 2]\nb: [*a, *a]\n")["b"] == [[1, 2], [1, 2]]


def test_a_message_shows_a_bounded_form_of_a_large_value() -> None:
    big = "a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\nb: &b [" + ", ".join(["*a"] * 10) + "]\n"
    bad = {**_raw(), "name": load_mission_data(big + "c: [" + ", ".join(["*b"] * 10) + "]\n")["c"]}
    _, problems = mission_problems(bad)
    [problem] = problems
    assert problem.path == "name" and problem.message.startswith("expected a string, got [[[...], [...]")
    assert len(problem.message) < 150


def test_an_override_value_is_bounded_too() -> None:
    inner = "&a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1], &b [" + ", ".join(["*a"] * 10) + "], &c [" + ", ".join(
        ["*b"] * 10) + "], &d [" + ", ".join(["*c"] * 10) + "], &e [" + ", ".join(["*d"] * 10) + "], *e"
    with pytest.raises(ConfigError, match=r"^<mission>: --set name: refused: its aliases expand"):
        mission_from_data(_raw(), [f"name=[{inner}]"])


def test_an_override_the_loss_model_in_force_does_not_read_is_an_error() -> None:
    straight = Path(__file__).parents[2] / "mission" / "paper" / "straight_1m.yaml"
    with pytest.raises(ConfigError) as exc:
        load_mission(straight, ["channel.loss.p=0.3"])
    assert str(exc.value) == f"{straight}: channel.loss.p: only used with model: bernoulli (model is none)"
    lossy = load_mission(straight, ["channel.loss.model=bernoulli", "channel.loss.p=0.3"])
    assert lossy.channel.loss.p == 0.3


@pytest.mark.parametrize(("overrides", "message"), [
    (["channel.loss.model=bernoulli", "channel.loss.loss_bad=0.5"],
     "channel.loss.loss_bad: only used with model: gilbert_elliott (model is bernoulli)"),
    (["channel.loss.model=gilbert_elliott", "channel.loss.p=0.1"],
     "channel.loss.p: only used with model: bernoulli (model is gilbert_elliott)"),
    (["channel.propagation.spreading=2"],
     "channel.propagation.spreading: only used with model: physical (model is statistical)"),
    (["channel.preset=desert_bpsk", "channel.propagation.noise.level_db=70"],
     "channel.propagation.noise.level_db: only used with model: flat (model is four_component)"),
    (["channel.preset=unetstack_basic", "channel.propagation.noise.wind_mps=10"],
     "channel.propagation.noise.wind_mps: only used with model: four_component (model is flat)"),
    (["channel.preset=desert_bpsk", "channel.propagation.fading.k=3"],
     "channel.propagation.fading.k: only used with model: rician (model is none)"),
    (["channel.preset=desert_bpsk", "channel.propagation.water.temperature_c=10"],
     "channel.propagation.water: only used with sound_speed: mackenzie or absorption: schulkin_marsh or "
     "francois_garrison (sound_speed is constant, absorption is thorp)"),
    (["vehicles.f1.estimator.process_noise=0.2"],
     "vehicles[f1].estimator.process_noise: only used with kind: kalman (kind is paper)"),
    (["vehicles.f1.controller.kind=desai", "vehicles.f1.controller.kv=2"],
     "vehicles[f1].controller.kv: only used with kind: lalpha (kind is desai)"),
    (["vehicles.f1.controller.desai_k1=2"],
     "vehicles[f1].controller.desai_k1: only used with kind: desai (kind is lalpha)"),
    (["vehicles.f1.navigation.heading_noise=1deg"],
     "vehicles[f1].navigation.heading_noise: only used with kind: dead_reckoning (kind is perfect)"),
    (["vehicles.leader.guidance=ideal", "vehicles.leader.los_lookahead_m=20"],
     "vehicles[leader].los_lookahead_m: only used with guidance: los or ilos (guidance is ideal)"),
    (["leader_trajectory.waypoints=[[0, 0], [10, 0]]"],
     "leader_trajectory.waypoints: only used with type: waypoints (type is line)"),
    (["leader_trajectory.type=blended", "leader_trajectory.segments=[{type: line, length: 10, radius: 5}]"],
     "leader_trajectory.segments[0].radius: only used with type: curve or turn (type is line)"),
    (["inflection_points.0.at.radius=10"],
     "inflection_points[0].at.radius: only used with a place trigger (x, y), not with t"),
])
def test_a_field_the_model_in_force_does_not_read_is_an_error_naming_the_model(overrides: list[str],
                                                                                message: str) -> None:
    mission, problems = mission_problems(_raw(), overrides)
    assert mission is None and [str(p) for p in problems] == [message]


def test_a_field_the_model_does_not_read_is_an_error_in_the_file_too(tmp_path: Path) -> None:
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump({**_raw(), "channel": {"loss": {"model": "none", "p": 0.3}}}))
    assert [str(p) for p in validate(path)] == [
        "channel.loss.p: only used with model: bernoulli (model is none)"]


def test_an_angle_without_a_unit_beyond_a_full_turn_is_refused_suggesting_degrees() -> None:
    _, problems = mission_problems(_raw(), ["vehicles.f1.formation.alpha_d=90"])
    assert [str(p) for p in problems] == [
        "vehicles[f1].formation.alpha_d: 90 without a unit is radians, more than a full turn (2 pi): "
        "for degrees write 90deg"]
    with pytest.raises(ConfigError, match=r"^a: -400 without a unit is radians.*write -400deg$"):
        parse_angle("-400", "a")
    # Within a turn a bare number is radians; larger angles say so with pi or a unit.
    assert parse_angle(-6.0, "a") == -6.0
    assert parse_angle("3*pi", "a") == pytest.approx(3 * math.pi)
    assert parse_angle("540deg", "a") == pytest.approx(3 * math.pi)
    f1 = mission_from_data(_raw(), ["vehicles.f1.formation.alpha_d=90deg"]).vehicle("f1")
    assert f1.formation is not None and f1.formation.alpha_d == pytest.approx(math.pi / 2)


@pytest.mark.parametrize(("overrides", "message"), [
    (["channel.preset=micromodem_psk", "channel.tdma.cycl_s=4"],
     "channel.tdma.cycl_s: unknown field (valid: slot_s, guard_s, order, cycle_s)"),
    (["channel.lost=1"], "channel.lost: unknown field (valid: sound_speed, bit_rate, preamble_s, jitter_s, "
     "max_range, tdma, loss, propagation, preset)"),
    (["channel.preset=fsk600"], "channel.preset: unknown channel preset 'fsk600' (known: perfect, "
     "micromodem_psk, fsk_600, fsk_80, unetstack_basic, desert_bpsk, micromodem_phy)"),
    (["channel=fsk600"], "channel: unknown channel preset 'fsk600' (known: perfect, "
     "micromodem_psk, fsk_600, fsk_80, unetstack_basic, desert_bpsk, micromodem_phy)"),
])
def test_channel_messages_list_every_accepted_key_and_name_the_path(overrides: list[str],
                                                                   message: str) -> None:
    _, problems = mission_problems(_raw(), overrides)
    assert [str(p) for p in problems] == [message]


def test_a_mission_without_a_leader_says_so_first() -> None:
    _, problems = mission_problems(_raw(), ["vehicles.leader.role=follower"])
    assert [str(p) for p in problems] == [
        "vehicles: exactly one vehicle must have role leader (got none)",
        "vehicles[leader].leader: a follower must name its leader"]
    _, problems = mission_problems(_raw(), ["vehicles.f1.role=leader"])
    assert str(problems[0]) == "vehicles: exactly one vehicle must have role leader (got ['leader', 'f1'])"


def test_a_study_file_is_not_read_as_a_mission() -> None:
    study = Path(__file__).parents[2] / "mission" / "experiments" / "navigation.yaml"
    assert [str(p) for p in validate(study)] == [
        f"(file): this is a study file: use `auvsim study {study}`"]

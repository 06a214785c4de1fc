"""`auvsim bench`: its missions (the TDMA plan of a large fleet) and its JSON output."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import pytest

from auvform.config.loader import mission_from_data
from auvform.experiments.bench import (
    DEFAULT_CASES,
    bench_mission,
    fleet_propagation_s,
    parse_cases,
)
from auvform.messages import FRAME_BITS


def test_the_default_cases_hold_64_vehicles_on_tdma() -> None:
    assert (63, "tdma4s") in DEFAULT_CASES
    assert {(f, c) for f in (2, 15) for c in ("perfect", "tdma4s", "physical")} <= set(DEFAULT_CASES)


@pytest.mark.parametrize("n_followers", [2, 15])
def test_the_small_fleets_keep_the_4_s_cycle(n_followers: int) -> None:
    """The 3- and 16-vehicle missions are the comparison with earlier commits: unchanged."""
    n = n_followers + 1
    for channel in ("tdma4s", "physical"):
        tdma = bench_mission(n_followers, channel, 600.0)["channel"]["tdma"]
        assert tdma == {"slot_s": 4.0 / n, "guard_s": min(0.05, 1.0 / n)}


@pytest.mark.parametrize("channel", ["tdma4s", "physical"])
def test_the_64_vehicle_plan_has_a_guard_that_covers_the_fleet(channel: str) -> None:
    raw = bench_mission(63, channel, 300.0)
    tdma = raw["channel"]["tdma"]
    airtime = FRAME_BITS / 5000.0
    assert tdma["guard_s"] >= fleet_propagation_s(raw["vehicles"])  # 640 m across: 0.43 s
    assert tdma["slot_s"] > tdma["guard_s"] + airtime
    mission = mission_from_data(raw)  # a plan the channel accepts
    assert mission.channel.tdma is not None and mission.channel.airtime_s == pytest.approx(airtime)


def test_cases_parse_as_vehicles_and_channel() -> None:
    assert parse_cases("3:tdma4s,64:tdma4s") == [(2, "tdma4s"), (63, "tdma4s")]
    assert parse_cases("255:perfect") == [(254, "perfect")]
    for bad in ("3:fast", "1:perfect", "x:perfect", "3", "256:perfect"):  # 255: the modem addresses
        with pytest.raises(argparse.ArgumentTypeError):
            parse_cases(bad)


def test_an_interpreter_that_cannot_run_the_bench_is_one_line(tmp_path) -> None:
    text = tmp_path / "python"
    text.write_text("not a program")
    for python, why in ((tmp_path / "none", "No such file or directory"), (text, "Permission denied")):
        res = subprocess.run([sys.executable, "-m", "auvform.cli", "bench", "--quick", "--python",
                              str(python)], capture_output=True, text=True, timeout=60)
        assert res.returncode == 2, res.stderr
        assert res.stderr.splitlines() == [f"auvsim bench: error: --python: cannot run {python}: {why}"]
        assert res.stdout == ""


def test_bench_json_has_one_object_per_case() -> None:
    res = subprocess.run([sys.executable, "-m", "auvform.cli", "bench", "--duration", "20", "--cases",
                          "3:tdma4s", "--json"], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    cases = json.loads(res.stdout)
    assert len(cases) == 1
    case = cases[0]
    assert case["vehicles"] == 3 and case["channel"] == "tdma4s"
    for key in ("stepping_s", "rtf", "cpu_us_per_vehicle_tick", "rss_max_mb", "startup_s", "pdr",
                "cpu_s_per_vehicle_s", "cpu_total_s"):
        assert isinstance(case[key], float), key
    assert case["rtf"] == pytest.approx(20.0 / case["stepping_s"])
    assert 0.0 < case["startup_s"] < case["wall_s"]
    # Medians of one run: start-up, stepping and the end add up to the wall time.
    assert case["finish_s"] > 0.0
    parts = case["startup_s"] + case["stepping_s"] + case["finish_s"]
    assert parts == pytest.approx(case["wall_s"], abs=0.05)
    assert case["cpu_us_per_vehicle_tick"] > 0.0 and case["cpu_total_s"] > case["cpu_stepping_s"]
    assert case["pdr"] == 1.0  # three vehicles 20 m apart on 1.33 s slots
    assert set(case["rss_by_role_mb"]) >= {"agent", "mission", "recorder", "router", "launcher"}
    assert case["inproc"]["rtf"] > 0.0 and case["inproc"]["cpu_us_per_vehicle_tick"] > 0.0

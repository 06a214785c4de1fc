"""`auvsim link-budget`: the budget per range as a table, JSON and a plot; bad input exits 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

MISSIONS = Path(__file__).parents[2] / "mission"


def _auvsim(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "auvform.cli", *args], capture_output=True, text=True,
                          timeout=120)


def test_json_has_exactly_the_documented_keys_and_the_cliff() -> None:
    res = _auvsim("link-budget", "--preset", "desert_bpsk", "--ranges", "100,1000,4000", "--json")
    assert res.returncode == 0, res.stderr
    budget = json.loads(res.stdout)
    assert set(budget) == {"rows", "half_delivery_range_m", "searched_up_to_m"}
    rows = budget["rows"]
    assert [set(r) for r in rows] == [{"range_m", "tl_db", "nl_db", "snr_db", "ber", "fer", "delay_s",
                                       "p_deliver"}] * 3
    # What the table and the plot show: P_deliver per range and where it falls below 0.5.
    assert rows[0]["p_deliver"] == pytest.approx(1.0) and rows[2]["p_deliver"] == pytest.approx(0.0)
    assert budget["half_delivery_range_m"] == pytest.approx(2944, abs=5)  # README: 2.94 km calm
    assert budget["searched_up_to_m"] == 4000.0
    assert [r["range_m"] for r in rows] == [100.0, 1000.0, 4000.0]
    assert rows[1]["tl_db"] == pytest.approx(51.105, abs=1e-3)  # 15 log10(1000) + 6.105 dB/km (Thorp)
    assert rows[1]["delay_s"] == pytest.approx(1000 / 1500)
    assert rows[0]["fer"] < 1e-100 and rows[2]["fer"] == pytest.approx(1.0)


def test_set_reaches_the_preset_and_a_mission_with_a_physical_channel(tmp_path: Path) -> None:
    quiet = _auvsim("link-budget", "--preset", "desert_bpsk", "--ranges", "2500", "--json")
    noisy = _auvsim("link-budget", "--preset", "desert_bpsk", "--ranges", "2500", "--json",
                    "--set", "channel.propagation.noise.shipping=1",
                    "--set", "channel.propagation.noise.wind_mps=10")
    assert json.loads(noisy.stdout)["rows"][0]["nl_db"] > json.loads(quiet.stdout)["rows"][0]["nl_db"] + 10
    mission = _auvsim("link-budget", str(MISSIONS / "formation_change_acoustic.yaml"), "--ranges", "2500",
                      "--json", "--set", "channel=desert_bpsk")
    assert mission.returncode == 0, mission.stderr
    assert json.loads(mission.stdout) == json.loads(quiet.stdout)


def test_table_and_plot(tmp_path: Path) -> None:
    png = tmp_path / "budget.png"
    res = _auvsim("link-budget", "--preset", "unetstack_basic", "--ranges", "100,2000,5000",
                  "--plot", str(png))
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert "SNR_dB" in res.stdout and len(lines) == 6
    assert lines[-1] == "P_deliver falls below 0.5 at 4,094 m"  # README: 4.09 km for unetstack_basic
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"wrote {png}" in res.stderr


def test_without_ranges_the_table_reaches_past_the_cliff(tmp_path: Path) -> None:
    png = tmp_path / "budget.png"
    res = _auvsim("link-budget", "--preset", "desert_bpsk", "--plot", str(png), "--json")
    assert res.returncode == 0, res.stderr
    budget = json.loads(res.stdout)
    ranges = [r["range_m"] for r in budget["rows"]]
    assert ranges == [600.0 * k for k in range(1, 9)]  # round steps to 1.5 x the 2.94 km crossing
    assert ranges[-1] > budget["half_delivery_range_m"] > ranges[0]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(("args", "needle"), [
    (["--preset", "micromodem_psk", "--ranges", "10"], "channel.propagation.model"),
    (["--preset", "desert_bpsk", "--ranges", "10,-5"], "--ranges"),
    (["--preset", "desert_bpsk", "--ranges", "10", "--set", "channel.propagation.water.salinity_ppt=500"],
     "channel.propagation.water.salinity_ppt"),
    (["--preset", "desert_bpsk", "--ranges", "10", "--set", "channel.propagation.modem.bandwidth_hz=40000"],
     "channel.propagation.modem.bandwidth_hz"),
    (["--preset", "nope", "--ranges", "10"], "preset"),
    (["--ranges", "10"], "link-budget"),
])
def test_bad_input_exits_2_with_one_line(args: list[str], needle: str, tmp_path: Path) -> None:
    png = tmp_path / "never.png"
    res = _auvsim("link-budget", *args, "--plot", str(png))
    assert res.returncode == 2
    assert needle in res.stderr and "Traceback" not in res.stderr and len(res.stderr.splitlines()) == 1
    assert not png.exists()


def test_a_plot_that_cannot_be_written_is_one_line_and_leaves_no_file(tmp_path: Path) -> None:
    res = _auvsim("link-budget", "--preset", "desert_bpsk", "--ranges", "100", "--plot", "/proc/x.png")
    assert res.returncode == 2, res.stderr
    assert res.stderr.splitlines() == ["auvsim link-budget: error: --plot: cannot write /proc/x.png: "
                                       "No such file or directory"]
    deep = tmp_path / "a" / "b.png"
    res = _auvsim("link-budget", "--preset", "desert_bpsk", "--ranges", "100", "--plot", str(deep))
    assert res.returncode == 0, res.stderr
    assert [p.name for p in deep.parent.iterdir()] == ["b.png"]  # no temporary file beside it

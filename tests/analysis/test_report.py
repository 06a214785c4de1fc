"""`auvsim analyze` (table, --json, --plots, --csv) and the end-of-run summary."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from auvform.analysis.load import load_run
from auvform.analysis.report import print_run_summary, summarize
from auvform.cli import main
from auvform.messages import FormationCommand, MissionEvent, ModemEventKind


@pytest.fixture
def run_path(write_run, synth) -> Path:
    t = synth.ticks(60.0)
    leader = synth.circling_leader(t)
    f1 = synth.follower_at(leader, 4.0, math.pi / 2, 1.0)
    f2 = synth.follower_at(leader, 4.0, -math.pi / 2)
    tx = [(8.0 * k, ModemEventKind.TX, 0, 0, -1, k, 8.0 * k) for k in range(7)]
    rx = [(8.0 * k + 1.0, ModemEventKind.DELIVERY, 0, 0, 1, k, 8.0 * k) for k in range(7)]
    rx += [(8.0 * k + 1.0, ModemEventKind.DROP, 1, 0, 2, k, 8.0 * k) for k in range(3)]
    commands = [FormationCommand(0.0, "f1", 4.0, math.pi / 2), FormationCommand(0.0, "f2", 4.0, -math.pi / 2),
                FormationCommand(30.0, "f1", 4.0, math.pi / 2, label="turn")]
    return write_run({"L": leader, "f1": f1, "f2": f2}, commands,
                     modem={"L": synth.modem_events(tx), "f1": synth.modem_events(rx)},
                     events=[MissionEvent(30.0, "formation_change", "f1", "turn")])


def test_analyze_prints_a_table(run_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["analyze", str(run_path)]) == 0
    out = capsys.readouterr().out
    assert "follower" in out and "rms_pos(m)" in out
    f1_line = next(line for line in out.splitlines() if line.startswith("f1 "))
    assert "1.000" in f1_line  # rms position error of f1 (1 m off its slot)
    assert "phases (between inflection points)" in out


def test_analyze_json_is_the_only_thing_on_stdout(run_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["analyze", str(run_path), "--json"]) == 0
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert data["followers"]["f1"]["rms_position_error_m"] == pytest.approx(1.0, abs=1e-9)
    assert data["followers"]["f1"]["packet_delivery_ratio"] == pytest.approx(1.0)
    assert data["followers"]["f2"]["packet_delivery_ratio"] == pytest.approx(0.0)
    assert data["drops_by_reason"] == {"loss": 3}
    assert data["settling_band"] == "5% of l_d"
    assert len(data["followers"]["f1"]["phases"]) == 2
    assert data["truncated"] is False


def test_analyze_band_option_and_its_validation(run_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["analyze", str(run_path), "--json", "--band", "1.5"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["settling_band"] == "1.5 m"
    assert data["followers"]["f1"]["settling_time_s"] == 0.0  # 1 m off, inside a 1.5 m band throughout
    assert main(["analyze", str(run_path), "--band", "-1"]) == 2
    assert "--band" in capsys.readouterr().err


def test_analyze_writes_plots_and_csv(run_path: Path, tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    plots, tables = tmp_path / "plots", tmp_path / "csv"
    assert main(["analyze", str(run_path), "--json", "--plots", str(plots), "--csv", str(tables)]) == 0
    captured = capsys.readouterr()
    json.loads(captured.out)  # still nothing but JSON on stdout
    for name in ("plan_view.png", "formation_error.png", "modem_timeline.png"):
        assert (plots / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"wrote {plots / name}" in captured.err
    with open(tables / "truth.csv") as f:
        rows = list(csv.DictReader(f))
    assert {r["vehicle"] for r in rows} == {"L", "f1", "f2"} and len(rows) == 3 * 601
    with open(tables / "modem.csv") as f:
        modem = list(csv.DictReader(f))
    assert {r["kind"] for r in modem} == {"tx", "delivery", "drop"}
    assert {r["reason"] for r in modem} == {"none", "loss"}
    with open(tables / "metrics.csv") as f:
        metrics = list(csv.DictReader(f))
    assert [(r["follower"], r["phase"]) for r in metrics] == [("f1", "all"), ("f1", "0"), ("f1", "1"),
                                                             ("f2", "all"), ("f2", "0"), ("f2", "1")]
    assert float(metrics[0]["rms_position_error_m"]) == pytest.approx(1.0)
    with open(tables / "mission_events.csv") as f:
        assert next(csv.DictReader(f))["kind"] == "formation_change"
    assert (tables / "controller.csv").read_text().startswith("vehicle,t,leader,mode,")


def test_summary_for_the_launcher(run_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    s = summarize(load_run(run_path))
    assert set(s["followers"]["f1"]) == {"final_position_error_m", "rms_position_error_m",
                                         "packet_delivery_ratio", "phases"}
    assert all(set(p) == {"start_s", "end_s", "final_position_error_m", "settling_time_s"}
               for p in s["followers"]["f1"]["phases"])
    assert s["followers"]["f1"]["final_position_error_m"] == pytest.approx(1.0, abs=1e-9)
    assert s["duration_s"] == pytest.approx(60.0)
    print_run_summary(run_path, wall_s=2.0)
    out = capsys.readouterr().out
    assert "60 s simulated in 2.0 s wall time (30x real time)" in out
    assert "f1: formation error final 1.000 m" in out


def test_analyze_of_a_cut_log_warns_on_stderr(run_path: Path, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    cut = tmp_path / "cut.mcap"
    data = run_path.read_bytes()
    cut.write_bytes(data[:len(data) - 100])  # the summary section and footer are gone
    assert main(["analyze", str(cut), "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["truncated"] is True
    assert "auvsim analyze: warning:" in captured.err and "not finished" in captured.err


def test_analyze_of_a_file_that_is_not_mcap_fails_cleanly(tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "x.mcap"
    path.write_text("hello\n")
    assert main(["analyze", str(path)]) == 2  # a user error, as a missing mission is
    err = capsys.readouterr().err
    assert err.startswith("auvsim analyze: error:") and "x.mcap: not an MCAP file" in err


def test_analyze_that_cannot_write_its_output_says_so_and_leaves_none(
        run_path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    import errno

    import auvform.analysis.tables as tables

    original, calls = tables._write, []

    def full_after_one(path: Path, *args: object) -> Path:
        calls.append(path)
        if len(calls) > 1:  # the first table is written, the disk is full for the second
            raise OSError(errno.ENOSPC, "No space left on device")
        return original(path, *args)  # type: ignore[arg-type]

    monkeypatch.setattr(tables, "_write", full_after_one)
    out = tmp_path / "out"
    plots, csvs = out / "plots", out / "a" / "csv"
    assert main(["analyze", str(run_path), "--plots", str(plots), "--csv", str(csvs)]) == 1
    out_text, err = capsys.readouterr()
    assert out_text == ""  # no metrics printed for a command that failed
    assert err.splitlines()[-1] == f"auvsim analyze: error: --csv: cannot write into {csvs}: No space left " \
                                   "on device"
    assert "Traceback" not in err and "wrote" not in err
    assert not out.exists()  # neither the plots nor the first table, nor a folder


def test_analyze_into_a_folder_that_cannot_be_made_is_one_line(run_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["analyze", str(run_path), "--plots", "/proc/plots"]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.splitlines() == [err.splitlines()[0]]
    assert err.startswith("auvsim analyze: error: --plots: c")  # cannot create it, or cannot write into /proc

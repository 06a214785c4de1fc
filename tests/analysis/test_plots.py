"""What the run figures draw: titles that say what the channel was, legends of what is drawn, an SNR
axis that shows a constant SNR as constant."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auvform.analysis.load import load_run
from auvform.analysis.plots import link_quality_figure, modem_timeline_figure
from auvform.messages import LINK_DTYPE, BatchKind, DropReason, FormationCommand
from auvform.recording.run_log import RunLogWriter, VehicleInfo

ROOT = Path(__file__).resolve().parents[2]


def _link_log(path: Path, synth, snr: np.ndarray, reason: np.ndarray, sinr: np.ndarray) -> Path:
    t = synth.ticks(len(snr) * 4.0)
    leader = synth.truth(t, t, 0.0)
    follower = synth.follower_at(leader, 2.0, math.pi / 2)
    rows = np.zeros(len(snr), dtype=LINK_DTYPE)
    rows["t"] = 4.0 * np.arange(len(snr)) + 0.1
    rows["sender"], rows["receiver"], rows["seq"] = 0, 1, np.arange(len(snr))
    rows["reason"], rows["range_m"], rows["snr_db"], rows["sinr_db"] = reason, 2.0, snr, sinr
    vehicles = [VehicleInfo("L", 0, "leader", "Unicycle"), VehicleInfo("f1", 1, "follower", "Unicycle")]
    with RunLogWriter(path, vehicles, metadata={"seed": "1", "mission_name": "flat", "overrides": "[]"},
                      physical=True) as w:
        w.write_formation_command(FormationCommand(0.0, "f1", 2.0, math.pi / 2))
        w.write_rows(BatchKind.TRUTH, "L", leader)
        w.write_rows(BatchKind.TRUTH, "f1", follower)
        w.write_rows(BatchKind.LINK, "f1", rows)
    return path


def _legend(fig) -> list[str]:
    return [t.get_text() for t in fig.axes[0].get_legend().get_texts()]


def test_a_constant_snr_is_drawn_flat_and_the_legend_lists_only_what_is_drawn(tmp_path: Path, synth) -> None:
    n = 40
    snr = 60.0 + 0.001 * np.sin(np.arange(n))  # a 0.002 dB wobble of a formation holding its spacing
    run = load_run(_link_log(tmp_path / "flat.mcap", synth, snr, np.zeros(n, dtype=np.uint8), snr.copy()))
    fig = link_quality_figure(run)
    lo, hi = fig.axes[0].get_ylim()
    assert hi - lo >= 6.0 and lo < 60.0 < hi
    assert _legend(fig) == ["L → f1"]  # nothing dropped, nothing overlapped: no entries for them
    assert not fig.axes[0].yaxis.get_major_formatter().get_useOffset()
    fig.savefig(tmp_path / "flat.png")

    reason = np.zeros(n, dtype=np.uint8)
    reason[5] = DropReason.BIT_ERRORS
    ranged = 50.0 + 10.0 * np.linspace(0.0, 1.0, n)
    sinr = ranged.copy()
    sinr[9] = 40.0  # one reception overlapped by another
    run = load_run(_link_log(tmp_path / "busy.mcap", synth, ranged, reason, sinr))
    fig = link_quality_figure(run)
    assert _legend(fig) == ["L → f1", "dropped (any reason)", "SINR where overlapped"]
    lo, hi = fig.axes[0].get_ylim()
    assert lo < 40.0 and hi > 60.0  # a real spread keeps its own range, the overlapped SINR in it


@pytest.mark.parametrize(("channel", "title"), [
    ("perfect", "Link timeline (perfect link: every frame delivered at the next tick): paper-straight-1m"),
    ("micromodem_psk", "Acoustic link timeline: paper-straight-1m"),
])
def test_the_modem_timeline_says_when_the_link_was_perfect(tmp_path: Path, channel: str, title: str) -> None:
    out = tmp_path / channel
    res = subprocess.run([sys.executable, "-m", "auvform.cli", "run",
                          str(ROOT / "mission" / "paper" / "straight_1m.yaml"), "--out", str(out), "--quiet",
                          "--transport", "inproc", "--set", "timing.duration_s=5",
                          "--set", f"channel={channel}"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert modem_timeline_figure(load_run(out / "run.mcap")).axes[0].get_title() == title

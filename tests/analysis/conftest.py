"""Synthetic run logs with known answers, written with our own RunLogWriter."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np
import pytest

from auvform.geometry import slot_position
from auvform.messages import (
    BatchKind,
    FormationCommand,
    MissionEvent,
    ModemEventKind,
)
from auvform.recording.run_log import RunLogWriter, VehicleInfo

DT = 0.1


def ticks(t_end: float, dt: float = DT) -> np.ndarray:
    """Control tick times 0, dt, ..., t_end (k * dt, as the agents compute them)."""
    return np.arange(round(t_end / dt) + 1) * dt


def truth(t: np.ndarray, x: np.ndarray | float, y: np.ndarray | float, z: np.ndarray | float = 0.0,
          psi: np.ndarray | float = 0.0, u_ref: np.ndarray | float = 1.0,
          r_ref: np.ndarray | float = 0.0) -> np.ndarray:
    """Truth rows with the given track and commands (other fields zero)."""
    rows = np.zeros(len(t), dtype=BatchKind.TRUTH.dtype)
    rows["t"], rows["x"], rows["y"], rows["z"], rows["psi"] = t, x, y, z, psi
    rows["u_ref"], rows["r_ref"] = u_ref, r_ref
    return rows


def circling_leader(t: np.ndarray, radius: float = 40.0, omega: float = 0.02) -> np.ndarray:
    """A leader on a circle through the origin, heading along its track (psi = omega t)."""
    return truth(t, radius * np.sin(omega * t), radius * (1 - np.cos(omega * t)), 5.0, omega * t,
                 r_ref=omega)


def follower_at(leader: np.ndarray, l_d: float, alpha_d: float, offset_x: np.ndarray | float = 0.0,
                offset_y: np.ndarray | float = 0.0, depth_offset: float = 0.0) -> np.ndarray:
    """A follower at its slot behind `leader` plus a NED offset."""
    sx, sy, sz = slot_position(leader["x"], leader["y"], leader["z"], leader["psi"], l_d, alpha_d,
                               depth_offset)
    return truth(leader["t"], sx + offset_x, sy + offset_y, sz, leader["psi"])


def modem_events(rows: Sequence[tuple[float, int, int, int, int, int, float]]) -> np.ndarray:
    """Modem-event rows from (t, kind, reason, sender, receiver, seq, t_tx)."""
    out = np.zeros(len(rows), dtype=BatchKind.MODEM.dtype)
    for i, (t, kind, reason, sender, receiver, seq, t_tx) in enumerate(rows):
        latency = t - t_tx if kind == ModemEventKind.DELIVERY else math.nan
        out[i] = (t, kind, reason, sender, receiver, seq, t_tx, latency, 0.37)
    return out


class Synth:
    """The builders above, handed to tests as a fixture (test modules do not import conftest)."""

    dt = DT
    ticks = staticmethod(ticks)
    truth = staticmethod(truth)
    circling_leader = staticmethod(circling_leader)
    follower_at = staticmethod(follower_at)
    modem_events = staticmethod(modem_events)


@pytest.fixture
def synth() -> type[Synth]:
    """Builders of synthetic telemetry."""
    return Synth


WriteRun = Callable[..., Path]


@pytest.fixture
def write_run(tmp_path: Path) -> WriteRun:
    """Write a run log: truth per vehicle (first one leads), formation commands, modem events."""
    counter = [0]

    def write(truths: Mapping[str, np.ndarray], commands: Sequence[FormationCommand] = (),
              modem: Mapping[str, np.ndarray] | None = None, events: Sequence[MissionEvent] = (),
              batch: int = 50, name: str = "run") -> Path:
        counter[0] += 1
        path = tmp_path / f"{name}{counter[0]}.mcap"
        vehicles = [VehicleInfo(vid, i, "leader" if i == 0 else "follower", "Unicycle")
                    for i, vid in enumerate(truths)]
        with RunLogWriter(path, vehicles, metadata={"seed": "7", "mission_name": name, "overrides": "[]"},
                          attachments={"mission.yaml": b"name: synthetic\n"}) as w:
            for cmd in commands:
                w.write_formation_command(cmd)
            for ev in events:
                w.write_mission_event(ev)
            n = max(len(rows) for rows in truths.values())
            # Interleave vehicles batch by batch, the way the recorder receives them.
            for start in range(0, n, batch):
                for vid, rows in truths.items():
                    if start < len(rows):
                        w.write_rows(BatchKind.TRUTH, vid, rows[start:start + batch])
            for vid, rows in (modem or {}).items():
                w.write_rows(BatchKind.MODEM, vid, rows)
            w.write_summary({"synthetic": True})
        return path

    return write

"""One run's recording: the bridge from a mission and its telemetry to the MCAP writer.

Used by the recorder process and the in-process runner alike, so both write the same content: the
run's metadata (mission text, resolved configuration, seed, version, git commit), every telemetry
row, formation command and mission event, and at the end the run summary.
"""

from __future__ import annotations

import json
import subprocess
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from auvform import __version__
from auvform.config.loader import file_overrides, mission_from_data, resolved_config
from auvform.config.schema import Mission
from auvform.messages import FormationCommand, MissionEvent, batch_kind
from auvform.recording import topics
from auvform.recording.display import SCENE_LAG_S
from auvform.recording.run_log import RunInfo, RunLogWriter, VehicleInfo, read_run_info

if TYPE_CHECKING:
    from auvform.recording.live import LiveSink


def git_commit() -> str:
    """The commit of the source checkout this package runs from, or "unknown"."""
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True,
                             text=True, timeout=5)
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    return out.stdout.strip() if out.returncode == 0 else "unknown"


def vehicle_infos(mission: Mission) -> list[VehicleInfo]:
    """The vehicles as the log describes them."""
    return [VehicleInfo(id=v.id, address=mission.address(v.id), role=v.role, model=v.model_name)
            for v in mission.vehicles]


class RunRecording:
    """Writes one run's MCAP log and keeps what the end-of-run summary needs."""

    def __init__(self, writer: RunLogWriter, mission: Mission) -> None:
        self.writer = writer
        self.mission = mission
        self.rejected = 0
        self._closed = False

    @classmethod
    def open(cls, path: Path, mission: Mission, *, mission_path: Path | None = None,
             overrides: tuple[str, ...] | list[str] = (), live: LiveSink | None = None) -> RunRecording:
        """Create the log file and write the run's metadata (the writer also feeds `live`, and closes it)."""
        text = Path(mission_path).read_text() if mission_path is not None else ""
        info = RunInfo(mission_text=text, config_json=json.dumps(resolved_config(mission), default=str),
                       seed=mission.seed, overrides=tuple(overrides), version=__version__,
                       commit=git_commit(), mission_name=mission.name, mission_file=str(mission_path or ""))
        # One vehicle's telemetry can reach the recorder up to a batch and a window or two after
        # another's (agents run a window apart): scenes wait for that.
        timing = mission.timing
        spread_s = timing.telemetry_batch_ticks * timing.control_dt_s + timing.max_window_s
        writer = RunLogWriter(Path(path), vehicle_infos(mission), metadata=info.to_metadata(),
                              attachments=info.to_attachments(),
                              display_rate_hz=mission.recording.display_rate_hz, live=live,
                              scene_lag_s=max(SCENE_LAG_S, 2.0 * spread_s),
                              physical=mission.channel.propagation is not None)
        return cls(writer, mission)

    def add_batch(self, kind: int, vehicle_id: str, rows: np.ndarray) -> None:
        """Telemetry rows of one vehicle, of the kind whose code is `kind`."""
        self.writer.write_rows(batch_kind(kind), vehicle_id, rows)

    def add_formation(self, cmd: FormationCommand) -> None:
        """A formation command, on the formation topic."""
        self.writer.write_formation_command(cmd)

    def add_event(self, ev: MissionEvent) -> None:
        """A mission event, on the mission events topic."""
        self.writer.write_mission_event(ev)

    def close(self, *, interrupted: bool = False, missing_batches: Mapping[str, int] | None = None) -> None:
        """Write the summary and finish the file (idempotent). `missing_batches`: per vehicle, telemetry
        batches it published that did not arrive (the summary says so only where there are some)."""
        if self._closed:
            return
        self._closed = True
        summary: dict[str, Any] = {"interrupted": interrupted, "rejected_messages": self.rejected,
                                   "mission": self.mission.name, "seed": self.mission.seed}
        if missing_batches:
            summary[topics.SUMMARY_MISSING_BATCHES] = dict(missing_batches)
        try:
            self.writer.write_summary(summary)
        finally:
            self.writer.close()


def read_rerun(path: Path) -> tuple[str, list[str], int]:
    """What `auvsim run --from RUN.mcap` needs: the mission text, the overrides to fly it with and the seed.

    The overrides are the run's own, then one naming each file its mission referred to (`file_overrides`:
    FMUs, replay logs, a gridded current): a rerun flies a copy of the text written elsewhere, where a
    path relative to the original mission file leads nowhere. They come from the logged resolved
    configuration, validated into a Mission again, in which the loader had made every such path
    absolute. A log without that configuration gets none; one this version does not accept is a
    ConfigError naming the log.
    """
    info = read_run_info(Path(path))
    files: list[str] = []
    if info.config_json:
        logged = mission_from_data(json.loads(info.config_json),
                                   source=f"{path} (the configuration recorded in the log)")
        files = file_overrides(logged)
    return info.mission_text, [*info.overrides, *files], int(info.seed)

"""The Zenoh key layout of a run: every key of the system is built here.

Everything lives under `<prefix>/<run_id>/`, so concurrent runs on one Zenoh network never see each
other. The access-control configuration (deploy/zenoh) relies on this layout: an agent writes only
keys that end in its own id, and only the mission service writes `clock/grant` and `formation/*`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

# The key prefix of every service and of the launcher unless `--prefix` says otherwise.
DEFAULT_PREFIX = "auvsim"

_SEGMENT = re.compile(r"^[A-Za-z0-9_\-]+$")


def check_segment(value: str, what: str) -> str:
    """A key segment must be a plain name (no '/', '*', '$', '#', '?' or spaces)."""
    if not _SEGMENT.match(value):
        raise ValueError(f"{what} {value!r} is not a valid key segment (letters, digits, '-', '_')")
    return value


@dataclass(frozen=True)
class RunKeys:
    """Key expressions of one run."""

    prefix: str
    run_id: str

    def __post_init__(self) -> None:
        for part in self.prefix.split("/"):
            check_segment(part, "key prefix")
        check_segment(self.run_id, "run id")

    @property
    def root(self) -> str:
        """`<prefix>/<run_id>`, above every key of the run."""
        return f"{self.prefix}/{self.run_id}"

    def all(self) -> str:
        """Everything of the run (the recorder's subscription)."""
        return f"{self.root}/**"

    def medium(self, vehicle_id: str) -> str:
        """The acoustic medium: what a vehicle's modem transmits (only modems listen)."""
        return f"{self.root}/medium/{vehicle_id}"

    def medium_all(self) -> str:
        """Every vehicle's transmissions."""
        return f"{self.root}/medium/*"

    def medium_replay(self, vehicle_id: str) -> str:
        """Where a vehicle's modem answers requests for frames it sent (lockstep; transport.frame_replay)."""
        return f"{self.root}/replay/medium/{vehicle_id}"

    def telemetry(self, vehicle_id: str) -> str:
        """A vehicle's ground-truth and internal telemetry for the log (no controller listens)."""
        return f"{self.root}/telemetry/{vehicle_id}"

    def telemetry_all(self) -> str:
        """Every vehicle's telemetry."""
        return f"{self.root}/telemetry/*"

    def grant(self) -> str:
        """Lockstep time: the mission service's time grants."""
        return f"{self.root}/clock/grant"

    def report(self, vehicle_id: str) -> str:
        """Lockstep time: an agent's report of the window it has finished."""
        return f"{self.root}/clock/report/{vehicle_id}"

    def report_all(self) -> str:
        """Every agent's window reports."""
        return f"{self.root}/clock/report/*"

    def final(self, vehicle_id: str) -> str:
        """An agent's final report (window -1) once more, on a key of its own.

        The recorder and the ROS 2 gateway wait for it; subscribing to every window's reports would
        double the router's traffic of reports on the run's critical path.
        """
        return f"{self.root}/clock/final/{vehicle_id}"

    def final_all(self) -> str:
        """Every agent's final report."""
        return f"{self.root}/clock/final/*"

    def start(self) -> str:
        """Realtime time: the mission service publishes the wall-clock epoch of t = 0."""
        return f"{self.root}/clock/start"

    def formation(self, follower_id: str) -> str:
        """The mission service's formation commands to one follower."""
        return f"{self.root}/formation/{follower_id}"

    def formation_all(self) -> str:
        """Every follower's formation commands."""
        return f"{self.root}/formation/*"

    def events(self) -> str:
        """The mission service's mission events."""
        return f"{self.root}/events"

    def exited(self, vehicle_id: str) -> str:
        """What the process that started an agent saw of its exit (the launcher publishes it).

        A vehicle whose exit is known is dead; one whose token merely went may be back
        (processes.mission_process).
        """
        return f"{self.root}/control/exited/{vehicle_id}"

    def exited_all(self) -> str:
        """Every agent's exit notice."""
        return f"{self.root}/control/exited/*"

    def alive(self, role: str, name: str) -> str:
        """A liveliness token: `alive/<role>/<id>`, role in agent | mission | recorder."""
        return f"{self.root}/alive/{role}/{name}"

    def alive_all(self, role: str = "*") -> str:
        """Every liveliness token of `role` (default: of every role)."""
        return f"{self.root}/alive/{role}/*"

    @staticmethod
    def last_segment(key: str) -> str:
        """The id at the end of a concrete key."""
        return str(key).rsplit("/", 1)[-1]

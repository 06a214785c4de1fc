"""Shared fixtures: an isolated FMU cache per test session, paths of the shipped missions, the
third-party FMUs of tests/data/byo built with PythonFMU, mission files in a test's own folder, the real
`auvsim` command in a subprocess and an orphan finder, the reference hearing policy, the log
comparer, an in-process run that returns the agents' telemetry."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
from mcap.reader import make_reader

import auvform.onboard.agent
from auvform.comms.modem import Delivery
from auvform.comms.receiver import Medium, Receiver, ScheduledHearing
from auvform.config.schema import Mission
from auvform.coordination.lockstep import LockstepCoordinator
from auvform.in_process import step_window
from auvform.onboard import factory
from auvform.onboard.agent import Agent, make_receiver
from auvform.transport.inproc_medium import FrameStore
from auvform.vehicle import FmuVehicle, fmu_path

ROOT = Path(__file__).resolve().parents[1]
BYO = ROOT / "tests" / "data" / "byo"


@pytest.fixture(scope="session", autouse=True)
def _isolated_fmu_cache(tmp_path_factory: pytest.TempPathFactory):
    """Build FMUs once per test session into a private cache (never the user's ~/.cache)."""
    if "AUVFORM_CACHE_DIR" not in os.environ:
        os.environ["AUVFORM_CACHE_DIR"] = str(tmp_path_factory.mktemp("fmu-cache"))
    yield


def pytest_configure(config: pytest.Config) -> None:
    """Let the Ctrl-C tests' children see SIGINT even when pytest runs as a background job.

    A non-interactive shell starts `cmd &` with SIGINT ignored, and an ignored signal stays ignored
    across exec: every `auvsim` the tests start would then ignore the SIGINT they send. A handled
    signal is reset to the default on exec, so handling it here gives the children Python's usual
    KeyboardInterrupt.
    """
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(scope="session")
def missions_dir() -> Path:
    return ROOT / "mission"


@pytest.fixture(scope="session")
def byo_fmu(tmp_path_factory: pytest.TempPathFactory) -> Callable[[str], Path]:
    """`byo_fmu(NAME)`: tests/data/byo/NAME.py built with PythonFMU (an exporter independent of this
    project), once a session, as NAME.fmu alone in a folder `models` (a mission names it
    `models/NAME.fmu`); returns the FMU's path."""
    built: dict[str, Path] = {}

    def build(name: str) -> Path:
        if name not in built:
            out = tmp_path_factory.mktemp(f"byo-{name}") / "models"
            out.mkdir()
            argv = [sys.executable, "-m", "pythonfmu", "build", "-f", str(BYO / f"{name}.py"), "-d", str(out)]
            result = subprocess.run(argv, capture_output=True, text=True, timeout=120)
            assert result.returncode == 0, result.stderr
            built[name] = out / f"{name}.fmu"
        return built[name]

    return build


@pytest.fixture
def mission_file(tmp_path: Path) -> Callable[..., Path]:
    """`mission_file(TEXT, models=None)`: TEXT written as this test's mission, in its own folder and
    named after it (the path marks the test's processes, `processes_with`); `models`: a folder of
    FMUs linked beside it as `models`."""

    def write(text: str, models: Path | None = None) -> Path:
        if models is not None:
            (tmp_path / "models").symlink_to(models)
        path = tmp_path / f"mission-{tmp_path.name}.yaml"
        path.write_text(text)
        return path

    return write


def auvsim(*args: str, timeout: float = 300, env: dict[str, str] | None = None,
           cwd: Path | None = None) -> subprocess.CompletedProcess:
    """Run `auvsim ARGS` (as `python -m auvform.cli`) and capture its output."""
    return subprocess.run([sys.executable, "-m", "auvform.cli", *args], capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, **(env or {})}, cwd=cwd)


def processes_with(marker: str) -> list[int]:
    """PIDs of live processes whose command line contains `marker` (to find orphans)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if marker in cmdline and state != "Z" and int(entry.name) != os.getpid():
            pids.append(int(entry.name))
    return pids


@pytest.fixture(name="auvsim", scope="session")
def auvsim_fixture():
    """The `auvsim` runner (see `auvsim` above)."""
    return auvsim


@pytest.fixture(name="processes_with", scope="session")
def processes_with_fixture():
    """The orphan finder (see `processes_with` above)."""
    return processes_with


class EveryFrameEveryTick(ScheduledHearing):
    """The reference frame-taking policy the lazy one must reproduce (`auvform.comms.receiver`):
    every sender's frames sent before tick k, taken at tick k, then resolved."""

    def deliveries(self, rx: Receiver, k: int, medium: Medium) -> list[Delivery] | None:
        if not self.take_all_before(rx, k, medium):
            return None
        return self.resolve(rx, k, k * self.dt)


@pytest.fixture(scope="session")
def every_frame_every_tick() -> type[ScheduledHearing]:
    """The reference hearing policy (a class built like `ScheduledHearing`)."""
    return EveryFrameEveryTick


def payloads(path: Path) -> dict[str, list[bytes]]:
    """Message payloads of a run log per topic in log-time order, leaving out the topics that carry
    wall-clock time (mission events, /log, the summary): what two runs of one mission share."""
    out: dict[str, list[tuple[int, bytes]]] = {}
    with path.open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            if channel.topic in ("/mission/events", "/log", "/run/summary"):
                continue
            out.setdefault(channel.topic, []).append((message.log_time, message.data))
    return {k: [d for _, d in sorted(v)] for k, v in out.items()}


@pytest.fixture(name="payloads")
def payloads_fixture():
    """The log comparer (see `payloads` above)."""
    return payloads


def fly(mission: Mission, policy: type[ScheduledHearing] | None = None) -> dict[str, dict[int, np.ndarray]]:
    """Run the mission in-process (as `run_inproc` steps it) and return each agent's telemetry by kind;
    `policy`: a hearing policy for every agent instead of the mission's own."""
    vehicles = [FmuVehicle(fmu_path(s.model), factory.fmu_parameters(s), instance_name=s.id)
                for s in mission.vehicles]
    try:
        def with_policy(mission: Mission, vehicle_id: str) -> Receiver:
            rx = make_receiver(mission, vehicle_id)
            assert policy is not None
            return Receiver(rx.modem, rx.senders, rx.dt, policy(rx.senders, rx.dt, mission.tdma_schedule()))

        # The agents' receivers are the mission's own, or built alike with the policy given.
        swap = (mock.patch.object(auvform.onboard.agent, "make_receiver", with_policy) if policy is not None
                else contextlib.nullcontext())
        with swap:
            agents = [Agent(mission, spec.id, vehicle) for spec, vehicle in zip(mission.vehicles, vehicles,
                                                                                  strict=True)]
        assert policy is None or all(type(a.receiver.hearing) is policy for a in agents)
        parts: dict[str, dict[int, list[np.ndarray]]] = {a.id: {} for a in agents}

        def collect() -> None:
            for a in agents:
                for kind, rows in a.take_telemetry():
                    parts[a.id].setdefault(kind, []).append(rows)

        coord = LockstepCoordinator(mission)
        store = FrameStore(len(agents))
        grant = coord.first_grant()
        while not grant.stop:
            for cmd in grant.commands:
                for a in agents:
                    a.apply(cmd)
            for a in agents:
                assert a.begin_window(grant.tick_start, store.counts(), store)
            step_window(agents, store, grant.tick_end)
            collect()
            grant = coord.next_grant(grant, {a.id: a.report(grant.window) for a in agents})
        for a in agents:
            a.finish(store.counts(), store)
        collect()
        return {vid: {kind: np.concatenate(rows) for kind, rows in kinds.items()}
                for vid, kinds in parts.items()}
    finally:
        for v in vehicles:
            v.close()


@pytest.fixture(name="fly")
def fly_fixture():
    """The in-process run that returns telemetry (see `fly` above)."""
    return fly

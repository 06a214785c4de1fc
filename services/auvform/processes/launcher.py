"""`auvsim run`: start a whole run on this machine and wait for it.

With the `zenoh` transport it starts a router (unless `--connect`), the recorder, the mission service
and one agent process per vehicle, each a separate OS process talking over Zenoh on loopback. The
mission is validated first, and every vehicle checked as its agent will check it at start-up
(`onboard.factory.check_vehicles`): what cannot start starts nothing. Ctrl-C (or SIGTERM) stops every
process; the recorder still finishes the MCAP file. So does the death of the router it started (an
error), and its own death (the children get SIGTERM, `auvform.subprocesses`).

It watches every process it started. One that ends with an error of its own (a non-zero exit code:
an FMU that fails, a mission error) ends the run at once, with that process's own error message as
the run's error and its exit code (each child writes its message to the file named by
`subprocesses.ERROR_FILE_ENV`). An agent killed by a signal (`kill -9`, the kernel's OOM killer) is
a vehicle lost, not a failed run: the launcher tells the mission service at once on the run's
`control/exited/<id>` key, so that the vehicle is dropped now and not taken for one that is only
unreachable (`processes.mission_process`).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from auvform.analysis.replay import check_replays
from auvform.config.loader import load_mission
from auvform.config.schema import Mission
from auvform.errors import AuvsimError, ConfigError, VehicleLost
from auvform.processes.common import (
    MISSION,
    RECORDER,
    ROS2,
    ROUTER,
    RunProcess,
    StopFlag,
    new_run_id,
    service_argv,
)
from auvform.recording.run_folder import LOG_NAME
from auvform.subprocesses import CHILD_PREEXEC, ERROR_FILE_ENV, describe_exit

# Wall-clock bounds on shutdown: after the mission ends, and after a signal to the children.
SHUTDOWN_TIMEOUT_S = 30.0
KILL_TIMEOUT_S = 10.0


class ProcessFailed(AuvsimError):
    """A process of the run ended with an error of its own: the run's error, with that exit code."""

    def __init__(self, message: str, exit_code: int) -> None:
        super().__init__(message)
        self.exit_code = exit_code


@dataclass
class ProcessGroup:
    """Child processes of a run, stopped together. With `error_dir`, each child writes the error it
    ends with into a file of its own there (`subprocesses.ERROR_FILE_ENV`), read back by `failure`."""

    procs: dict[RunProcess, subprocess.Popen] = field(default_factory=dict)
    error_dir: Path | None = None

    def start(self, name: RunProcess, argv: list[str], *, stderr=None) -> subprocess.Popen:
        env = None
        if self.error_dir is not None:
            env = {**os.environ, ERROR_FILE_ENV: str(self._error_file(name))}
        # A session of its own: our own Ctrl-C handling signals them; and they die with us.
        proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stderr=stderr, start_new_session=True,
                                preexec_fn=CHILD_PREEXEC, env=env)
        self.procs[name] = proc
        return proc

    def _error_file(self, name: RunProcess) -> Path:
        assert self.error_dir is not None
        return self.error_dir / (name.label.replace(":", "-") + ".err")

    def failure(self, name: RunProcess) -> ProcessFailed:
        """The run's error for child `name`, which has exited: its own error message if it wrote one."""
        proc = self.procs[name]
        who = name.title
        message = ""
        if self.error_dir is not None:
            with contextlib.suppress(OSError):
                message = self._error_file(name).read_text().strip()
        code = proc.returncode
        if message:
            return ProcessFailed(f"{who}: {message}", code if code > 0 else 1)
        return ProcessFailed(f"{who} failed ({describe_exit(code)}; see its output above)",
                             code if code > 0 else 1)

    def signal_all(self, sig: int, names: list[RunProcess] | None = None) -> None:
        for name, proc in self.procs.items():
            if (names is None or name in names) and proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, sig)

    def wait(self, names: list[RunProcess], timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        for name in names:
            proc = self.procs.get(name)
            if proc is None:
                continue
            try:
                proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                return False
        return True

    def stop(self) -> None:
        """SIGTERM everything still running, then SIGKILL what does not exit."""
        self.signal_all(signal.SIGTERM)
        if not self.wait(list(self.procs), KILL_TIMEOUT_S):
            self.signal_all(signal.SIGKILL)
            self.wait(list(self.procs), KILL_TIMEOUT_S)


def _sigterm_as_interrupt() -> dict[signal.Signals, Any]:
    """Make SIGTERM stop a run like Ctrl-C does (so the log is finished); returns the old handlers."""
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    def on_signal(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_signal)
    return previous


def _stop_in_order(group: ProcessGroup) -> None:
    """Stop a run under way: agents and the mission first, then the recorder, so that it finishes the
    file last (what is still running after that, `ProcessGroup.stop` ends).

    SIGTERM, not SIGINT: a started service stops on either (`StopFlag`), but one still importing has
    no handler yet, and there SIGINT is a KeyboardInterrupt wherever it lands (a traceback, or an
    ImportError numpy makes of it) where SIGTERM ends it quietly."""
    services = [n for n in group.procs if n not in (RECORDER, ROUTER)]
    group.signal_all(signal.SIGTERM, services)
    group.wait(services, KILL_TIMEOUT_S)
    group.signal_all(signal.SIGTERM, [RECORDER])
    group.wait([RECORDER], KILL_TIMEOUT_S)


class ExitNotices:
    """The launcher's Zenoh side: it tells the mission service which agents it saw exit."""

    def __init__(self, connect: str, keys, vehicle_ids: list[str]) -> None:
        from auvform.transport.zenoh_session import open_session, reliable_publisher

        self.session = open_session("client", connect=[connect])
        # Declared before any agent starts: a notice then never goes out before its route is known.
        self._pubs = {vid: reliable_publisher(self.session, keys.exited(vid), express=True)
                      for vid in vehicle_ids}

    def exited(self, vehicle_id: str, code: int) -> None:
        from auvform.messages import ProcessExit, encode_json

        self._pubs[vehicle_id].put(encode_json(ProcessExit(vehicle=vehicle_id, code=code)))

    def close(self) -> None:
        for pub in self._pubs.values():
            pub.undeclare()
        self.session.close()


def _supervise(group: ProcessGroup, mission_proc: subprocess.Popen, router: subprocess.Popen | None,
               notices: ExitNotices) -> None:
    """Until the mission service exits: a child's own error ends the run (ProcessFailed, everything
    stopped); an agent's exit is told to the mission service at once (an agent killed by a signal is a
    vehicle lost: the run goes on without it, as without a recorder killed so)."""
    seen: set[RunProcess] = set()
    while mission_proc.poll() is None:
        if router is not None and router.poll() is not None:
            # Nobody restarts a router this command started: its clients would wait for it for
            # good (a restart is waited for, see transport.presence), so the run ends here.
            _stop_in_order(group)
            raise AuvsimError(f"the run's Zenoh router exited (code {router.returncode}): run stopped")
        for name, proc in group.procs.items():
            if name in seen or name in (ROUTER, MISSION) or proc.poll() is None:
                continue
            seen.add(name)
            if name.vehicle is not None:
                notices.exited(name.vehicle, proc.returncode)
            lost = name.is_agent and proc.returncode == VehicleLost.exit_code
            if proc.returncode > 0 and not lost:
                _stop_in_order(group)
                raise group.failure(name)
            if lost:
                print(f"auvsim run: {group.failure(name)} (dropped from the run)", file=sys.stderr,
                      flush=True)
            elif proc.returncode < 0:
                print(f"auvsim run: {name.title} {describe_exit(proc.returncode)}",
                      file=sys.stderr, flush=True)
        time.sleep(0.1)


def run_zenoh(mission: Mission, mission_path: Path, out: Path, args: argparse.Namespace) -> None:
    """Start and supervise every process of a Zenoh run."""
    from auvform.processes.router_process import spawn_router
    from auvform.transport.keys import DEFAULT_PREFIX, RunKeys

    run_id = new_run_id(mission)
    errors = tempfile.TemporaryDirectory(prefix="auvsim-run-")
    group = ProcessGroup(error_dir=Path(errors.name))
    interrupted = False
    previous = _sigterm_as_interrupt()
    router: subprocess.Popen | None = None
    notices: ExitNotices | None = None
    try:
        if args.connect:
            connect = args.connect
        else:
            # The router binds a port the system picks and says which: concurrent runs never race.
            router, connect = spawn_router()
            group.procs[ROUTER] = router
        notices = ExitNotices(connect, RunKeys(DEFAULT_PREFIX, run_id), list(mission.ids))
        if getattr(args, "ros2", False):
            from auvform.processes.ros2_gateway import start_gateway, wait_subscribed

            group.procs[ROS2] = start_gateway(service_argv("ros2", mission_path, args, run_id, connect))
        rec = [*service_argv("recorder", mission_path, args, run_id, connect),
               "--out", str(out / LOG_NAME)]
        if args.live is not None:
            rec += ["--live", str(args.live)]
        group.start(RECORDER, rec)
        agents = [RunProcess.agent(v.id) for v in mission.vehicles]
        for v in mission.vehicles:
            argv = [*service_argv("agent", mission_path, args, run_id, connect), "--id", v.id]
            group.start(RunProcess.agent(v.id), argv)
        if ROS2 in group.procs:
            wait_subscribed(group.procs[ROS2])  # before the mission service starts the run
        mission_argv = service_argv("mission", mission_path, args, run_id, connect)
        mission_proc = group.start(MISSION, mission_argv + ([] if args.quiet else ["--progress"]))
        _supervise(group, mission_proc, router, notices)
        if mission_proc.returncode != 0:
            _stop_in_order(group)
            raise group.failure(MISSION)
        services = [*agents, RECORDER, *([ROS2] if ROS2 in group.procs else [])]
        group.wait(services, SHUTDOWN_TIMEOUT_S)
        # An error of an agent, the recorder or the gateway at the very end (after the mission
        # service's) is the run's error too: the log may lack what it was to write.
        for name in services:
            code = group.procs[name].returncode
            if code is not None and code > 0 and not (name in agents and code == VehicleLost.exit_code):
                raise group.failure(name)
    except KeyboardInterrupt:
        interrupted = True
        _stop_in_order(group)
    finally:
        group.stop()
        if notices is not None:
            notices.close()
        errors.cleanup()
        for s, h in previous.items():
            signal.signal(s, h)
    if interrupted:
        raise KeyboardInterrupt
    killed = [n.label for n, p in group.procs.items() if n.is_agent and p.returncode not in (0, None)]
    if killed:
        print(f"auvsim run: warning: {', '.join(killed)} ended abnormally (see the mission events)",
              file=sys.stderr)


RERUN_MISSION = "mission.yaml"
"""The file in a rerun's folder that holds the mission recorded in `--from RUN.mcap`."""


def _mission_source(args: argparse.Namespace, out: Path) -> Path:
    """The mission file to run: the one given, or the one recorded in `--from RUN.mcap`."""
    if args.from_run is None:
        return args.mission
    from auvform.recording.run_recording import read_rerun

    text, overrides, seed = read_rerun(args.from_run)
    path = out / RERUN_MISSION
    path.write_text(text)
    args.overrides = [*overrides, *args.overrides]
    if args.seed is None:
        args.seed = seed
    return path


def _check_rerun(args: argparse.Namespace) -> Mission:
    """Validate the mission recorded in `--from RUN.mcap` with the overrides, before anything is
    created; a problem names the log and its embedded mission (the copy written later is ours)."""
    from auvform.config.loader import load_mission_text
    from auvform.recording.run_recording import read_rerun

    text, overrides, seed = read_rerun(args.from_run)
    mission = load_mission_text(text, Path(args.from_run).parent, [*overrides, *args.overrides],
                                seed if args.seed is None else args.seed,
                                source=f"{args.from_run} (the mission recorded in the log)")
    _check_startup(mission, str(args.from_run))
    return mission


def _startup_mission(path: Path, args: argparse.Namespace) -> Mission:
    """The mission, validated, with every vehicle checked as its agent will check it at start-up (and
    the built-in FMUs built once here rather than in every agent at once): what cannot start starts
    no process."""
    mission = load_mission(path, args.overrides, args.seed)
    _check_startup(mission, str(path))
    return mission


def _check_startup(mission: Mission, source: str) -> None:
    """Every vehicle checked as its agent will check it at start-up; errors name `source`."""
    from auvform.onboard.factory import check_vehicles

    try:
        check_vehicles(mission)
        check_replays(mission)
    except ConfigError as exc:
        raise ConfigError(exc.field, exc.detail, source=exc.source or source) from None


def run_command(args: argparse.Namespace) -> int:
    """`auvsim run`: validate, claim the run folder, run (zenoh or inproc), print the summary."""
    from auvform.recording.run_folder import claim_run_folder
    from auvform.recording.run_log import read_run_info

    if args.mission is not None and args.from_run is not None:
        raise ConfigError("--from", "give either a mission file or --from RUN.mcap, not both")
    if args.mission is None and args.from_run is None:
        raise ConfigError("mission", "give a mission file or --from RUN.mcap")
    if args.realtime and args.transport == "inproc":
        raise ConfigError("--realtime", "realtime pacing needs the zenoh transport")
    if args.live is not None and args.transport == "inproc":
        raise ConfigError("--live", "the live view is served by a zenoh run's recorder: not with --transport "
                          "inproc")
    if getattr(args, "ray_address", None) and (args.transport == "inproc" or args.connect):
        raise ConfigError("--ray-address", "places a zenoh run's own processes: not with --transport "
                          "inproc or --connect")
    if getattr(args, "ray_address", None):
        import importlib.util

        if importlib.util.find_spec("ray") is None:
            raise ConfigError("--ray-address", "ray is not installed: pip install 'auvform[cluster]'")
    if args.connect:
        from auvform.transport.zenoh_session import check_endpoints

        check_endpoints([args.connect], "--connect")
    if args.mission is not None:  # validate before creating anything
        mission = _startup_mission(args.mission, args)
        name = mission.name
    else:
        mission = _check_rerun(args)
        name = read_run_info(args.from_run).mission_name
    from auvform.processes.ros2_gateway import check_run

    check_run(mission, args)
    with claim_run_folder(args.out, name, force=args.force) as folder:
        try:
            return _run_in(folder.path, args)
        except BaseException:
            folder.discard_if_unused(RERUN_MISSION)
            raise


def _run_in(out: Path, args: argparse.Namespace) -> int:
    """Run the mission of `args` in the claimed folder `out`; exit non-zero if its log is lost."""
    mission_path = _mission_source(args, out)
    mission = load_mission(mission_path, args.overrides, args.seed)
    started = time.monotonic()
    if args.transport == "inproc":
        from auvform.in_process import run_inproc
        from auvform.progress import ProgressBar

        # Ctrl-C and SIGTERM only ask the run to stop at its next window, where run_inproc finishes
        # the log. A KeyboardInterrupt raised wherever the signal lands can cut the MCAP writer's
        # chunk finalisation short and lose the last chunk from a file that still looks finished.
        stop = StopFlag()
        bar = ProgressBar("run", mission.timing.duration_s, unit="sim s", enabled=not args.quiet)
        try:
            run_inproc(mission, out / LOG_NAME, mission_path=mission_path, overrides=tuple(args.overrides),
                       progress=bar.update, stop=lambda: stop.is_set)
        finally:
            bar.close()
            stop.restore()
        if stop.is_set:
            raise KeyboardInterrupt
    elif getattr(args, "ray_address", None):
        from auvform.processes.ray_placement import run_zenoh_on_ray

        run_zenoh_on_ray(mission, mission_path, out, args)
    else:
        run_zenoh(mission, mission_path, out, args)
    wall = time.monotonic() - started
    from auvform.analysis.report import print_run_summary

    log = out / LOG_NAME
    if not log.is_file():
        raise AuvsimError(f"the run wrote no log ({log} is missing)")
    summary = print_run_summary(log, wall_s=wall)
    if summary["truncated"]:
        raise AuvsimError(f"{log}: the log was not finished: the run's record is incomplete")
    if summary["missing_telemetry"]:
        lost = ", ".join(f"{n} of {vid}" for vid, n in summary["missing_telemetry"].items())
        raise AuvsimError(f"{log}: telemetry batches did not arrive ({lost}): the run's record is "
                          "incomplete")
    return 0

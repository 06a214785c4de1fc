"""`auvsim run`: start a whole run on this machine and wait for it.

With the `zenoh` transport it starts a router (unless `--connect`), the recorder, the mission service
and one agent process per vehicle, each a separate OS process talking over Zenoh on loopback. The
mission is validated first: an invalid file starts nothing. Ctrl-C (or SIGTERM) stops every process;
the recorder still finishes the MCAP file. So does the death of the router it started (an error), and
its own death (the children get SIGTERM, `auvform.subprocesses`).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from auvform.config.loader import load_mission
from auvform.config.schema import Mission
from auvform.errors import AuvsimError, ConfigError
from auvform.processes.common import StopFlag, new_run_id, service_argv
from auvform.subprocesses import CHILD_PREEXEC

# Wall-clock bounds on shutdown: after the mission ends, and after a signal to the children.
SHUTDOWN_TIMEOUT_S = 30.0
KILL_TIMEOUT_S = 10.0


@dataclass
class ProcessGroup:
    """Child processes of a run, stopped together."""

    procs: dict[str, subprocess.Popen] = field(default_factory=dict)

    def start(self, name: str, argv: list[str], *, stderr=None) -> subprocess.Popen:
        # A session of its own: our own Ctrl-C handling signals them; and they die with us.
        proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stderr=stderr, start_new_session=True,
                                preexec_fn=CHILD_PREEXEC)
        self.procs[name] = proc
        return proc

    def signal_all(self, sig: int, names: list[str] | None = None) -> None:
        for name, proc in self.procs.items():
            if (names is None or name in names) and proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, sig)

    def wait(self, names: list[str], timeout: float) -> bool:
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
    file last (what is still running after that, `ProcessGroup.stop` ends)."""
    services = [n for n in group.procs if n not in ("recorder", "router")]
    group.signal_all(signal.SIGINT, services)
    group.wait(services, KILL_TIMEOUT_S)
    group.signal_all(signal.SIGTERM, ["recorder"])
    group.wait(["recorder"], KILL_TIMEOUT_S)


def run_zenoh(mission: Mission, mission_path: Path, out: Path, args: argparse.Namespace) -> None:
    """Start and supervise every process of a Zenoh run."""
    from auvform.onboard.factory import prepare_fmus
    from auvform.processes.router_process import spawn_router

    prepare_fmus(mission)  # build once here rather than in every agent at once
    run_id = new_run_id(mission)
    group = ProcessGroup()
    interrupted = False
    previous = _sigterm_as_interrupt()
    router: subprocess.Popen | None = None
    try:
        if args.connect:
            connect = args.connect
        else:
            # The router binds a port the system picks and says which: concurrent runs never race.
            router, connect = spawn_router()
            group.procs["router"] = router
        rec = [*service_argv("recorder", mission_path, args, run_id, connect),
               "--out", str(out / "run.mcap")]
        if args.live is not None:
            rec += ["--live", str(args.live)]
        group.start("recorder", rec)
        agents = [f"agent:{v.id}" for v in mission.vehicles]
        for v in mission.vehicles:
            argv = [*service_argv("agent", mission_path, args, run_id, connect), "--id", v.id]
            group.start(f"agent:{v.id}", argv)
        mission_argv = service_argv("mission", mission_path, args, run_id, connect)
        mission_proc = group.start("mission", mission_argv + ([] if args.quiet else ["--progress"]))
        while mission_proc.poll() is None:
            if router is not None and router.poll() is not None:
                # Nobody restarts a router this command started: its clients would wait for it for
                # good (a restart is waited for, see transport.presence), so the run ends here.
                _stop_in_order(group)
                raise AuvsimError(f"the run's Zenoh router exited (code {router.returncode}): run stopped")
            time.sleep(0.1)
        if mission_proc.returncode != 0:
            raise AuvsimError(f"the mission service failed (exit code {mission_proc.returncode})")
        group.wait([*agents, "recorder"], SHUTDOWN_TIMEOUT_S)
    except KeyboardInterrupt:
        interrupted = True
        _stop_in_order(group)
    finally:
        group.stop()
        for s, h in previous.items():
            signal.signal(s, h)
    if interrupted:
        raise KeyboardInterrupt
    failed = [n for n, p in group.procs.items() if n.startswith("agent:") and p.returncode not in (0, None)]
    if failed:
        print(f"auvsim run: warning: {', '.join(failed)} ended abnormally (see the mission events)",
              file=sys.stderr)


def _mission_source(args: argparse.Namespace, out: Path) -> Path:
    """The mission file to run: the one given, or the one recorded in `--from RUN.mcap`."""
    if args.from_run is None:
        if args.mission is None:
            raise ConfigError("mission", "give a mission file or --from RUN.mcap")
        return args.mission
    from auvform.recording.run_log import read_run_info
    from auvform.recording.run_recording import read_rerun
    from auvform.vehicle.mapping import rerun_fmu_overrides

    text, overrides, seed = read_rerun(args.from_run)
    path = out / "mission.yaml"
    path.write_text(text)
    fmus = rerun_fmu_overrides(read_run_info(args.from_run).config_json)
    args.overrides = [*overrides, *fmus, *args.overrides]
    if args.seed is None:
        args.seed = seed
    return path


def run_command(args: argparse.Namespace) -> int:
    """`auvsim run`: validate, run (zenoh or inproc), print the summary."""
    if args.mission is not None and args.from_run is not None:
        raise ConfigError("--from", "give either a mission file or --from RUN.mcap, not both")
    if args.mission is not None:
        mission = load_mission(args.mission, args.overrides, args.seed)  # validate before creating anything
    out = args.out or Path("runs") / f"{time.strftime('%Y%m%d-%H%M%S')}"
    out.mkdir(parents=True, exist_ok=True)
    mission_path = _mission_source(args, out)
    mission = load_mission(mission_path, args.overrides, args.seed)
    if args.realtime and args.transport == "inproc":
        raise ConfigError("--realtime", "realtime pacing needs the zenoh transport")
    if getattr(args, "ray_address", None) and (args.transport == "inproc" or args.connect):
        raise ConfigError("--ray-address", "places a zenoh run's own processes: not with --transport "
                          "inproc or --connect")
    started = time.monotonic()
    if args.transport == "inproc":
        from auvform.progress import ProgressBar
        from auvform.transport.inproc import run_inproc

        # Ctrl-C and SIGTERM only ask the run to stop at its next window, where run_inproc finishes
        # the log. A KeyboardInterrupt raised wherever the signal lands can cut the MCAP writer's
        # chunk finalisation short and lose the last chunk from a file that still looks finished.
        previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
        stop = StopFlag()
        bar = ProgressBar("run", mission.timing.duration_s, unit="sim s", enabled=not args.quiet)
        try:
            run_inproc(mission, out / "run.mcap", mission_path=mission_path, overrides=tuple(args.overrides),
                       progress=bar.update, stop=lambda: stop.is_set)
        finally:
            bar.close()
            for s, h in previous.items():
                signal.signal(s, h)
        if stop.is_set:
            raise KeyboardInterrupt
    elif getattr(args, "ray_address", None):
        from auvform.processes.ray_placement import run_zenoh_on_ray

        run_zenoh_on_ray(mission, mission_path, out, args)
    else:
        run_zenoh(mission, mission_path, out, args)
    wall = time.monotonic() - started
    from auvform.analysis.report import print_run_summary

    print_run_summary(out / "run.mcap", wall_s=wall)
    return 0

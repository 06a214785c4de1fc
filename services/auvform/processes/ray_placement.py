"""`auvsim run MISSION --ray-address ADDR`: a zenoh run's processes placed across a Ray cluster.

The same processes as a local zenoh run (`launcher.run_zenoh`): a router, the recorder, the mission
service and one agent per vehicle, each a separate OS process, talking only through the router. Ray
only places and supervises them: each process is started by a small Ray actor pinned to its node
(`NodeAffinitySchedulingStrategy`), which holds the process and signals it on request. Placement:

* the router on the node this command runs on (the driver's node), listening on that node's
  address, so that every node reaches it;
* the recorder and the mission service there too: that is where `--out` lives;
* the agents spread round-robin over all live nodes, the other nodes first.

`OUT/placement.json` records the router's endpoint and the node each process ran on.

The actors reserve no CPUs (`num_cpus=0`): a run's processes are paced by the lockstep windows, not
queued by Ray, and a small cluster must be able to hold a run of many vehicles. A node other than
the driver's gets the mission text from the driver (written to a temporary file there), so only
the output needs to be on the driver's node; the package must be installed on every node.

Lockstep makes the log independent of where the processes run: it equals a local run's. Ctrl-C
(or SIGTERM) stops the processes in the same order as a local run (agents and mission service,
then the recorder, which finishes the file) and then the actors; each process is also tied to its
actor (`PR_SET_PDEATHSIG`), so none outlives a killed one.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from auvform.config.schema import Mission
from auvform.errors import AuvsimError
from auvform.processes.common import MISSION, RECORDER, ROUTER, RunProcess, new_run_id, service_argv
from auvform.recording.run_folder import LOG_NAME
from auvform.records import write_json_atomic
from auvform.subprocesses import auvsim_argv, forwarded_env

# Bounds on start-up and shutdown (wall clock), as the local launcher's.
ROUTER_START_TIMEOUT_S = 30.0
SHUTDOWN_TIMEOUT_S = 30.0
KILL_TIMEOUT_S = 10.0
POLL_S = 0.1
PLACEMENT_FILE = "placement.json"
"""Written next to the log: the router's endpoint and the Ray node id of every process."""


class ProcessHost:
    """A Ray actor holding one OS process on its node."""

    def __init__(self, env: dict[str, str]) -> None:
        os.environ.update(env)  # the driver's FORWARDED_ENV: this actor's process is its own
        self.proc: subprocess.Popen | None = None
        self.tmp = tempfile.mkdtemp(prefix="auvsim-ray-")

    def node_ip(self) -> str:
        """The address other nodes reach this node at."""
        import ray

        return ray.util.get_node_ip_address()

    def node_id(self) -> str:
        """The Ray node this actor (and so its process) runs on."""
        import ray

        return ray.get_runtime_context().get_node_id()

    def free_port(self, host: str) -> int:
        """A free TCP port on `host` (this node)."""
        with socket.socket() as s:
            s.bind((host, 0))
            return s.getsockname()[1]

    def write_mission(self, text: str) -> str:
        """A copy of the mission file on this node; returns its path."""
        path = Path(self.tmp) / "mission.yaml"
        path.write_text(text)
        return str(path)

    def build_fmus(self, models: list[str]) -> None:
        """Build the FMUs on this node before its agents start (else they would all build at once)."""
        from auvform.vehicle import fmu_path

        for model in models:
            fmu_path(model)

    def start(self, argv: list[str]) -> int:
        """Start the process (its own session, tied to this actor); returns its pid."""
        from auvform.subprocesses import CHILD_PREEXEC

        self.proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, start_new_session=True,
                                     preexec_fn=CHILD_PREEXEC)
        return self.proc.pid

    def wait_listening(self, host: str, port: int, timeout: float) -> None:
        """Return once the process accepts TCP connections on host:port (AuvsimError otherwise)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc is not None and self.proc.poll() is not None:
                raise AuvsimError(f"the Zenoh router exited at start-up (code {self.proc.returncode})")
            with socket.socket() as s:
                if s.connect_ex((host, port)) == 0:
                    return
            time.sleep(0.05)
        raise AuvsimError(f"the Zenoh router did not listen on {host}:{port} within {timeout:.0f} s")

    def poll(self) -> int | None:
        """The exit code, or None while it runs."""
        return None if self.proc is None else self.proc.poll()

    def signal(self, sig: int) -> None:
        """Send `sig` to the process's group if it still runs."""
        if self.proc is not None and self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(self.proc.pid, sig)

    def stop(self) -> int | None:
        """SIGTERM, then SIGKILL what does not exit; returns the exit code."""
        if self.proc is None:
            return None
        for sig in (signal.SIGTERM, signal.SIGKILL):
            self.signal(sig)
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.proc.wait(timeout=KILL_TIMEOUT_S)
                break
        with contextlib.suppress(OSError):
            for f in Path(self.tmp).iterdir():
                f.unlink()
            os.rmdir(self.tmp)
        return self.proc.poll()


def placement(vehicles: list[str], nodes: list[str], here: str) -> dict[RunProcess, str]:
    """Process -> node id: router, recorder and mission on `here`, agents round-robin over `nodes`
    (the others first, in the order given)."""
    order = [n for n in nodes if n != here] + [here]
    plan = {ROUTER: here, RECORDER: here, MISSION: here}
    for i, v in enumerate(vehicles):
        plan[RunProcess.agent(v)] = order[i % len(order)]
    return plan


def _wait(hosts: dict[RunProcess, Any], names: list[RunProcess], timeout: float) -> bool:
    import ray

    deadline = time.monotonic() + timeout
    waiting = [n for n in names if n in hosts]
    while waiting and time.monotonic() < deadline:
        codes = ray.get([hosts[n].poll.remote() for n in waiting])
        waiting = [n for n, c in zip(waiting, codes, strict=True) if c is None]
        if waiting:
            time.sleep(POLL_S)
    return not waiting


def _signal(hosts: dict[RunProcess, Any], names: list[RunProcess], sig: int) -> None:
    import ray

    ray.get([hosts[n].signal.remote(sig) for n in names if n in hosts])


def run_zenoh_on_ray(mission: Mission, mission_path: Path, out: Path, args: argparse.Namespace) -> None:
    """Start a zenoh run's processes across the Ray cluster at `args.ray_address` and supervise them."""
    import ray
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    from auvform.cluster import ray_connection
    from auvform.vehicle import fmu_path

    # The built-in models by name (a mapped FMU is the mission's own file; FMI 3 builds are made on
    # first use), once here so that agents do not build them at once.
    builtin = sorted({v.model for v in mission.vehicles if isinstance(v.model, str)})
    for model in builtin:
        fmu_path(model)
    run_id = new_run_id(mission)
    with ray_connection(args.ray_address):
        here = ray.get_runtime_context().get_node_id()
        nodes = sorted(n["NodeID"] for n in ray.nodes() if n.get("Alive"))
        plan = placement([v.id for v in mission.vehicles], nodes, here)
        actor = ray.remote(num_cpus=0, max_restarts=0)(ProcessHost)
        env = dict(forwarded_env())
        hosts: dict[RunProcess, Any] = {}
        for name, node in plan.items():
            hosts[name] = actor.options(
                scheduling_strategy=NodeAffinitySchedulingStrategy(node, soft=False)).remote(env)
        interrupted = False
        codes: dict[RunProcess, int | None] = {}
        try:
            try:
                codes = _supervise(mission, mission_path, out, args, run_id, plan, hosts, here)
            except KeyboardInterrupt:
                interrupted = True
                previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
                try:
                    # Agents and the mission first, then the recorder, so that it finishes the file last;
                    # SIGTERM, as `launcher._stop_in_order` sends: quiet in a process still importing.
                    workers = [n for n in hosts if n not in (RECORDER, ROUTER)]
                    _signal(hosts, workers, signal.SIGTERM)
                    _wait(hosts, workers, KILL_TIMEOUT_S)
                    _signal(hosts, [RECORDER], signal.SIGTERM)
                    _wait(hosts, [RECORDER], KILL_TIMEOUT_S)
                finally:
                    signal.signal(signal.SIGINT, previous)
        finally:
            if not codes:  # not stopped yet (interrupted or failed)
                with contextlib.suppress(Exception):
                    codes = dict(zip(hosts, ray.get([h.stop.remote() for h in hosts.values()]), strict=True))
            for h in hosts.values():
                with contextlib.suppress(Exception):
                    ray.kill(h)
    if interrupted:
        raise KeyboardInterrupt
    failed = [n.label for n, c in codes.items() if n.is_agent and c not in (0, None)]
    if failed:
        print(f"auvsim run: warning: {', '.join(failed)} ended abnormally (see the mission events)",
              file=sys.stderr)


def _supervise(mission: Mission, mission_path: Path, out: Path, args: argparse.Namespace, run_id: str,
               plan: dict[RunProcess, str], hosts: dict[RunProcess, Any],
               here: str) -> dict[RunProcess, int | None]:
    """Start every process where `plan` says, wait for the mission to end; returns the exit codes."""
    import ray

    text = mission_path.read_text()
    remote = [n for n in hosts if plan[n] != here]
    paths = {n: str(mission_path.resolve()) for n in hosts}
    paths.update(zip(remote, ray.get([hosts[n].write_mission.remote(text) for n in remote]), strict=True))
    models = sorted({v.model for v in mission.vehicles if isinstance(v.model, str)})
    agent_nodes = {plan[RunProcess.agent(v.id)] for v in mission.vehicles} - {here}
    builders = {plan[n]: h for n, h in hosts.items() if n.is_agent and plan[n] in agent_nodes}
    ray.get([h.build_fmus.remote(models) for h in builders.values()])

    router = hosts[ROUTER]
    ip = ray.get(router.node_ip.remote())
    port = ray.get(router.free_port.remote(ip))
    connect = f"tcp/{ip}:{port}"
    ray.get(router.start.remote(auvsim_argv("router", "--listen", connect)))
    ray.get(router.wait_listening.remote(ip, port, ROUTER_START_TIMEOUT_S))

    def argv(name: RunProcess) -> list[str]:
        # The kind of a process is its `auvsim` verb.
        own = [] if name.vehicle is None else ["--id", name.vehicle]
        return [*service_argv(name.kind, Path(paths[name]), args, run_id, connect), *own]

    rec = [*argv(RECORDER), "--out", str(out.resolve() / LOG_NAME)]
    if args.live is not None:
        rec += ["--live", str(args.live)]
    starts = [hosts[RECORDER].start.remote(rec)]
    agents = [RunProcess.agent(v.id) for v in mission.vehicles]
    starts += [hosts[a].start.remote(argv(a)) for a in agents]
    ray.get(starts)
    ray.get(hosts[MISSION].start.remote(argv(MISSION)))
    where = dict(zip((p.label for p in hosts), ray.get([h.node_id.remote() for h in hosts.values()]),
                     strict=True))
    write_json_atomic(out / PLACEMENT_FILE, {"router": connect, "nodes": where})
    while (rc := ray.get(hosts[MISSION].poll.remote())) is None:
        time.sleep(POLL_S)
    if rc != 0:
        raise AuvsimError(f"the mission service failed (exit code {rc})")
    _wait(hosts, [*agents, RECORDER], SHUTDOWN_TIMEOUT_S)
    return dict(zip(hosts, ray.get([h.stop.remote() for h in hosts.values()]), strict=True))

"""A run across "hosts": every process in its own Linux network namespace, over degraded links.

The router's namespace is the hub of a star: each other host (mission service, recorder, one per
AUV) has a veth pair to it, a /24 of its own in 10.213.0.0/16 (addresses that exist only inside the
namespaces this test makes), and a token-bucket rate limit (`tc tbf`) on both ends of its link.
Delay and loss come from a TCP relay (tcp_relay.py) in the router's namespace that every client
connects through: each chunk waits a fixed delay, and a few are stalled the way a retransmitted
segment stalls a TCP stream. Nothing leaves the namespaces: the router listens on its namespace's
loopback, the relay on its veth addresses. The namespaces are removed at the end, pass or fail.

The services use the client configuration that docker-compose.yml ships and start before the router,
as containers may: they wait for it. The test skips only where `ip netns add` really fails.
"""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from auvform.analysis.load import load_run

RELAY = Path(__file__).with_name("tcp_relay.py")
CLIENT_CONFIG = Path(__file__).resolve().parents[2] / "services" / "deploy" / "zenoh" / "client.json5"
ROUTER_PORT = 7447  # inside the router's own namespace: no other Zenoh user can be there
RELAY_PORT = 7448
RATE = "4mbit"  # per link and direction
DELAY_MS = 15   # per relayed chunk and direction
STALL_P = 0.02
STALL_MS = 150
VEHICLES = ["leader", "f1", "f2", "f3"]


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=10)


def _check(res: subprocess.CompletedProcess) -> None:
    if res.returncode != 0:
        raise RuntimeError(f"{' '.join(res.args)} failed: {res.stderr.strip()}")


@dataclass
class Host:
    """One namespace with one link to the router's namespace."""

    role: str
    ns: str
    address: str   # this host's address on its link
    gateway: str   # the router namespace's address on the same link
    device: str    # this host's end of the veth pair
    peer: str      # the router namespace's end


@dataclass
class Network:
    """Namespaces, links and the processes started in them; `close` removes all of it."""

    tag: str
    hub: str = ""
    hosts: dict[str, Host] = field(default_factory=dict)
    procs: list[subprocess.Popen] = field(default_factory=list)
    namespaces: list[str] = field(default_factory=list)

    def add_namespace(self, role: str) -> str:
        ns = f"auvt-{self.tag}-{role}"
        _check(_ip("netns", "add", ns))
        self.namespaces.append(ns)
        _check(_ip("-n", ns, "link", "set", "lo", "up"))
        return ns

    def add_host(self, role: str) -> Host:
        i = len(self.hosts) + 1
        ns = self.add_namespace(role)
        dev, peer = f"at{self.tag}{i}h", f"at{self.tag}{i}r"  # interface names: at most 15 characters
        _check(_ip("link", "add", "name", peer, "netns", self.hub, "type", "veth", "peer", "name", dev,
                   "netns", ns))
        host = Host(role, ns, f"10.213.{i}.2", f"10.213.{i}.1", dev, peer)
        for where, name, addr in ((ns, dev, host.address), (self.hub, peer, host.gateway)):
            _check(_ip("-n", where, "addr", "add", f"{addr}/24", "dev", name))
            _check(_ip("-n", where, "link", "set", name, "up"))
            _check(_ip("netns", "exec", where, "tc", "qdisc", "add", "dev", name, "root", "tbf", "rate", RATE,
                       "burst", "32kbit", "latency", "200ms"))
        self.hosts[role] = host
        return host

    def start(self, ns: str, argv: list[str], log: Path) -> subprocess.Popen:
        with log.open("w") as f:
            proc = subprocess.Popen(["ip", "netns", "exec", ns, *argv], stdin=subprocess.DEVNULL, stdout=f,
                                    stderr=subprocess.STDOUT)
        self.procs.append(proc)
        return proc

    def qdisc_bytes(self, host: Host) -> int:
        """Bytes the rate limiter on the host's end of its link has sent."""
        out = _ip("netns", "exec", host.ns, "tc", "-s", "qdisc", "show", "dev", host.device).stdout
        words = out.split()
        return int(words[words.index("Sent") + 1])

    def close(self) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + 10
        for proc in self.procs:
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for ns in self.namespaces:
            # Anything still inside a namespace keeps it alive: end it first (only our own namespaces).
            for pid in _ip("netns", "pids", ns).stdout.split():
                subprocess.run(["kill", "-9", pid], capture_output=True)
            _ip("netns", "del", ns)  # the veth pairs go with their namespaces


def _can_make_namespaces(tag: str) -> str | None:
    """None if `ip netns add` works here, else why not (tried for real, then removed)."""
    if shutil.which("ip") is None or shutil.which("tc") is None:
        return "the ip and tc commands (iproute2) are not installed"
    probe = f"auvt-{tag}-probe"
    res = _ip("netns", "add", probe)
    if res.returncode != 0:
        return f"cannot create a network namespace: {res.stderr.strip()}"
    _ip("netns", "del", probe)
    return None


@pytest.fixture
def network() -> Iterator[Network]:
    """A hub namespace for the router and its relay; hosts are added by the test."""
    tag = uuid.uuid4().hex[:6]
    why = _can_make_namespaces(tag)
    if why is not None:
        pytest.skip(why)
    net = Network(tag)
    try:
        net.hub = net.add_namespace("router")
        yield net
    finally:
        net.close()
    leftover = [ns for ns in _ip("netns", "list").stdout.split() if ns.startswith(f"auvt-{tag}-")]
    assert leftover == []


def _wait_for_line(log: Path, text: str, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while text not in log.read_text():
        if time.monotonic() > deadline:
            raise AssertionError(f"{log.name} never said {text!r}: {log.read_text()}")
        time.sleep(0.05)


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_a_run_across_namespaces_over_degraded_links_completes(
        mode: str, network: Network, missions_dir: Path, tmp_path: Path) -> None:
    from auvform.vehicle import fmu_path

    fmu_path("Remus100")  # build once here rather than in four agents at once
    mission = tmp_path / "mission.yaml"
    shutil.copy(missions_dir / "formation_change_acoustic.yaml", mission)
    duration = 60.0
    common = ["--set", f"timing.duration_s={duration:g}", "--set", "inflection_points=[]"]
    if mode == "realtime":
        common += ["--realtime", "--rtf", "10"]
    run_id = f"netns-{network.tag}-{mode}"

    hosts = {role: network.add_host(role) for role in ["mission", "recorder", *VEHICLES]}

    def connect(role: str) -> str:
        return f"tcp/{hosts[role].gateway}:{RELAY_PORT}"

    def service(verb: str, role: str, *extra: str) -> list[str]:
        # The shipped client configuration of docker-compose.yml: wait for the router, reconnect fast.
        return [sys.executable, "-m", "auvform.cli", verb, "--mission", str(mission), "--run-id", run_id,
                "--connect", connect(role), "--zenoh-config", str(CLIENT_CONFIG), *common, *extra]

    # The services first, the router last: as containers do, they wait for it.
    out = tmp_path / "run.mcap"
    recorder = network.start(hosts["recorder"].ns, service("recorder", "recorder", "--out", str(out)),
                             tmp_path / "recorder.log")
    agents = [network.start(hosts[v].ns, service("agent", v, "--id", v), tmp_path / f"{v}.log")
              for v in VEHICLES]
    mission_proc = network.start(hosts["mission"].ns, service("mission", "mission"), tmp_path / "mission.log")
    time.sleep(1.0)
    network.start(network.hub, [sys.executable, "-m", "auvform.cli", "router", "--listen",
                                f"tcp/127.0.0.1:{ROUTER_PORT}"], tmp_path / "router.log")
    _wait_for_line(tmp_path / "router.log", "listening")
    relay = network.start(network.hub, [
        sys.executable, str(RELAY), "--listen", f"0.0.0.0:{RELAY_PORT}", "--to", f"127.0.0.1:{ROUTER_PORT}",
        "--delay-ms", str(DELAY_MS), "--stall-p", str(STALL_P), "--stall-ms", str(STALL_MS), "--seed", "1"],
        tmp_path / "relay.log")

    def log(name: str) -> str:
        return (tmp_path / f"{name}.log").read_text()

    everyone = [("mission", mission_proc), *zip(VEHICLES, agents, strict=True), ("recorder", recorder)]
    for name, proc in everyone:
        assert proc.wait(timeout=120) == 0, log(name)

    run = load_run(out)
    assert not run.truncated, run.warnings
    assert set(run.truth) == set(VEHICLES)
    for vid in VEHICLES:
        assert run.truth[vid]["t"][-1] == pytest.approx(duration - 0.1, abs=1e-6)
        if mode == "lockstep":  # nothing is lost in lockstep, whatever the links do
            assert len(run.truth[vid]) == round(duration / 0.1)
    assert [e.kind for e in run.mission_events if e.kind == "vehicle_lost"] == []
    # The traffic really crossed the rate-limited links and the relay delayed and stalled it.
    for host in hosts.values():
        assert network.qdisc_bytes(host) > 0
    relay.send_signal(signal.SIGTERM)
    relay.wait(timeout=10)
    totals = dict(kv.split("=") for kv in log("relay").split("\n")[-2].split())
    assert int(totals["connections"]) == len(hosts)
    assert int(totals["stalls"]) > 0

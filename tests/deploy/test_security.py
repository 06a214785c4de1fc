"""Mutual TLS and access control, with the shipped configuration (services/deploy/zenoh) and the
certificates of services/deploy/gen_certs.sh, on a Python router (`auvsim router --zenoh-config`).

An intruder holding a valid certificate (agent f2's) can neither inject a formation command nor
spoof another vehicle's pose or liveliness; a session without a certificate of the run's CA cannot
connect at all; the legitimate services still run a whole mission through the same router.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh

from auvform.analysis.load import load_run
from auvform.errors import AuvsimError
from auvform.messages import AcousticFrame
from auvform.processes.router_process import spawn_router
from auvform.transport.frame_replay import SentFrames, request_replay
from auvform.transport.keys import RunKeys
from auvform.transport.zenoh_session import (
    open_session,
    recoverable_publisher,
    recovering_subscriber,
    reliable_publisher,
)

ROOT = Path(__file__).resolve().parents[2]
DEPLOY = ROOT / "services" / "deploy"
SERVICES = ["router", "mission", "recorder", "leader", "f1", "f2", "f3"]


@pytest.fixture(scope="module")
def certs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Certificates of the run's CA for every service, and a "mission" one from another CA."""
    good = tmp_path_factory.mktemp("certs")
    rogue = tmp_path_factory.mktemp("rogue")
    for out, names in ((good, SERVICES), (rogue, ["mission"])):
        res = subprocess.run(["bash", str(DEPLOY / "gen_certs.sh"), str(out), *names], capture_output=True,
                             text=True, timeout=60)
        assert res.returncode == 0, res.stderr
    dirs = {name: good / name for name in SERVICES}
    dirs["rogue-mission"] = rogue / "mission"
    # The private keys are for their owner only.
    assert (dirs["f1"] / "key.pem").stat().st_mode & 0o077 == 0
    return dirs


def _config(name: str, cert_dir: Path, out_dir: Path) -> Path:
    """A shipped configuration with its container paths (/certs/...) pointing at `cert_dir`."""
    text = (DEPLOY / "zenoh" / name).read_text().replace("/certs/", f"{cert_dir}/")
    path = out_dir / f"{cert_dir.name}-{cert_dir.parent.name}-{name}"
    path.write_text(text)
    return path


@pytest.fixture
def router(certs: dict[str, Path], tmp_path: Path) -> Iterator[str]:
    """A TLS + access-control router on a free loopback port; yields its endpoint."""
    config = _config("router-tls-acl.json5", certs["router"], tmp_path)
    # An address the router's certificate names (gen_certs.sh ROUTER_IPS), on a port the system picks.
    with (tmp_path / "router.log").open("w") as log:
        proc, endpoint = spawn_router(["tls/127.0.0.1:0"], config_file=config, stderr=log)
    try:
        yield endpoint
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def _session(service: str, certs: dict[str, Path], tmp_path: Path, endpoint: str) -> zenoh.Session:
    config = _config("client-tls.json5", certs[service], tmp_path)
    return open_session("client", connect=[endpoint], config_file=config)


class Inbox:
    """Everything a subscription to the whole run receives, as (key, payload) pairs."""

    def __init__(self) -> None:
        self.items: list[tuple[str, bytes]] = []
        self.tokens: list[str] = []
        self._lock = threading.Lock()

    def on_sample(self, sample: zenoh.Sample) -> None:
        with self._lock:
            self.items.append((str(sample.key_expr), sample.payload.to_bytes()))

    def on_token(self, sample: zenoh.Sample) -> None:
        with self._lock:
            self.tokens.append(str(sample.key_expr))

    def wait_for(self, key: str, payload: bytes, timeout: float = 10.0) -> None:
        deadline = time.monotonic() + timeout
        while (key, payload) not in self.items:
            assert time.monotonic() < deadline, f"{key} never arrived; got {self.items}"
            time.sleep(0.02)

    def wait_for_token(self, key: str, timeout: float = 10.0) -> None:
        deadline = time.monotonic() + timeout
        while key not in self.tokens:
            assert time.monotonic() < deadline, f"token {key} never arrived; got {self.tokens}"
            time.sleep(0.02)

    def wait_until_routed(self, session: zenoh.Session, key: str, timeout: float = 10.0) -> None:
        """Put PROBE from `session` until one arrives: the router then knows the subscriptions."""
        deadline = time.monotonic() + timeout
        while (key, PROBE) not in self.items:
            assert time.monotonic() < deadline, f"no probe on {key} arrived"
            session.put(key, PROBE)
            time.sleep(0.1)

    def payloads(self) -> list[bytes]:
        return [p for _, p in self.items if p != PROBE]


PROBE = b"probe"


def test_an_intruder_with_another_agents_certificate_cannot_command_or_spoof(
        certs: dict[str, Path], router: str, tmp_path: Path) -> None:
    keys = RunKeys("auvsim", f"sec-{tmp_path.name[-12:]}")
    sessions = []
    try:
        recorder = _session("recorder", certs, tmp_path, router)
        mission = _session("mission", certs, tmp_path, router)
        f1 = _session("f1", certs, tmp_path, router)
        intruder = _session("f2", certs, tmp_path, router)  # a real agent's certificate, misused
        sessions += [recorder, mission, f1, intruder]
        inbox = Inbox()
        # Declared in this order on one link: once the router routes puts to `sub`, it knows both.
        tokens = recorder.liveliness().declare_subscriber(keys.alive_all("agent"), inbox.on_token)
        sub = recorder.declare_subscriber(keys.all(), inbox.on_sample)
        inbox.wait_until_routed(mission, keys.events())

        intruder.put(keys.formation("f1"), b"evil: formation")
        intruder.put(keys.grant(), b"evil: grant")
        # The way an agent publishes its frames (a declared publisher), but on another vehicle's key.
        spoofer = reliable_publisher(intruder, keys.medium("f1"))
        spoofer.put(b"evil: pose of f1")
        intruder.put(keys.telemetry("f1"), b"evil: truth of f1")
        intruder.put(keys.report("f1"), b"evil: report of f1")
        spoofed = intruder.liveliness().declare_token(keys.alive("agent", "f1"))
        # Markers, after everything refused, from the same session over the same link, of what its
        # certificate does allow: once they are here, anything let through before them would be too.
        intruder.put(keys.medium("f2"), b"f2: own pose")
        marker = reliable_publisher(intruder, keys.medium("f2"))
        marker.put(b"f2: own pose, published")
        intruder_token = intruder.liveliness().declare_token(keys.alive("agent", "f2"))

        mission.put(keys.formation("f1"), b"mission: formation")
        mission.put(keys.grant(), b"mission: grant")
        f1.put(keys.medium("f1"), b"f1: own pose")
        own = f1.liveliness().declare_token(keys.alive("agent", "f1"))
        for key, payload in [(keys.formation("f1"), b"mission: formation"), (keys.grant(), b"mission: grant"),
                             (keys.medium("f1"), b"f1: own pose"), (keys.medium("f2"), b"f2: own pose"),
                             (keys.medium("f2"), b"f2: own pose, published")]:
            inbox.wait_for(key, payload)
        inbox.wait_for_token(keys.alive("agent", "f1"))
        inbox.wait_for_token(keys.alive("agent", "f2"))
        assert [p for p in inbox.payloads() if p.startswith(b"evil")] == []
        assert sorted(inbox.payloads()) == [b"f1: own pose", b"f2: own pose", b"f2: own pose, published",
                                            b"mission: formation", b"mission: grant"]
        # One token for f1 arrived: its own (the intruder's was refused); and the intruder's own.
        assert sorted(inbox.tokens) == [keys.alive("agent", "f1"), keys.alive("agent", "f2")]
        for declared in (spoofer, spoofed, marker, intruder_token, own, tokens, sub):
            declared.undeclare()
    finally:
        for s in sessions:
            s.close()


def test_recovery_after_a_router_restart_works_through_the_access_control_and_cannot_be_spoofed(
        certs: dict[str, Path], router: str, tmp_path: Path) -> None:
    # What a lockstep run asks for again after a router restart: f1's frames (its replay queryable)
    # and its telemetry (the cache of Zenoh's advanced publisher, found through its heartbeats).
    keys = RunKeys("auvsim", f"rec-{tmp_path.name[-12:]}")
    sessions = []
    try:
        recorder = _session("recorder", certs, tmp_path, router)
        f1 = _session("f1", certs, tmp_path, router)
        intruder = _session("f2", certs, tmp_path, router)
        sessions += [recorder, f1, intruder]
        fake = SentFrames(intruder, keys.medium_replay("f1"))  # refused by the router
        fake.add(AcousticFrame(0, 0, 9.0, 6.0, 6.0, 6.0, 0.0).encode())
        real = SentFrames(f1, keys.medium_replay("f1"))
        frames = [AcousticFrame(1, i, i * 1.0, 1.0, 2.0, 3.0, 0.0) for i in range(3)]
        for frame in frames:
            real.add(frame.encode())
        # Published before the recorder subscribes, as if lost: only its heartbeat tells the recorder
        # of it, which then asks the publisher's cache.
        pub = recoverable_publisher(f1, keys.telemetry("f1"))
        time.sleep(0.5)  # the declarations reach the router
        pub.put(b"batch 0")
        telemetry: list[bytes] = []
        sub = recovering_subscriber(recorder, keys.telemetry_all(), lambda smp: telemetry.append(
            smp.payload.to_bytes()))

        got: list[bytes] = []
        deadline = time.monotonic() + 10
        while len(got) < 3 and time.monotonic() < deadline:
            got.clear()
            request_replay(recorder, keys.medium_replay("f1"), 0, got.append)
            time.sleep(0.5)
        assert [AcousticFrame.decode(g) for g in got] == frames  # f1's own frames, nothing of the fake
        assert all(AcousticFrame.decode(g).sender == 1 for g in got)
        deadline = time.monotonic() + 10
        while not telemetry and time.monotonic() < deadline:
            time.sleep(0.05)
        assert telemetry == [b"batch 0"]
        for declared in (sub, pub):
            declared.undeclare()
        real.close()
        fake.close()
    finally:
        for s in sessions:
            s.close()


def test_a_session_without_a_certificate_of_the_run_cannot_connect(
        certs: dict[str, Path], router: str, tmp_path: Path) -> None:
    # No client certificate at all: the router requires one (mutual TLS).
    no_cert = tmp_path / "no-cert.json5"
    no_cert.write_text(json.dumps({"connect": {"timeout_ms": 0}, "transport": {"link": {"tls": {
        "root_ca_certificate": str(certs["f1"] / "ca.pem")}}}}))
    with pytest.raises(AuvsimError, match="cannot open"):
        open_session("client", connect=[router], config_file=no_cert)
    # A certificate named "mission" from another CA: the router does not trust it.
    rogue = _config("client-tls.json5", certs["rogue-mission"], tmp_path)
    text = rogue.read_text().replace("timeout_ms: 60000", "timeout_ms: 0")
    rogue.write_text(text)
    with pytest.raises(AuvsimError, match="cannot open"):
        open_session("client", connect=[router], config_file=rogue)
    # Plain TCP to the TLS port is no way in either.
    plain = tmp_path / "plain.json5"
    plain.write_text(json.dumps({"connect": {"timeout_ms": 0}}))
    with pytest.raises(AuvsimError, match="cannot open"):
        open_session("client", connect=[router.replace("tls/", "tcp/")], config_file=plain)


def test_the_legitimate_services_run_a_mission_through_the_access_controlled_router(
        certs: dict[str, Path], router: str, missions_dir: Path, tmp_path: Path) -> None:
    mission = tmp_path / "mission.yaml"
    shutil.copy(missions_dir / "formation_change_acoustic.yaml", mission)
    run_id = f"sec-{tmp_path.name[-12:]}"
    common = ["--mission", str(mission), "--run-id", run_id, "--connect", router,
              "--set", "timing.duration_s=30", "--set", "inflection_points=[]"]
    out = tmp_path / "run.mcap"
    procs: dict[str, subprocess.Popen] = {}
    try:
        for name, extra in [("recorder", ["--out", str(out)]), *((v, ["--id", v]) for v in SERVICES[3:]),
                            ("mission", [])]:
            verb = name if name in ("recorder", "mission") else "agent"
            config = _config("client-tls.json5", certs[name], tmp_path)
            procs[name] = subprocess.Popen(
                [sys.executable, "-m", "auvform.cli", verb, *common, "--zenoh-config", str(config), *extra],
                stdin=subprocess.DEVNULL, stderr=(tmp_path / f"{name}.log").open("w"))
        for name, proc in procs.items():
            assert proc.wait(timeout=120) == 0, (tmp_path / f"{name}.log").read_text()
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    run = load_run(out)
    assert not run.truncated
    for vid in SERVICES[3:]:
        assert len(run.truth[vid]) == 300
    assert [e.kind for e in run.mission_events if e.kind == "vehicle_lost"] == []
    # Nothing legitimate was refused: the services saw no malformed message and no vehicle whose token
    # the access control kept from the mission service.
    for name in procs:
        log = (tmp_path / f"{name}.log").read_text()
        assert "unreachable" not in log and "malformed" not in log, log

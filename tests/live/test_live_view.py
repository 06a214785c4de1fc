"""`auvsim run --live` watched by Foxglove's own client library (`@foxglove/ws-protocol`, in Node)
over both names of the protocol: "foxglove.websocket.v1" (Lichtblick, older Foxglove releases) and
"foxglove.sdk.v1" (foxglove-sdk, current Foxglove). What they receive must be what the log got.

Needs Node.js and this folder's packages: `npm ci --prefix tests/live` (.ci/run does it).
"""

from __future__ import annotations

import json
import queue
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from mcap.reader import make_reader

from auvform.analysis.load import load_run

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
CLIENT = HERE / "client.cjs"
INSTALL = "npm ci --prefix tests/live"
ADDRESS = re.compile(r"\[recorder\] live view on (ws://127\.0\.0\.1:(\d+))")
WAITING = ("[recorder] lockstep run: waiting for a first viewer before it starts (or watch a run as it "
           "flies: --realtime --rtf N)")
TOPICS = ("/leader/pose", "/f1/pose", "/scene", "/tf")


def _node() -> str:
    node = shutil.which("node")
    assert node is not None, "Node.js (node) is not on PATH: the live-view tests need it"
    assert (HERE / "node_modules" / "@foxglove" / "ws-protocol").is_dir(), \
        f"tests/live/node_modules is missing: run `{INSTALL}` first"
    return node


class Run:
    """`auvsim run MISSION --live 0 ...` in the background, its stderr read line by line."""

    def __init__(self, mission: Path, out: Path, *extra: str) -> None:
        argv = [sys.executable, "-m", "auvform.cli", "run", str(mission), "--live", "0", "--out", str(out),
                "--set", "inflection_points=[]", *extra]
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     cwd=out.parent)
        self.lines: queue.Queue[str] = queue.Queue()
        self.stderr: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.lines.put(line.rstrip("\n"))

    def line(self, predicate, timeout_s: float = 120.0) -> str:
        """The next stderr line that `predicate` accepts (the lines before it are kept in `stderr`)."""
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                line = self.lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                raise AssertionError(f"no such line within {timeout_s} s; stderr: {self.stderr}") from None
            self.stderr.append(line)
            if predicate(line):
                return line

    def finish(self, timeout_s: float = 180.0) -> int:
        self.proc.wait(timeout=timeout_s)
        self._reader.join(timeout=10)
        while not self.lines.empty():
            self.stderr.append(self.lines.get())
        return self.proc.returncode

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=30)


class Client:
    """tests/live/client.cjs in the background; its output goes to files (a full pipe would stall
    Node, whose writes to a pipe block, and with it the reading of its WebSocket)."""

    def __init__(self, node: str, url: str, subprotocol: str, count: int, folder: Path) -> None:
        self.out, self.err = folder / f"{subprotocol}.out", folder / f"{subprotocol}.err"
        with self.out.open("w") as out, self.err.open("w") as err:
            self.proc = subprocess.Popen([node, str(CLIENT), url, subprotocol, ",".join(TOPICS), str(count),
                                          "120"], stdout=out, stderr=err)

    def opened(self, timeout_s: float = 60.0) -> dict:
        """Its first line ({"event": "open", "protocol"}), once it has connected."""
        deadline = time.monotonic() + timeout_s
        while "\n" not in self.out.read_text():
            assert self.proc.poll() is None, f"the client ended before it connected: {self.err.read_text()}"
            assert time.monotonic() < deadline, "the client did not connect"
            time.sleep(0.05)
        return json.loads(self.out.read_text().splitlines()[0])

    def events(self, timeout_s: float = 180.0) -> list[dict]:
        """Everything it printed, once it has ended well."""
        self.proc.wait(timeout=timeout_s)
        assert self.proc.returncode == 0, f"client: {self.err.read_text()}"
        return [json.loads(line) for line in self.out.read_text().splitlines()]

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=30)


def _log_messages(path: Path) -> dict[tuple[str, int], list[object]]:
    """(topic, log time in ns) -> the JSON of the messages logged then (/tf has one per vehicle), for
    the display topics of a run log."""
    out: dict[tuple[str, int], list[object]] = {}
    with path.open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages(topics=list(TOPICS)):
            out.setdefault((channel.topic, message.log_time), []).append(json.loads(message.data))
    return out


def _copy_mission(tmp_path: Path) -> Path:
    # A path of this test's own: its processes are found by it (none must be left).
    mission = tmp_path / "formation_change.yaml"
    shutil.copy(ROOT / "mission" / "formation_change.yaml", mission)
    return mission


def test_a_lockstep_live_run_waits_for_a_viewer_and_serves_both_subprotocols(tmp_path: Path,
                                                                              processes_with) -> None:
    node = _node()
    mission = _copy_mission(tmp_path)
    out = tmp_path / "run"
    run = Run(mission, out, "--set", "timing.duration_s=60")
    clients: dict[str, Client] = {}
    try:
        url = ADDRESS.search(run.line(ADDRESS.search)).group(1)  # type: ignore[union-attr]
        run.line(lambda line: line == WAITING)
        # A 60 s lockstep run takes seconds: still there, it is waiting.
        time.sleep(3.0)
        assert run.proc.poll() is None, run.stderr
        for subprotocol in ("foxglove.websocket.v1", "foxglove.sdk.v1"):
            clients[subprotocol] = Client(node, url, subprotocol, 10, tmp_path)
            assert clients[subprotocol].opened() == {"event": "open", "protocol": subprotocol}
        received = {name: client.events() for name, client in clients.items()}
        assert run.finish() == 0, run.stderr
    finally:
        for client in clients.values():
            client.kill()
        run.kill()
    assert "[recorder] a viewer connected: the run starts" in run.stderr
    logged = _log_messages(out / "run.mcap")
    for name, events in received.items():
        kinds = [e["event"] for e in events]
        assert kinds.count("serverInfo") == 1, name
        info = next(e for e in events if e["event"] == "serverInfo")
        assert info["name"] == "auvsim" and "time" in info["capabilities"], name
        advertised = {c["topic"]: c for e in events if e["event"] == "advertise" for c in e["channels"]}
        assert set(TOPICS) <= set(advertised), name
        assert advertised["/leader/pose"]["schemaName"] == "foxglove.PoseInFrame"
        messages = [e for e in events if e["event"] == "message"]
        assert {m["topic"] for m in messages} == set(TOPICS), name
        assert all(sum(m["topic"] == t for m in messages) == 10 for t in TOPICS), name
        for m in messages:
            key = (m["topic"], int(m["logTimeNs"]))
            assert key in logged, f"{name}: {key} is not in the log"
            assert json.loads(m["data"]) in logged[key], f"{name}: {key} differs from the log"
        times = [int(e["timeNs"]) for e in events if e["event"] == "time"]
        assert times and times == sorted(times), name
    # The run waited for the first viewer: it saw the run's clock from its start.
    assert next(int(e["timeNs"]) for e in received["foxglove.websocket.v1"] if e["event"] == "time") == 0
    assert processes_with(str(mission)) == []


def test_ctrl_c_while_a_lockstep_live_run_waits_for_a_viewer_ends_it_cleanly(tmp_path: Path,
                                                                              processes_with) -> None:
    mission = _copy_mission(tmp_path)
    out = tmp_path / "run"
    run = Run(mission, out)
    try:
        port = int(ADDRESS.search(run.line(ADDRESS.search)).group(2))  # type: ignore[union-attr]
        run.line(lambda line: line == WAITING)
        run.proc.send_signal(signal.SIGINT)
        assert run.finish(timeout_s=60) == 130, run.stderr
    finally:
        run.kill()
    assert run.stderr[-1] == "auvsim run: interrupted", run.stderr
    # The mission service names the viewer once the recorder's token has reached it through the
    # router; a SIGINT right after the recorder's line may come first, or even before the service has
    # finished starting (its imports: "interrupted" alone, or nothing: the launcher's SIGTERM ends a
    # process without handlers quietly). Each was seen in a loaded CI run.
    interrupted = re.compile(r"auvsim mission: (error: interrupted while waiting for "
                             r"(a first viewer of the live view|agents)|interrupted)$")
    mission_lines = [line for line in run.stderr if line.startswith("auvsim mission:")]
    assert all(interrupted.match(line) for line in mission_lines), run.stderr
    log = load_run(out / "run.mcap")
    assert log.summary["interrupted"] is True and not log.truncated
    assert all(len(rows) == 0 for rows in log.truth.values())
    assert processes_with(str(mission)) == []
    try:
        socket.create_connection(("127.0.0.1", port), timeout=2).close()
    except OSError:
        pass
    else:
        raise AssertionError(f"port {port} still accepts connections after the run")


def test_a_realtime_live_run_prints_the_address_and_does_not_wait(tmp_path: Path) -> None:
    mission = _copy_mission(tmp_path)
    run = Run(mission, tmp_path / "run", "--realtime", "--rtf", "20", "--set", "timing.duration_s=10")
    try:
        assert run.finish() == 0, run.stderr
    finally:
        run.kill()
    assert any(ADDRESS.search(line) for line in run.stderr), run.stderr
    assert WAITING not in run.stderr

"""LiveSink: a Foxglove WebSocket client subscribes to a vehicle's pose and receives it while the run goes,
under either name of the protocol; a handshake offering neither is refused. (tests/live has the run
watched by Foxglove's own client library.)"""

from __future__ import annotations

import base64
import json
import math
import os
import select
import socket
import struct
import time
from pathlib import Path

import numpy as np
import pytest

from auvform.errors import AuvsimError
from auvform.messages import TRUTH_DTYPE, BatchKind, FormationCommand
from auvform.recording.frames import ned_to_enu
from auvform.recording.live import LiveSink
from auvform.recording.run_log import RunLogWriter, VehicleInfo

# foxglove-sdk's name of the protocol, and the older one (Lichtblick, older Foxglove releases).
SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")


def _handshake(port: int, subprotocol: str | None) -> tuple[socket.socket, bytes, bytes]:
    """Open a WebSocket connection offering `subprotocol` (none if None): (socket, response head, rest)."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=10)
    key = base64.b64encode(os.urandom(16)).decode()
    offer = f"Sec-WebSocket-Protocol: {subprotocol}\r\n" if subprotocol is not None else ""
    sock.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                  f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                  f"{offer}\r\n").encode())
    buf = b""
    while b"\r\n\r\n" not in buf:
        data = sock.recv(65536)
        if not data:
            break
        buf += data
    head, _, rest = buf.partition(b"\r\n\r\n")
    return sock, head, rest


class MiniClient:
    """Just enough of a WebSocket client (RFC 6455) for the Foxglove protocol: text out, frames in."""

    def __init__(self, port: int, subprotocol: str = SUBPROTOCOLS[0]) -> None:
        self.sock, head, self.buf = _handshake(port, subprotocol)
        assert head.startswith(b"HTTP/1.1 101"), head
        assert f"\r\nSec-WebSocket-Protocol: {subprotocol}\r\n".lower().encode() in head.lower() + b"\r\n"

    def _recv(self) -> bytes:
        data = self.sock.recv(65536)
        if not data:
            raise EOFError("server closed the connection")
        return data

    def _take(self, n: int) -> bytes:
        while len(self.buf) < n:
            self.buf += self._recv()
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def frame(self) -> tuple[int, bytes]:
        """(opcode, payload) of the next frame: 1 text, 2 binary."""
        b0, b1 = self._take(2)
        n = b1 & 0x7F
        if n == 126:
            (n,) = struct.unpack(">H", self._take(2))
        elif n == 127:
            (n,) = struct.unpack(">Q", self._take(8))
        return b0 & 0x0F, self._take(n)

    def waiting(self, timeout_s: float) -> bool:
        """Whether a frame is there to read, waiting up to `timeout_s` for one to start arriving."""
        return bool(self.buf) or bool(select.select([self.sock], [], [], timeout_s)[0])

    def send_json(self, obj: dict) -> None:
        data, mask = json.dumps(obj).encode(), os.urandom(4)
        n = len(data)
        head = bytes([0x81]) + (bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + struct.pack(">H", n))
        self.sock.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))

    def close(self) -> None:
        self.sock.close()


def _truth(t: np.ndarray) -> np.ndarray:
    rows = np.zeros(len(t), dtype=TRUTH_DTYPE)
    rows["t"], rows["x"], rows["y"], rows["z"], rows["psi"] = t, 2.0 * t, 1.0, 3.0, 0.5
    return rows


@pytest.mark.parametrize("subprotocol", SUBPROTOCOLS)
def test_a_client_receives_live_poses(tmp_path: Path, subprotocol: str) -> None:
    sink = LiveSink(port=0)
    assert sink.port > 0 and sink.url == f"ws://127.0.0.1:{sink.port}"
    vehicles = [VehicleInfo("L", 0, "leader", "Unicycle"), VehicleInfo("f1", 1, "follower", "Unicycle")]
    writer = RunLogWriter(tmp_path / "run.mcap", vehicles, metadata={}, live=sink)
    assert not sink.wait_for_viewer(0.0)
    client = MiniClient(sink.port, subprotocol)
    try:
        opcode, payload = client.frame()
        info = json.loads(payload)
        assert opcode == 1 and info["op"] == "serverInfo" and info["capabilities"] == ["time"]
        assert sink.wait_for_viewer(10.0) and sink.viewers == 1
        channels: dict[str, dict] = {}
        while "/L/pose" not in channels:
            opcode, payload = client.frame()
            msg = json.loads(payload) if opcode == 1 else {}
            if msg.get("op") == "advertise":
                channels.update({c["topic"]: c for c in msg["channels"]})
        assert channels["/L/pose"]["schemaName"] == "foxglove.PoseInFrame"
        assert channels["/L/pose"]["encoding"] == "json"
        assert channels["/scene"]["schemaEncoding"] == "jsonschema"
        assert {"/tf", "/scene", "/log", "/f1/pose"} <= set(channels)
        subscription = {"id": 7, "channelId": channels["/L/pose"]["id"]}
        client.send_json({"op": "subscribe", "subscriptions": [subscription]})

        # Poses published before the server has taken the subscription are not sent: keep the run
        # going (one display pose per 0.5 s of simulation time) until one arrives.
        writer.write_formation_command(FormationCommand(0.0, "f1", 4.0, math.pi / 2))
        received = None
        for k in range(200):
            writer.write_rows(BatchKind.TRUTH, "L", _truth(np.array([0.5 * k])))
            while received is None and client.waiting(0.05):
                opcode, payload = client.frame()
                if opcode == 2 and payload[0] == 0x01:  # message data: op, subscription id, log time, payload
                    received = payload
            if received is not None:
                break
        assert received is not None, "no pose arrived in 100 s of simulation time"
        sub_id, log_time = struct.unpack_from("<IQ", received, 1)
        pose = json.loads(received[13:])
        t = log_time / 1e9
        assert sub_id == 7 and log_time == round(t * 2) * 500_000_000 and t <= 0.5 * k
        p = pose["pose"]["position"]
        assert (p["x"], p["y"], p["z"]) == pytest.approx(ned_to_enu(2.0 * t, 1.0, 3.0))
        assert pose["frame_id"] == "world"
    finally:
        client.close()
        writer.close()  # closes the sink too
    # The server stops on its own thread: give it a moment, then the port must refuse connections.
    deadline = time.monotonic() + 10.0
    while True:
        try:
            socket.create_connection(("127.0.0.1", sink.port), timeout=2).close()
        except OSError:
            break
        assert time.monotonic() < deadline, "the live server still accepts connections after close()"
        time.sleep(0.1)


@pytest.mark.parametrize("offer", [None, "foxglove.websocket.v2"])
def test_a_handshake_without_either_subprotocol_is_refused(offer: str | None) -> None:
    sink = LiveSink(port=0)
    try:
        sock, head, _ = _handshake(sink.port, offer)
        sock.close()
        assert head.startswith(b"HTTP/1.1 400"), head
        assert sink.viewers == 0
    finally:
        sink.close()


def test_a_busy_port_is_a_clear_error() -> None:
    sink = LiveSink(port=0)
    try:
        with pytest.raises(AuvsimError, match=f"cannot serve Foxglove on 127.0.0.1:{sink.port}"):
            LiveSink(port=sink.port)
    finally:
        sink.close()
        sink.close()

"""Live view: the run's Foxglove display topics served over WebSocket while the run goes.

Uses foxglove-sdk's server (WebSocket subprotocol "foxglove.sdk.v1"): open Foxglove, "Open
connection", ws://HOST:PORT. Messages are the same JSON bytes the run log gets. The server advertises
the Time capability and follows simulation time, so Foxglove's clock shows simulation time.
"""

from __future__ import annotations

import json
from typing import Any

from auvform.errors import AuvsimError
from auvform.recording import topics


class LiveSink:
    """A Foxglove WebSocket server fed by RunLogWriter (`port=0` picks a free port)."""

    def __init__(self, port: int, host: str = "127.0.0.1") -> None:
        import foxglove
        from foxglove.websocket import Capability

        self._foxglove = foxglove
        # A context of our own: channels of this sink never leak into another sink or the global one.
        self._context = foxglove.Context()
        try:
            self._server = foxglove.start_server(name="auvsim", host=host, port=port, context=self._context,
                                                 capabilities=[Capability.Time])
        except Exception as exc:  # the SDK raises plain RuntimeError-like errors from Rust
            raise AuvsimError(f"cannot serve Foxglove on {host}:{port}: {exc}") from None
        self.host = host
        self.port: int = self._server.port
        self._channels: dict[str, Any] = {}
        self._closed = False

    def advertise(self, topic: str, schema_name: str, schema: dict[str, Any]) -> None:
        """Offer a topic to clients (a JSON channel with a JSON Schema)."""
        if topic in self._channels or self._closed:
            return
        fg_schema = self._foxglove.Schema(name=schema_name, encoding=topics.SCHEMA_ENCODING,
                                          data=json.dumps(schema).encode())
        self._channels[topic] = self._foxglove.Channel(topic, schema=fg_schema,
                                                       message_encoding=topics.MESSAGE_ENCODING,
                                                       context=self._context)

    def publish(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Send one encoded message on an advertised topic (dropped if nobody subscribes)."""
        channel = self._channels.get(topic)
        if channel is not None and not self._closed:
            channel.log(data, log_time=log_time_ns)

    def broadcast_time(self, time_ns: int) -> None:
        """Tell clients the current simulation time."""
        if not self._closed:
            self._server.broadcast_time(time_ns)

    def close(self) -> None:
        """Stop the server (idempotent)."""
        if self._closed:
            return
        self._closed = True
        for channel in self._channels.values():
            channel.close()
        self._server.stop()

"""Live view: the run's Foxglove display topics served over WebSocket while the run goes.

Two names of one protocol are in use: foxglove-sdk's server speaks "foxglove.sdk.v1" and refuses
anything else (HTTP 400), while Lichtblick, older Foxglove releases and Foxglove's own client
library (`@foxglove/ws-protocol`) speak only "foxglove.websocket.v1". Foxglove states the two are
the same protocol under a new name, so one port serves both: a front server takes each viewer's
handshake, accepts whichever of the two it offers, and relays its messages both ways to the SDK's
server on a loopback port of its own. The SDK keeps doing the protocol (channels, subscriptions,
time, its per-client backlog, which drops rather than lets a slow viewer hold up the run).

Open ws://HOST:PORT in Foxglove or Lichtblick ("Open connection" > Foxglove WebSocket). Messages are
the same JSON bytes the run log gets. The server advertises the Time capability and follows
simulation time, so the viewer's clock shows simulation time.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import threading
from typing import Any

from auvform.errors import AuvsimError
from auvform.recording import topics

# The subprotocol foxglove-sdk's server speaks, then the older name of the same protocol.
SDK_SUBPROTOCOL = "foxglove.sdk.v1"
LEGACY_SUBPROTOCOL = "foxglove.websocket.v1"
SUBPROTOCOLS = (SDK_SUBPROTOCOL, LEGACY_SUBPROTOCOL)
# How long starting or stopping the front server may take before it is an error.
FRONT_TIMEOUT_S = 10.0
# How long a closing connection waits for the other side's close before it drops the connection.
CLOSE_TIMEOUT_S = 1.0


class LiveSink:
    """A Foxglove WebSocket server fed by RunLogWriter (`port=0` picks a free port), serving both
    subprotocols of the Foxglove WebSocket protocol on that one port."""

    def __init__(self, port: int, host: str = "127.0.0.1") -> None:
        import foxglove
        from foxglove.websocket import Capability

        self._foxglove = foxglove
        # A context of our own: channels of this sink never leak into another sink or the global one.
        self._context = foxglove.Context()
        try:
            # Only the front below is reached from outside: it picks the address the user asked for.
            self._server = foxglove.start_server(name="auvsim", host="127.0.0.1", port=0,
                                                 context=self._context, capabilities=[Capability.Time])
        except Exception as exc:  # the SDK raises plain RuntimeError-like errors from Rust
            raise AuvsimError(f"cannot serve Foxglove on {host}:{port}: {exc}") from None
        self._channels: dict[str, Any] = {}
        self._closed = False
        self._viewer = threading.Event()
        self.viewers = 0  # connections accepted so far (either subprotocol)
        try:
            self._front = _Front(self, host, port, upstream_port=self._server.port)
        except BaseException:
            self._server.stop()
            raise
        self.host = host
        self.port: int = self._front.port

    @property
    def url(self) -> str:
        """The address to open in a viewer."""
        return f"ws://{self.host}:{self.port}"

    def wait_for_viewer(self, timeout_s: float) -> bool:
        """Whether a viewer has connected (at any time so far), waiting up to `timeout_s` for one."""
        return self._viewer.wait(timeout_s)

    def _viewer_connected(self) -> None:
        self.viewers += 1
        self._viewer.set()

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
        self._front.close()
        for channel in self._channels.values():
            channel.close()
        self._server.stop()


class _Front:
    """The public port: an asyncio WebSocket server on a thread of its own, one relay per viewer."""

    def __init__(self, sink: LiveSink, host: str, port: int, upstream_port: int) -> None:
        self._sink = sink
        self._upstream = f"ws://127.0.0.1:{upstream_port}"
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, name="auvsim-live", daemon=True)
        self._thread.start()
        try:
            self._server = asyncio.run_coroutine_threadsafe(self._serve(host, port), self._loop).result(
                FRONT_TIMEOUT_S)
        except OSError as exc:
            self._stop_loop()
            raise AuvsimError(f"cannot serve Foxglove on {host}:{port}: {exc.strerror or exc}") from None
        except BaseException:
            self._stop_loop()
            raise
        self.port: int = self._server.sockets[0].getsockname()[1]

    async def _serve(self, host: str, port: int) -> Any:
        from websockets.asyncio.server import serve

        # No compression: the SDK's server offers none either, and a deflate per message per viewer
        # would cost the recorder's CPU. A viewer that does not answer the close at the end of the
        # run (or reads nothing) is cut off after CLOSE_TIMEOUT_S.
        return await serve(self._relay, host, port, subprotocols=list(SUBPROTOCOLS),  # type: ignore[arg-type]
                           compression=None, close_timeout=CLOSE_TIMEOUT_S)

    async def _relay(self, viewer: Any) -> None:
        from websockets.exceptions import ConnectionClosed

        # websockets has already refused (HTTP 400) a viewer that offered neither subprotocol. A
        # viewer gone, or the SDK's server stopped, ends the relay quietly (nothing to report).
        with contextlib.suppress(ConnectionClosed, OSError):
            await self._relay_to_sdk(viewer)

    async def _relay_to_sdk(self, viewer: Any) -> None:
        from websockets.asyncio.client import connect
        from websockets.exceptions import ConnectionClosed

        async with connect(self._upstream, subprotocols=[SDK_SUBPROTOCOL], compression=None,  # type: ignore[list-item]
                           max_size=None, ping_interval=None, close_timeout=CLOSE_TIMEOUT_S) as upstream:
            # The SDK's first message (server info) says it has taken the viewer on: what is sent
            # from now on (the time above all) reaches it. Only then does it count as connected.
            await viewer.send(await upstream.recv())
            self._sink._viewer_connected()

            async def pump(source: Any, dest: Any) -> None:
                with contextlib.suppress(ConnectionClosed):
                    async for message in source:
                        await dest.send(message)

            tasks = [asyncio.ensure_future(pump(viewer, upstream)),
                     asyncio.ensure_future(pump(upstream, viewer))]
            try:
                # Whichever side goes first ends the relay: the other is then closed.
                await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
            finally:
                for task in tasks:
                    task.cancel()
                await asyncio.gather(*tasks, return_exceptions=True)

    async def _shutdown(self) -> None:
        self._server.close(close_connections=True)
        await self._server.wait_closed()

    def _stop_loop(self) -> None:
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(FRONT_TIMEOUT_S)
        if not self._thread.is_alive():
            self._loop.close()

    def close(self) -> None:
        with contextlib.suppress(Exception):  # a viewer stuck mid-close must not keep the run from ending
            asyncio.run_coroutine_threadsafe(self._shutdown(), self._loop).result(FRONT_TIMEOUT_S)
        self._stop_loop()

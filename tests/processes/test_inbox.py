"""The recorder's inbox over a real router: payloads in arrival order, no more held than its limit,
and closing it while a sample waits for room does not hang."""

from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Iterator

import pytest
import zenoh

from auvform.processes import recorder_process
from auvform.processes.recorder_process import Inbox
from auvform.processes.router_process import spawn_router
from auvform.transport.zenoh_session import open_session, reliable_publisher


@pytest.fixture
def endpoint() -> Iterator[str]:
    proc, endpoint = spawn_router()
    try:
        yield endpoint
    finally:
        proc.terminate()
        proc.wait(timeout=10)


@pytest.fixture
def sessions(endpoint: str) -> Iterator[tuple[zenoh.Session, zenoh.Session, str]]:
    """A sending and a receiving session through the router, and a key prefix of this test's own."""
    sender = open_session("client", connect=[endpoint])
    receiver = open_session("client", connect=[endpoint])
    try:
        yield sender, receiver, f"test-inbox-{uuid.uuid4().hex[:8]}"
    finally:
        sender.close()
        receiver.close()


def _routed(inbox: Inbox, pub: zenoh.Publisher) -> None:
    """Put a probe until the inbox has one: the router then routes the publisher's key to it."""
    deadline = time.monotonic() + 10
    while (item := inbox.get(timeout=0.1)) is None:
        assert time.monotonic() < deadline, "the router never routed the key"
        pub.put(b"probe")
    while item is not None:  # the probes still on their way
        item = inbox.get(timeout=0.3)


def test_a_full_inbox_holds_its_limit_and_gives_every_payload_in_order(
        sessions: tuple[zenoh.Session, zenoh.Session, str], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(recorder_process, "INBOX_LIMIT_BYTES", 4000)
    sender, receiver, prefix = sessions
    inbox = Inbox(receiver, {"telemetry": f"{prefix}/telemetry/*", "events": f"{prefix}/events"})
    try:
        pub = reliable_publisher(sender, f"{prefix}/telemetry/f1")
        _routed(inbox, pub)
        payloads = [bytes([i]) * (1000 + i) for i in range(40)]
        done = threading.Event()

        def send() -> None:
            for p in payloads:
                pub.put(p)
            done.set()

        thread = threading.Thread(target=send, daemon=True)
        thread.start()
        time.sleep(1.0)
        # Nobody takes: the inbox holds its limit (the fourth payload reaches it), the rest waits in
        # Zenoh's queues.
        assert len(inbox._items) == 4
        got = []
        while len(got) < len(payloads) and (item := inbox.get(timeout=5.0)) is not None:
            got.append(item)
        assert [(topic, key) for topic, key, _ in got] == [("telemetry", f"{prefix}/telemetry/f1")] * 40
        assert [data for _, _, data in got] == payloads
        assert done.wait(5.0)
        assert inbox.get(timeout=0.05) is None
    finally:
        inbox.close()


def test_closing_a_full_inbox_while_a_sample_waits_for_room_returns(
        sessions: tuple[zenoh.Session, zenoh.Session, str], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(recorder_process, "INBOX_LIMIT_BYTES", 2)
    sender, receiver, prefix = sessions
    inbox = Inbox(receiver, {"events": f"{prefix}/events"})
    pub = reliable_publisher(sender, f"{prefix}/events")
    _routed(inbox, pub)
    for i in range(5):
        pub.put(bytes([i]))
    deadline = time.monotonic() + 5
    while len(inbox._items) < 2:
        assert time.monotonic() < deadline, "the samples never arrived"
        time.sleep(0.02)
    time.sleep(0.3)  # the third sample's callback is now waiting for room
    closer = threading.Thread(target=inbox.close, daemon=True)
    closer.start()
    closer.join(timeout=10)
    assert not closer.is_alive(), "close() hung on a callback waiting for room"

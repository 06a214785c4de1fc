"""Frames put back in send order across a lost stretch, and replayed by a real sender over Zenoh."""

from __future__ import annotations

import threading
import time

import pytest

from auvform.messages import AcousticFrame
from auvform.processes.router_process import spawn_router
from auvform.transport.frame_replay import InOrder, SentFrames, frame_number, request_replay
from auvform.transport.zenoh_session import open_session


def _frame(n: int) -> AcousticFrame:
    return AcousticFrame(1, n & 0xFFFF, n * 0.1, float(n), 0.0, 0.0, 0.0)


def test_frame_number_unwraps_the_16_bit_sequence_around_the_expected_number() -> None:
    assert frame_number(5, 5) == 5
    assert frame_number(7, 5) == 7
    assert frame_number(3, 5) == 3  # already taken
    assert frame_number(2, 65534) == 65538  # wrapped
    assert frame_number(65535, 65537) == 65535


@pytest.mark.parametrize("first", [0, 65530])  # the second one wraps the 16-bit seq
def test_live_and_replayed_frames_in_any_overlap_are_taken_once_in_send_order(first: int) -> None:
    # Every case for up to 12 frames: live frames come with a lost stretch [a, b); the replay from
    # the first missing one then brings everything from a on (some of it a second time) while the
    # live frames from `live` on still come after it.
    for n in range(1, 13):
        for a in range(n):
            for b in range(a + 1, n + 1):
                for live in range(b, n + 1):
                    numbers = [*range(a), *range(b, live), *range(a, n), *range(live, n)]
                    order = InOrder()
                    frames: list[AcousticFrame] = []
                    for i in numbers:
                        order.take(_frame(first + i), first + len(frames), frames)
                    assert [f.x for f in frames] == [float(first + i) for i in range(n)], (n, a, b, live)
                    assert order.waiting == 0


def test_frames_after_a_gap_wait_for_it() -> None:
    order = InOrder()
    frames: list[AcousticFrame] = []
    order.take(_frame(0), 0, frames)
    order.take(_frame(2), 1, frames)
    assert len(frames) == 1 and order.waiting == 1
    order.take(_frame(1), 1, frames)
    assert [f.seq for f in frames] == [0, 1, 2]


def test_a_sender_replays_the_frames_it_sent_from_the_number_asked() -> None:
    router, endpoint = spawn_router()
    sender = open_session("client", connect=[endpoint])
    receiver = open_session("client", connect=[endpoint])
    try:
        sent = SentFrames(sender, "test/replay/medium/a")
        for i in range(10):
            sent.add(_frame(i).encode())
        got: list[AcousticFrame] = []
        done = threading.Event()

        def on_frame(data: bytes) -> None:
            got.append(AcousticFrame.decode(data))
            if len(got) == 6:
                done.set()

        deadline = time.monotonic() + 30
        while not done.is_set() and time.monotonic() < deadline:  # until the queryable is known
            got.clear()
            request_replay(receiver, "test/replay/medium/a", 4, on_frame)
            done.wait(0.5)
        assert [f.seq for f in got] == [4, 5, 6, 7, 8, 9]
        part: list[bytes] = []
        request_replay(receiver, "test/replay/medium/a", 2, part.append, stop=5)
        unsent: list[bytes] = []
        request_replay(receiver, "test/replay/medium/a", 10, unsent.append, stop=12)
        # A marker: a request for a frame that was sent, made after the one for unsent frames, to the
        # same queryable over the same link; once its answer is here, the earlier one's would be too.
        marker: list[bytes] = []
        request_replay(receiver, "test/replay/medium/a", 9, marker.append, stop=10)
        deadline = time.monotonic() + 10
        while (len(part) < 3 or not marker) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert [AcousticFrame.decode(d).seq for d in part] == [2, 3, 4]
        assert [AcousticFrame.decode(d).seq for d in marker] == [9]
        assert unsent == []  # not sent yet: nothing to answer
        sent.close()
    finally:
        sender.close()
        receiver.close()
        router.kill()
        router.wait()

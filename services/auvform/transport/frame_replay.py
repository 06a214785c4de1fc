"""Frames lost between two agents (a router restart) are sent again on request, and taken once each.

Zenoh drops what is published while a client has no router, so a lockstep receiver could wait for a
frame the schedule says was sent but which never comes. Each agent therefore keeps every frame it
sent (26 bytes each: an hour of 10 Hz frames is under 3 MB) and answers queries for them on its
replay key; a receiver that has waited REPLAY_AFTER_S for frames asks the sender for every frame it
has sent from the first one the receiver lacks. A sender that has not sent that one yet (the usual
reason for a wait: it is behind) has nothing to answer, so asking costs next to nothing. A frame's
number in its sender's sequence follows from its 16-bit `seq` and the number the receiver expects
next, so frames that come twice (replayed and live) are taken once, and frames that come after a
gap wait until the gap is filled: the receiver sees every sender's frames exactly once and in send
order, as without a restart.

Replay is only for lockstep, whose receivers count frames. Realtime uses frames as they come: a frame
lost there is lost (as a modem would lose it).
"""

from __future__ import annotations

from collections.abc import Callable

import zenoh

from auvform.messages import AcousticFrame, encode_frames, split_frames

# How long a receiver waits without progress before asking a sender for the frames it lacks.
REPLAY_AFTER_S = 0.5
# How long a replay query may take (then the next one is sent after REPLAY_AFTER_S).
REPLAY_TIMEOUT_S = 2.0

_SEQ_MOD = 1 << 16


def frame_number(seq: int, expected: int) -> int:
    """The number in its sender's sequence of a frame carrying `seq`, when `expected` is the number
    the receiver takes next: the nearest number with those low 16 bits (less than `expected`: a
    frame already taken)."""
    ahead = (seq - expected) % _SEQ_MOD
    return expected + ahead if ahead < _SEQ_MOD // 2 else expected + ahead - _SEQ_MOD


class InOrder:
    """One sender's frames put back in send order: each number taken once, none before the gap
    before it has been filled."""

    def __init__(self) -> None:
        self._early: dict[int, AcousticFrame] = {}

    def take(self, frame: AcousticFrame, expected: int, frames: list[AcousticFrame]) -> None:
        """Append to `frames` what can be taken now, from number `expected` on: nothing for a
        duplicate or for a frame after a gap (kept until the gap is filled)."""
        if not self._early and frame.seq == expected & (_SEQ_MOD - 1):
            frames.append(frame)  # the usual case, first: the next frame, no gap
            return
        n = frame_number(frame.seq, expected)
        if n < expected:
            return
        self._early.setdefault(n, frame)
        while expected in self._early:
            frames.append(self._early.pop(expected))
            expected += 1

    @property
    def waiting(self) -> int:
        """Frames held until a gap before them is filled."""
        return len(self._early)


class SentFrames:
    """The frames one agent has sent, kept to be sent again on request (its replay queryable)."""

    def __init__(self, session: zenoh.Session, replay_key: str) -> None:
        self._frames: list[bytes] = []
        self._queryable = session.declare_queryable(replay_key, self._on_query)

    def add(self, data: bytes) -> None:
        """Keep a frame just sent (or held to be sent: it may be replayed before it goes out)."""
        self._frames.append(data)

    def _on_query(self, query: zenoh.Query) -> None:
        try:
            start = int(query.parameters.get("from") or 0)
            stop = int(query.parameters.get("to") or len(self._frames))
        except ValueError:
            return  # not one of ours: nothing to answer
        if 0 <= start < min(stop, len(self._frames)):
            query.reply(query.key_expr, encode_frames(self._frames[start:stop]))

    def close(self) -> None:
        """Stop answering replay queries."""
        self._queryable.undeclare()


def request_replay(session: zenoh.Session, replay_key: str, start: int,
                   on_frame: Callable[[bytes], None], stop: int | None = None) -> None:
    """Ask a sender for its frames `start` to `stop - 1` (None: all it has from `start`); each comes
    to `on_frame` (on a Zenoh thread) as its wire bytes, like a frame heard on the medium."""

    def on_reply(reply: zenoh.Reply) -> None:
        if reply.ok is None:
            return
        for data in split_frames(reply.ok.payload.to_bytes()):
            on_frame(data)

    selector = f"{replay_key}?from={start}" + ("" if stop is None else f";to={stop}")
    session.get(selector, on_reply, timeout=REPLAY_TIMEOUT_S)

"""The medium of a vehicle over Zenoh: its modem's frames out on its medium key, everyone else's in.

An agent process publishes its pose only as acoustic frames on `RunKeys.medium(id)` and learns the
others' poses only from the frames it takes here, through the `Medium` (lockstep) or `LiveMedium`
(realtime) protocol of `comms.receiver`.

The subscriber's callback only stores each frame's bytes (callbacks run on Zenoh's threads and must
take the GIL: with 16 vehicles an agent hears thousands of frames). Frames are checked on the
agent's own thread when it takes them, in arrival order, so a malformed payload on a vehicle's key
is dropped without shifting the count of that vehicle's frames; taken frames are then forgotten.

Lockstep counts every sender's frames: they are taken once each, in send order, and lost ones are
asked for again (`transport.frame_replay`). A lockstep receiver waits for a sender's frames however
long it takes, until it is told the sender is lost (`mark_dead`) or it is stopping. Realtime takes
frames as they come.

Lockstep may also hold the frames it sends and publish them together, in one message
(`messages.encode_frames`), instead of one message per frame: with 16 vehicles and one frame per
tick, Zenoh's per-message work, not the ticks, was what a run's CPU went to. Holding never changes
a result (a receiver cannot tell a held frame from one slow on the network; frames are ingested by
their send time, not when they arrive), only who waits how long. It cannot deadlock, whatever is
held and for how long, because a medium publishes what it holds (`flush`) before its agent blocks:
before it waits for a frame here (`frames`), and before it reports a window done and waits for the
next grant (the agent's loop). So an agent that holds frames is one that is running; it runs at
most to the end of its window, and then it flushes. If agents were ever all blocked, none would hold
anything, every frame sent would be out, and the agents would be in a state the protocol without
holding reaches when the network is slow, from which it is live (it waits for frames and grants
however late they come). What to hold is then only a question of speed: the agent holds a window's
frames when no other receiver can take them inside the window (`Receiver.takes_inside_window`),
or when its own receiver never waits inside the window (the leader, under `ScheduledHearing`). A
held frame is kept for replays from the moment it is sent (`SentFrames`), as any other.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping

import zenoh

from auvform.messages import FRAME_BATCH_MARKER, AcousticFrame, MessageError, encode_frames, split_frames
from auvform.transport.frame_replay import REPLAY_AFTER_S, InOrder, SentFrames, request_replay
from auvform.transport.keys import RunKeys
from auvform.transport.zenoh_session import reliable_publisher

# Lockstep: how often a receiver that waits for a sender's frames says so (it waits until it is told
# the sender is lost; lost frames are replayed meanwhile, see transport.frame_replay).
FRAME_NOTE_S = 30.0
# Taken frames are dropped from the store in chunks of at least this many per sender.
PRUNE_FRAMES = 256


class ZenohMedium:
    """One vehicle's acoustic medium over Zenoh: the frames it sends, and those of every other modem."""

    def __init__(self, session: zenoh.Session, keys: RunKeys, vehicle_id: str,
                 addresses: Mapping[str, int], *, lockstep: bool, stopping: threading.Event,
                 note: Callable[[str], None]) -> None:
        """`addresses`: the modem address of every vehicle of the run, this one's included.

        `stopping`: once set, waits for frames give up (`frames`). `note` is told of long waits.
        """
        self.keys = keys
        self.session = session
        self.stopping = stopping
        self.note = note
        self.rejected = 0  # malformed frames, and payloads on keys of no vehicle
        self._lock = threading.RLock()  # a replay's reply may come while this thread holds it
        self._frames_arrived = threading.Condition(self._lock)
        self._others = {address: vid for vid, address in addresses.items() if vid != vehicle_id}
        self._addresses = dict(addresses)
        self._arrived: dict[int, list[bytes]] = {a: [] for a in self._others}  # appended by the callback
        # The well-formed frames, decoded; _base is the send number of the first one still held.
        self._frames: dict[int, list[AcousticFrame]] = {a: [] for a in self._others}
        self._base = dict.fromkeys(self._others, 0)
        self._waiting_for = -1  # the address whose frames the agent's thread is waiting for
        self._in_order = {a: InOrder() for a in self._others} if lockstep else None
        self.sent = SentFrames(session, keys.medium_replay(vehicle_id)) if lockstep else None
        self._dead: set[int] = set()
        # Lockstep: while set, frames sent are held until `flush` (module docstring); the agent sets
        # it window by window.
        self.hold = False
        self._held: list[bytes] = []
        self.pub = reliable_publisher(session, keys.medium(vehicle_id), express=True)
        # Not our own frames back: a session delivers what it publishes to its own matching subscribers.
        self._sub = session.declare_subscriber(keys.medium_all(), self._on_frame,
                                               allowed_origin=zenoh.Locality.REMOTE)

    def send_frame(self, data: bytes) -> None:
        """Put one of our modem's frames on the medium, or hold it (`hold`); kept for replays."""
        if self.sent is not None:
            self.sent.add(data)
            if self.hold:
                self._held.append(data)
                return
        self.pub.put(data)

    def flush(self) -> None:
        """Publish the frames held, in one message (before the agent blocks: module docstring)."""
        if self._held:
            self.pub.put(encode_frames(self._held))
            self._held = []

    def _on_frame(self, sample: zenoh.Sample) -> None:
        address = self._addresses.get(str(sample.key_expr).rsplit("/", 1)[-1])
        if address not in self._arrived:
            if address is None:
                self.rejected += 1
            return
        data = sample.payload.to_bytes()
        if data and data[0] == FRAME_BATCH_MARKER:
            self._arrived[address].extend(split_frames(data))
            self._notify(address)
        else:
            self._arrive(address, data)

    def _arrive(self, address: int, data: bytes) -> None:
        self._arrived[address].append(data)
        self._notify(address)

    def _notify(self, address: int) -> None:
        if self._waiting_for == address:
            with self._lock:
                self._frames_arrived.notify()

    def _check_arrivals(self, address: int, until: int | None = None) -> None:
        """Move the new arrivals of `address` that are well-formed frames of it to its frames, up to
        frame number `until` (exclusive; None: all). The rest stay undecoded: with 16 vehicles on a
        perfect channel a window's frames of every sender arrive well before they are taken, and
        their bytes take a quarter of the memory their decoded frames would."""
        arrived, frames = self._arrived[address], self._frames[address]
        in_order = None if self._in_order is None else self._in_order[address]
        base = self._base[address]
        n = len(arrived)  # the callback may append more meanwhile: those stay for the next call
        i = 0
        while i < n and (until is None or base + len(frames) < until):
            data = arrived[i]
            i += 1
            try:
                frame = AcousticFrame.decode(data)
            except MessageError:
                self.rejected += 1
                continue
            if frame.sender != address:  # a frame must come from the modem whose key it is on
                self.rejected += 1
                continue
            if in_order is None:
                frames.append(frame)
            else:
                in_order.take(frame, base + len(frames), frames)
        del arrived[:i]

    def _forget_before(self, address: int, count: int) -> None:
        """Drop the stored frames of `address` before number `count`: they have been taken."""
        n = count - self._base[address]
        if n >= PRUNE_FRAMES:
            del self._frames[address][:n]
            self._base[address] = count

    def _gone(self, address: int) -> bool:
        """Whether the sender has been declared lost."""
        return address in self._dead

    def mark_dead(self, address: int) -> None:
        """A sender is gone: stop waiting for frames it will never send."""
        with self._lock:
            self._dead.add(address)
            self._frames_arrived.notify_all()

    def stop(self) -> None:
        """Stop waiting for frames at once (this vehicle is stopping)."""
        self.stopping.set()
        with self._lock:
            self._frames_arrived.notify_all()

    def frames(self, address: int, start: int, stop: int) -> list[AcousticFrame] | None:
        """Frames `start` to `stop - 1` of `address` (the agent's Medium), waiting for those on their way.

        The sender may be behind: this wait is how agents keep the channel's lookahead inside a long
        window. After REPLAY_AFTER_S without a frame it asks the sender for the ones it lacks (lost
        while the router was down, or while the sender was unreachable). A sender declared lost
        (`mark_dead`) is not waited for; any other is, however long it takes (said every
        FRAME_NOTE_S). None once stopping: the sender may be stopped too, or the router gone, and a
        stopped agent must end (the tick that needed the frames is not stepped).
        """
        self._check_arrivals(address, stop)
        frames = self._frames[address]
        base = self._base[address]
        if base + len(frames) < stop and not self._gone(address):
            self.flush()  # before blocking (module docstring)
            started = progress_at = noted_at = time.monotonic()
            with self._lock:
                self._waiting_for = address
                try:
                    while base + len(frames) < stop and not self._gone(address):
                        if self.stopping.is_set():
                            return None
                        now = time.monotonic()
                        if now - noted_at > FRAME_NOTE_S:
                            self.note(f"waiting {now - started:.0f} s for frames of {self._others[address]}")
                            noted_at = now
                        if now - progress_at > REPLAY_AFTER_S:
                            self._request_replay(address, base + len(frames))
                            progress_at = now
                        if not self._arrived[address]:
                            self._frames_arrived.wait(timeout=0.05)
                        have = len(frames)
                        self._check_arrivals(address, stop)
                        if len(frames) > have:
                            progress_at = time.monotonic()
                finally:
                    self._waiting_for = -1
        out = frames[start - base:stop - base]
        # The receiver takes each frame once, in order (`Receiver.take`): those returned are done with.
        self._forget_before(address, start + len(out))
        return out

    def _request_replay(self, address: int, start: int) -> None:
        # Everything from the first frame lacking: a restart loses a run of frames, and a receiver
        # that asked only for what this tick needs would get them one tick (and one wait) at a time.
        key = self.keys.medium_replay(self._others[address])
        request_replay(self.session, key, start, lambda data: self._arrive(address, data))

    def take_arrived(self) -> list[AcousticFrame]:
        """Realtime: every frame that arrived since the last call, in (sender, arrival) order."""
        out: list[AcousticFrame] = []
        for address in sorted(self._others):
            self._check_arrivals(address)
            frames = self._frames[address]
            out.extend(frames)
            self._base[address] += len(frames)
            frames.clear()
        return out

    def close(self) -> None:
        """Stop answering replays and hearing frames."""
        self.flush()
        if self.sent is not None:
            self.sent.close()
        self._sub.undeclare()

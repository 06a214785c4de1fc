"""The medium of an in-process run: the frames every modem sent, held as Python objects.

Every agent of the run lives in one process, so a frame travels by being appended to its sender's
list; a receiver takes frames by their numbers in that list (the `Medium` of `comms.receiver`). A
frame not sent yet is answered with None, and the run engine (`auvform.in_process`) steps the
sender first.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from auvform.messages import AcousticFrame


class FrameStore:
    """The medium of an in-process run: every frame sent so far, per sender address, in send order."""

    def __init__(self, n_addresses: int) -> None:
        self.sent: list[list[AcousticFrame]] = [[] for _ in range(n_addresses)]

    def sender(self, address: int) -> Callable[[bytes], None]:
        """The `send` callback of the agent with modem `address` (frames are decoded once, here)."""
        frames = self.sent[address]
        return lambda data: frames.append(AcousticFrame.decode(data))

    def frames(self, address: int, start: int, stop: int) -> Sequence[AcousticFrame] | None:
        """Frames `start` to `stop` (exclusive) of the sender at `address`; None until all were sent."""
        have = self.sent[address]
        return have[start:stop] if len(have) >= stop else None

    def counts(self) -> dict[int, int]:
        """Frames sent so far, per sender address."""
        return {address: len(frames) for address, frames in enumerate(self.sent)}

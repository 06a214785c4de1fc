"""Shared fixtures of the comms tests."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from auvform.comms.modem import Modem
from auvform.messages import AcousticFrame


def ingest(modem: Modem, data: bytes, now: float, own_x: float, own_y: float, own_z: float) -> float | None:
    """Give `modem` a frame heard on the medium as the product does: the transport decodes the bytes
    (`AcousticFrame.decode`, raising MessageError for garbage), the receiver hands the frame to
    `Modem.ingest_frame`. Returns what `ingest_frame` returns."""
    return modem.ingest_frame(AcousticFrame.decode(data), now, own_x, own_y, own_z)


@pytest.fixture(name="ingest")
def ingest_fixture() -> Callable[[Modem, bytes, float, float, float, float], float | None]:
    """The frame feeder (see `ingest` above)."""
    return ingest

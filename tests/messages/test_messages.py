"""Message formats: the acoustic frame round-trips and rejects garbage; JSON messages validate."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from auvform.messages import (
    FRAME_BYTES,
    TRUTH_DTYPE,
    AcousticFrame,
    BatchKind,
    FormationCommand,
    Grant,
    MessageError,
    decode_batch,
    decode_grant,
    decode_report,
    encode_batch,
    encode_json,
)


def test_frame_round_trip_and_size() -> None:
    f = AcousticFrame(sender=3, seq=70000, t_tx=123.4, x=1.5, y=-2.25, z=10.0, psi=-3.0)
    data = f.encode()
    assert len(data) == FRAME_BYTES == 26
    g = AcousticFrame.decode(data)
    assert (g.sender, g.seq, g.t_tx) == (3, 70000 & 0xFFFF, 123.4)
    assert g.x == 1.5 and g.y == -2.25 and g.psi == pytest.approx(-3.0, abs=1e-6)


@pytest.mark.parametrize("garbage", [b"", b"hello", bytes(26), b"\x01" * 26])
def test_garbage_frames_are_rejected(garbage: bytes) -> None:
    with pytest.raises(MessageError):
        AcousticFrame.decode(garbage)


def test_a_flipped_bit_is_caught() -> None:
    data = bytearray(AcousticFrame(1, 2, 3.0, 4.0, 5.0, 6.0, 0.1).encode())
    data[10] ^= 0x04
    with pytest.raises(MessageError, match="checksum"):
        AcousticFrame.decode(bytes(data))


def test_batch_round_trip_and_size_check() -> None:
    rows = np.zeros(3, dtype=TRUTH_DTYPE)
    rows["t"] = [0.0, 0.1, 0.2]
    data = encode_batch(BatchKind.TRUTH, 2, rows)
    kind, vehicle, back = decode_batch(data)
    assert kind == BatchKind.TRUTH and vehicle == 2 and np.array_equal(back, rows)
    with pytest.raises(MessageError):
        decode_batch(data[:-1])
    with pytest.raises(MessageError):
        decode_batch(b"nonsense-bytes")


def test_compressed_batch_round_trip_and_checks() -> None:
    rows = np.zeros(500, dtype=TRUTH_DTYPE)
    rows["t"] = np.arange(500) * 0.1
    data = encode_batch(BatchKind.TRUTH, 2, rows, compress=True)
    assert len(data) < len(encode_batch(BatchKind.TRUTH, 2, rows))
    kind, vehicle, back = decode_batch(data)
    assert kind == BatchKind.TRUTH and vehicle == 2 and back.tobytes() == rows.tobytes()
    for bad in (data[:-1], data + b"x", data[:12] + bytes(len(data) - 12)):
        with pytest.raises(MessageError):
            decode_batch(bad)


def _truth_rows(n: int) -> np.ndarray:
    rows = np.zeros(n, dtype=TRUTH_DTYPE)
    rows["t"] = np.arange(n) * 0.1
    rows["x"] = np.sin(np.arange(n))
    return rows


@given(compress=st.booleans(), where=st.floats(0.0, 1.0, exclude_max=True), flip=st.integers(1, 255))
def test_a_batch_with_any_byte_changed_is_refused(compress: bool, where: float, flip: int) -> None:
    # What a corrupted transport delivers must never reach a log as rows, whichever byte it changed
    # (rows included, where no other check of the format would notice).
    data = bytearray(encode_batch(BatchKind.TRUTH, 2, _truth_rows(40), compress=compress))
    data[int(where * len(data))] ^= flip
    with pytest.raises(MessageError):
        decode_batch(bytes(data))


def test_a_batch_whose_tail_is_another_batch_is_refused() -> None:
    # As Zenoh delivered one: the first 30412 bytes its own, the rest the start of another vehicle's batch.
    own = encode_batch(BatchKind.TRUTH, 9, _truth_rows(200))
    other = encode_batch(BatchKind.TRUTH, 5, _truth_rows(200)[::-1].copy())
    spliced = own[:-2400] + other[:2400]
    assert len(spliced) == len(own)
    with pytest.raises(MessageError, match="checksum"):
        decode_batch(spliced)


def test_grant_round_trip_with_commands() -> None:
    g = Grant(window=4, tick_start=10, tick_end=20, frames_sent={0: 3},
              commands=[FormationCommand(t=1.0, follower="f1", l_d=2.0, alpha_d=1.5, leader="leader")])
    assert decode_grant(encode_json(g)) == g


@pytest.mark.parametrize("payload", [b"\xff\xfe", b"[]", b'{"window": "x"}', b'{"window": 1}',
                                     b'{"window":1,"vehicle":"a","tick":1,"frames_sent":0,"x":"nan",'
                                     b'"y":0,"z":0,"psi":0}'])
def test_garbage_reports_are_rejected(payload: bytes) -> None:
    with pytest.raises(MessageError):
        decode_report(payload)


def test_a_batch_of_frames_splits_into_its_frames_and_a_lone_frame_is_itself() -> None:
    from auvform.messages import encode_frames, split_frames

    plain = AcousticFrame(1, 7, 1.0, 2.0, 3.0, 4.0, 0.5).encode()
    with_origin = AcousticFrame(2, 8, 1.5, 2.0, 3.0, 4.0, 0.5, origin=(1.0, 2.0, 3.0)).encode()
    assert encode_frames([plain]) == plain
    assert split_frames(plain) == [plain]
    batch = encode_frames([plain, with_origin, plain])
    assert split_frames(batch) == [plain, with_origin, plain]
    # Lengths that run past the end: the frames before, then the rest as one payload that fails.
    cut = split_frames(batch[:-3])
    assert cut[:2] == [plain, with_origin]
    with pytest.raises(MessageError):
        AcousticFrame.decode(cut[2])
    assert split_frames(b"") == [b""]

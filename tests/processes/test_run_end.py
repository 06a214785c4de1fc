"""When the recorder may finish, and what it tells of the telemetry that never arrived (RunEnd)."""

from __future__ import annotations

import time

import pytest

from auvform.messages import EventKind, MissionEvent, WindowReport, decode_report, encode_json
from auvform.processes import recorder_process
from auvform.processes.recorder_process import Item, RunEnd, take_the_rest


def _final(vid: str, batches: int = -1) -> WindowReport:
    return WindowReport(window=-1, vehicle=vid, tick=600, frames_sent=3, x=0.0, y=0.0, z=0.0, psi=0.0,
                        telemetry_batches=batches)


def test_the_batches_a_final_report_announces_and_the_log_lacks_are_missing() -> None:
    end = RunEnd({"L", "f1", "f2", "f3"}, grace_s=5.0)
    for rep in (_final("L", 5), _final("f1", 4), _final("f2")):  # f2: an agent that does not count
        assert end.on_report(decode_report(encode_json(rep)))
    assert not end.on_report(WindowReport(window=3, vehicle="f3", tick=200, frames_sent=1, x=0.0, y=0.0,
                                          z=0.0, psi=0.0))
    # f3 sent no final report, f2 announced nothing: neither can be missing anything.
    assert end.missing_batches({"L": 5, "f1": 2}) == {"f1": 2}
    assert end.missing_batches({"L": 5, "f1": 4}) == {}
    assert end.missing_batches({"L": 6, "f1": 4}) == {}  # more than announced is not missing
    assert end.missing_batches({}) == {"L": 5, "f1": 4}
    # A vehicle the mission service declared lost is known to be incomplete: not counted again.
    end.on_event(MissionEvent(t=30.0, kind=EventKind.VEHICLE_LOST, vehicle="f1"))
    assert end.missing_batches({}) == {"L": 5}


def test_only_a_final_report_carries_a_batch_count_on_the_wire() -> None:
    assert b"telemetry_batches" not in encode_json(_final("L"))
    assert decode_report(encode_json(_final("L", 7))).telemetry_batches == 7


class _Inbox:
    """What arrives after the run's end, then silence (each `get` returns at once)."""

    def __init__(self, items: list[Item]) -> None:
        self.items = items
        self.quiet_gets = 0

    def get(self, timeout: float) -> Item | None:
        if self.items:
            return self.items.pop(0)
        self.quiet_gets += 1
        return None


@pytest.mark.parametrize("announced", [3, 4], ids=["all-arrived", "one-never-comes"])
def test_after_the_end_the_recorder_waits_only_for_batches_that_have_not_arrived(monkeypatch, announced):
    """The last batches may sit in the backlog, not written yet: they have arrived, and the recorder
    must not wait FINISH_GRACE_S for them (it did, on every run whose backlog was not empty)."""
    monkeypatch.setattr(recorder_process, "FINISH_GRACE_S", 0.5)
    held = [("telemetry", "run/telemetry/f1", b"1"), ("telemetry", "run/telemetry/f1", b"2")]
    written: list[Item] = []
    inbox = _Inbox([("telemetry", "run/telemetry/f1", b"3")])

    def write_held() -> None:
        written.extend(held)
        held.clear()

    started = time.monotonic()
    take_the_rest(inbox, held.append, write_held, lambda: len(written) < announced, lambda: False)
    assert len(written) == 3 and held == []
    if announced == 3:
        assert inbox.quiet_gets == 1  # the first quiet moment ends it
    else:
        assert inbox.quiet_gets > 1 and time.monotonic() - started >= 0.5

"""The recorder's backlog: telemetry is held back and written in bursts (no Zenoh needed)."""

from __future__ import annotations

import os
import threading

import pytest

from auvform.processes import recorder_process
from auvform.processes.recorder_process import _Backlog


def test_backlog_is_due_after_flush_s_and_keeps_arrival_order(monkeypatch: pytest.MonkeyPatch) -> None:
    now = [100.0]
    monkeypatch.setattr(recorder_process.time, "monotonic", lambda: now[0])
    backlog = _Backlog(flush_s=2.0)
    assert not backlog.due(stopped=False)  # nothing held
    for i in range(3):
        backlog.add(("telemetry", "k/leader", bytes([i])))
    now[0] += 1.9
    assert not backlog.due(stopped=False)
    assert backlog.due(stopped=True)  # at the run's end, at once
    now[0] += 0.2
    assert backlog.due(stopped=False)
    assert [item[2] for item in backlog.take()] == [b"\x00", b"\x01", b"\x02"]
    assert not backlog.due(stopped=True)  # taken: empty, and the interval starts again
    backlog.add(("telemetry", "k/leader", b"x"))
    assert not backlog.due(stopped=False)


def test_backlog_is_due_when_it_holds_too_much(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(recorder_process, "BACKLOG_LIMIT_BYTES", 10)
    backlog = _Backlog(flush_s=60.0)
    backlog.add(("telemetry", "k", b"123456789"))
    assert not backlog.due(stopped=False)
    backlog.add(("telemetry", "k", b"0"))
    assert backlog.due(stopped=False)


def test_the_writing_thread_idles_during_the_run_and_gets_normal_priority_back_after_it() -> None:
    seen: list[int] = []

    def writer() -> None:
        recorder_process.background_priority()
        seen.append(os.sched_getscheduler(0))
        recorder_process.normal_priority()
        seen.append(os.sched_getscheduler(0))

    thread = threading.Thread(target=writer)
    thread.start()
    thread.join()
    assert seen == [os.SCHED_IDLE, os.SCHED_OTHER]
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # a thread's policy: the caller's is untouched

"""A service with a stop deadline ends that long after SIGTERM even when its work does not return."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

HANGS_AFTER_SIGTERM = """
import os, signal, time
from auvform.processes.common import StopFlag
stop = StopFlag(exit_after_s=0.5, role="svc")
os.kill(os.getpid(), signal.SIGTERM)
assert stop.event.wait(10)
time.sleep(60)  # a call that never returns
"""

# The main thread blocked in a native call that signals do not interrupt (as a Zenoh call can be once
# its router is gone): Python's own handler never runs, only the interpreter's C-level one.
BLOCKED_IN_NATIVE_CODE = """
import ctypes
from auvform.processes.common import StopFlag
stop = StopFlag(exit_after_s=0.5, role="svc")
libc, mutex = ctypes.CDLL(None), ctypes.create_string_buffer(64)  # zeroed: a default mutex
libc.pthread_mutex_lock(mutex)
print("blocking", flush=True)
libc.pthread_mutex_lock(mutex)  # locked already: waits for ever, and no signal interrupts it
"""

# A main thread that waits on the flag's event (it holds the event's lock at times), and a burst of
# signals (a launcher's death sends one, a Ctrl-C in the terminal another, ...).
WAITS_ON_THE_FLAG = """
from auvform.processes.common import StopFlag
stop = StopFlag()
print("waiting", flush=True)
while not stop.event.wait(0.0001):
    pass
print("stopped", flush=True)
"""

ENDS_IN_TIME = """
import os, signal
from auvform.processes.common import StopFlag
stop = StopFlag(exit_after_s=5.0, role="svc")
os.kill(os.getpid(), signal.SIGTERM)
print("clean end")
"""


def test_a_hung_service_exits_at_its_stop_deadline() -> None:
    # timeout: far less than the 60 s the service would otherwise hang.
    res = subprocess.run([sys.executable, "-c", HANGS_AFTER_SIGTERM], capture_output=True, text=True,
                         timeout=30)
    assert res.returncode == 128 + signal.SIGTERM, res.stderr
    assert "[svc] still running 0.5 s after the signal to stop: exiting" in res.stderr
    assert "time.sleep(60)" not in res.stderr and "line 7 in <module>" in res.stderr


def test_a_service_blocked_in_native_code_exits_at_its_stop_deadline_and_says_where() -> None:
    proc = subprocess.Popen([sys.executable, "-c", BLOCKED_IN_NATIVE_CODE], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None and proc.stdout.readline() == "blocking\n"
        time.sleep(0.2)  # inside the second lock
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 128 + signal.SIGTERM, stderr
    assert "[svc] still running 0.5 s after the signal to stop: exiting; where it was:" in stderr
    assert "line 8 in <module>" in stderr  # the second lock, in faulthandler's stack dump


def test_a_burst_of_signals_while_the_main_thread_waits_on_the_flag_stops_it() -> None:
    for _ in range(5):
        proc = subprocess.Popen([sys.executable, "-c", WAITS_ON_THE_FLAG], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        try:
            assert proc.stdout is not None and proc.stdout.readline() == "waiting\n"
            for _ in range(200):
                proc.send_signal(signal.SIGTERM)
            stdout, stderr = proc.communicate(timeout=20)
        finally:
            proc.kill()
        # The loop ended (no deadlock). Signals of the burst still on their way once the interpreter
        # has given SIGTERM back to its default action at exit end it by that signal instead of 0.
        assert stdout == "stopped\n", stderr
        assert proc.returncode in (0, -signal.SIGTERM), stderr


def test_a_service_that_ends_in_time_keeps_its_own_exit() -> None:
    res = subprocess.run([sys.executable, "-c", ENDS_IN_TIME], capture_output=True, text=True, timeout=50)
    assert res.returncode == 0 and res.stdout.strip() == "clean end"
    assert "still running" not in res.stderr

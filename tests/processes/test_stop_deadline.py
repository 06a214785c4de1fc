"""A service with a stop deadline ends that long after SIGTERM even when its work does not return."""

from __future__ import annotations

import signal
import subprocess
import sys

HANGS_AFTER_SIGTERM = """
import os, signal, time
from auvform.processes.common import StopFlag
stop = StopFlag(exit_after_s=0.5, role="svc")
os.kill(os.getpid(), signal.SIGTERM)
assert stop.is_set
time.sleep(60)  # a call that never returns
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


def test_a_service_that_ends_in_time_keeps_its_own_exit() -> None:
    res = subprocess.run([sys.executable, "-c", ENDS_IN_TIME], capture_output=True, text=True, timeout=50)
    assert res.returncode == 0 and res.stdout.strip() == "clean end"
    assert "still running" not in res.stderr

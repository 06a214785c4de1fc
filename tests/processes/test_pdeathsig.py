"""An agent whose router is dead and whose starter dies ends on the SIGTERM the kernel sends it
(`subprocesses.die_with_parent`, Linux PR_SET_PDEATHSIG), however long it would otherwise wait."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import psutil
import pytest
import zenoh

from auvform.processes.router_process import spawn_router
from auvform.transport.keys import RunKeys
from auvform.transport.zenoh_session import open_session

# Starts its argv as `auvsim run` starts its children, prints the child's PID and waits for it.
PARENT = """
import subprocess, sys
from auvform.subprocesses import CHILD_PREEXEC
child = subprocess.Popen(sys.argv[1:], stdin=subprocess.DEVNULL, start_new_session=True,
                         preexec_fn=CHILD_PREEXEC)
print(child.pid, flush=True)
child.wait()
"""
# Far longer than the test waits: without the kernel's SIGTERM the agent waits this long for grants.
GRACE_S = 900
# How long the agent may take to end once its starter is gone (it ends in about a second).
ENDS_WITHIN_S = 30.0


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_an_agent_blocked_on_a_dead_router_ends_when_its_starter_dies(missions_dir: Path,
                                                                         tmp_path: Path) -> None:
    mission = tmp_path / f"mission-{tmp_path.name}.yaml"
    mission.write_text((missions_dir / "formation_change_acoustic.yaml").read_text())
    router, endpoint = spawn_router()
    run_id = f"pdeathsig-{tmp_path.name}"
    alive = threading.Event()
    session = open_session("client", connect=[endpoint])
    sub = session.liveliness().declare_subscriber(
        RunKeys("auvsim", run_id).alive("agent", "f1"),
        lambda s: alive.set() if s.kind == zenoh.SampleKind.PUT else None, history=True)
    agent_argv = [sys.executable, "-m", "auvform.cli", "agent", "--mission", str(mission), "--run-id", run_id,
                  "--connect", endpoint, "--id", "f1", "--set", f"timing.rejoin_grace_s={GRACE_S}"]
    with (tmp_path / "agent.log").open("w") as log:
        parent = subprocess.Popen([sys.executable, "-c", PARENT, *agent_argv], stdout=subprocess.PIPE,
                                  stderr=log, stdin=subprocess.DEVNULL, text=True)
    agent = None
    try:
        assert parent.stdout is not None
        agent = psutil.Process(int(parent.stdout.readline()))
        assert alive.wait(120), (tmp_path / "agent.log").read_text()  # up, waiting for its first grant
        sub.undeclare()
        session.close()
        router.kill()
        router.wait()
        time.sleep(1.0)  # the agent has lost its router and keeps trying to reach it
        assert agent.is_running() and agent.status() != psutil.STATUS_ZOMBIE
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait()
        gone, _ = psutil.wait_procs([agent], timeout=ENDS_WITHIN_S)
        assert gone == [agent], (tmp_path / "agent.log").read_text()
    finally:
        if router.poll() is None:
            router.kill()
            router.wait()
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        if parent.stdout is not None:
            parent.stdout.close()
        if agent is not None and agent.is_running():
            agent.kill()
    # It stopped as on any SIGTERM, not on an error of its own (which it would print).
    assert "error" not in (tmp_path / "agent.log").read_text()

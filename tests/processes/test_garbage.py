"""Garbage on any key of a running mission is dropped and counted, and the run goes on unchanged.

Besides bytes that look like nothing, every control key gets typed garbage: JSON objects with the
right keys in which one field has a wrong type (the grant with `"frames_sent": {"zz": "q"}` killed
agents once).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import orjson
import zenoh

from auvform.analysis.load import load_run
from auvform.config.loader import load_mission
from auvform.messages import (
    AcousticFrame,
    EventKind,
    FormationCommand,
    Grant,
    MessageError,
    MissionEvent,
    StartMessage,
    WindowReport,
    decode_formation_command,
    decode_grant,
    decode_mission_event,
    decode_report,
    decode_start,
    encode_json,
)
from auvform.processes.router_process import spawn_router
from auvform.transport.zenoh_session import open_session

# Payloads that look a little like ours and some that do not look like anything.
GARBAGE = [
    b"",
    b"\x00\xff" * 13,
    b"not a message",
    b'{"window": "soon"}',
    b'{"window":0,"tick_start":0,"tick_end":"x"}',
    b"AUVB\x01\x01\x00\x00\xff\xff\xff\xff",
    AcousticFrame(1, 7, 1.0, 2.0, 3.0, 4.0, 0.5).encode()[:-1],
    b"[1, 2, 3]",
]

# Values of every JSON type; each field of a message gets those its type does not admit.
_WRONG_VALUES = [None, True, -1.5, 7, "x", [], {}, {"zz": "q"}, {"1": "q"}, ["f1", 3], [{"t": "x"}]]


def _typed_garbage(valid: object, decode) -> list[bytes]:
    """`valid` with one field at a time set to each value of a wrong type (checked to be rejected)."""
    base = orjson.loads(encode_json(valid))
    out = []
    for name in base:
        for value in _WRONG_VALUES:
            data = orjson.dumps({**base, name: value})
            try:
                decode(data)
            except MessageError:
                out.append(data)
    assert len(out) >= 3 * len(base)
    return out


def test_garbage_everywhere_is_dropped_and_counted_and_changes_nothing(
    missions_dir: Path, tmp_path: Path, processes_with, auvsim, payloads
) -> None:
    mission = tmp_path / f"garbage-{tmp_path.name}.yaml"
    shutil.copy(missions_dir / "formation_change.yaml", mission)
    args = ["--set", "timing.duration_s=120", "--set", "inflection_points.0.at.t=40",
            "--set", "inflection_points.1.at.t=80"]
    ids = load_mission(mission).ids
    command = FormationCommand(t=50.0, follower="f1", l_d=3.0, alpha_d=1.0, leader="leader", label="x")
    typed = {
        "clock/grant": _typed_garbage(Grant(window=1, tick_start=100, tick_end=200, frames_sent={0: 5, 1: 4},
                                            commands=[command], dropped=["f2"]), decode_grant),
        "clock/start": _typed_garbage(StartMessage(epoch=time.time()), decode_start),
        "events": _typed_garbage(MissionEvent(t=5.0, kind=EventKind.VEHICLE_LOST, vehicle="f2", detail="x",
                                              wall_time=1.0), decode_mission_event),
        **{f"formation/{vid}": _typed_garbage(FormationCommand(t=1.0, follower=vid, l_d=2.0, alpha_d=0.5,
                                                               leader="leader"), decode_formation_command)
           for vid in ids[1:]},
        **{f"clock/report/{vid}": _typed_garbage(WindowReport(window=1, vehicle=vid, tick=100, frames_sent=3,
                                                              x=1.0, y=1.0, z=0.0, psi=0.0), decode_report)
           for vid in ids},
        **{f"clock/final/{vid}": _typed_garbage(WindowReport(window=1, vehicle=vid, tick=100, frames_sent=3,
                                                             x=1.0, y=1.0, z=0.0, psi=0.0), decode_report)
           for vid in ids},
    }
    raw_keys = [f"medium/{vid}" for vid in (*ids, "nobody")] + [f"telemetry/{ids[-1]}", *typed]

    router, endpoint = spawn_router()
    run = None
    try:
        intruder = open_session("client", connect=[endpoint])
        alive: set[str] = set()
        everyone_up = threading.Event()
        want = {f"agent/{vid}" for vid in ids} | {"mission/mission", "recorder/recorder"}

        def on_alive(sample: zenoh.Sample) -> None:
            if sample.kind == zenoh.SampleKind.PUT:
                alive.add("/".join(str(sample.key_expr).split("/")[-2:]))
                if want <= alive:
                    everyone_up.set()

        watch = intruder.liveliness().declare_subscriber("auvsim/*/alive/**", on_alive, history=True)
        out = tmp_path / "run"
        run = subprocess.Popen(
            [sys.executable, "-m", "auvform.cli", "run", str(mission), "--out", str(out), "--quiet",
             "--connect", endpoint, *args],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=os.environ.copy())
        sent = rounds = 0
        try:
            # Garbage goes out once every process of the run is up, for as long as the run goes on.
            while run.poll() is None and not everyone_up.wait(timeout=0.1):
                pass
            while run.poll() is None and sent < 40000:  # bounded, whatever happens to the run
                for key in raw_keys:
                    intruder.put(f"auvsim/*/{key}", GARBAGE[rounds % len(GARBAGE)])
                for key, variants in typed.items():
                    intruder.put(f"auvsim/*/{key}", variants[rounds % len(variants)])
                sent += len(raw_keys) + len(typed)
                rounds += 1
                time.sleep(0.01)
        finally:
            watch.undeclare()
            intruder.close()
        _, stderr = run.communicate(timeout=180)
        assert run.returncode == 0, stderr
        assert everyone_up.is_set() and rounds > 5, (rounds, alive)  # the garbage went out during the run
        counted = [line for line in stderr.splitlines() if "malformed message(s)" in line]
        roles = {line.split("]")[0].strip("[") for line in counted}
        assert {"leader", "f1", "recorder", "mission"} <= roles, stderr
        log = load_run(out / "run.mcap")
        assert not log.truncated
        for vid in ids:
            assert log.truth[vid]["t"][-1] > 119.0
        assert [e.kind for e in log.mission_events if e.kind is not EventKind.JOINED] == [
            EventKind.FORMATION_CHANGE] * 6 + [EventKind.MISSION_END]  # no vehicle lost, no forged event
        assert not log.mission_events[-1].interrupted
        assert log.summary["rejected_messages"] > 0
    finally:
        if run is not None and run.poll() is None:
            run.kill()
        router.terminate()
        router.wait(timeout=10)
    assert processes_with(str(mission)) == []
    # The log is complete: everything but the wall-clock events is what an undisturbed run records.
    calm = auvsim("run", str(mission), "--out", str(tmp_path / "calm"), "--transport", "inproc", *args)
    assert calm.returncode == 0, calm.stderr
    assert payloads(out / "run.mcap") == payloads(tmp_path / "calm" / "run.mcap")

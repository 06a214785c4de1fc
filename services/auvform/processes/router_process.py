"""`auvsim router`: a Zenoh router in a Python session, for runs without an external zenohd.

Port 0 in a listen endpoint (`tcp/127.0.0.1:0`) makes the operating system pick a free port when the
router binds it, so two runs started at once can never pick the same one (choosing a free port first
and binding it later is a race). The router then prints the endpoints it actually listens on, one
`listening ENDPOINT` line each on stdout; `spawn_router` starts a router that way and returns its
endpoint.
"""

from __future__ import annotations

import argparse
import json
import subprocess
from collections.abc import Sequence
from pathlib import Path

import zenoh

from auvform.errors import AuvsimError
from auvform.processes.common import STOP_DEADLINE_S, StopFlag, announce_ready, log, read_ready_line
from auvform.subprocesses import CHILD_PREEXEC, auvsim_argv
from auvform.transport.zenoh_session import make_config

DEFAULT_LISTEN = "tcp/127.0.0.1:7447"
# An automatic port on loopback: what `auvsim run` gives its own router.
LOOPBACK_ANY_PORT = "tcp/127.0.0.1:0"
# The line the router prints on stdout for each endpoint it listens on.
READY_PREFIX = "listening "
# Wall-clock bound on a router's start-up (importing zenoh and binding).
START_TIMEOUT_S = 30.0


def _asks_for_any_port(endpoint: str) -> bool:
    return endpoint.split("#", 1)[0].rsplit(":", 1)[-1] == "0"


def listening_endpoints(session: zenoh.Session) -> list[str]:
    """The endpoints a router session listens on, with the ports the system gave it.

    Read from the router's own admin space (`@/<zid>/router`), which must be enabled.
    """
    zid = str(session.info.zid())
    for reply in session.get(f"@/{zid}/router"):
        if reply.ok is not None:
            return [str(loc) for loc in json.loads(reply.ok.payload.to_bytes())["locators"]]
    raise AuvsimError("the Zenoh router does not report its endpoints")


def main(args: argparse.Namespace) -> int:
    """Entry point of `auvsim router`: print the endpoints, then serve until SIGINT/SIGTERM."""
    stop = StopFlag(exit_after_s=STOP_DEADLINE_S, role="router")
    listen = args.listen or [DEFAULT_LISTEN]
    conf = make_config("router", listen=listen, config_file=args.zenoh_config)
    if any(_asks_for_any_port(e) for e in listen):
        # Reading the port the system chose needs the admin space (read-only).
        conf.insert_json5("adminspace/enabled", "true")
    try:
        session = zenoh.open(conf)
    except Exception as exc:  # zenoh raises its own ZError type
        raise AuvsimError(f"cannot open a Zenoh router session on {', '.join(listen)}: {exc}") from None
    try:
        endpoints = listening_endpoints(session) if any(_asks_for_any_port(e) for e in listen) else listen
        announce_ready([f"{READY_PREFIX}{endpoint}" for endpoint in endpoints])
        log("router", f"listening on {', '.join(endpoints)}")
        while not stop.event.wait(0.5):
            pass
    finally:
        session.close()
    return 0


def spawn_router(listen: Sequence[str] = (LOOPBACK_ANY_PORT,), *, config_file: Path | None = None,
                 stderr=subprocess.DEVNULL, timeout_s: float = START_TIMEOUT_S,
                 ) -> tuple[subprocess.Popen, str]:
    """Start `auvsim router` and wait until it listens; returns the process and its first endpoint.

    The router's own report of where it listens is the only source of the port (see the module
    docstring). The process is in a session of its own (the caller's Ctrl-C handling signals it) and dies with
    the caller.
    """
    argv = auvsim_argv("router")
    for endpoint in listen:
        argv += ["--listen", endpoint]
    if config_file is not None:
        argv += ["--zenoh-config", str(config_file)]
    proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=stderr,
                            start_new_session=True, preexec_fn=CHILD_PREEXEC)
    return proc, _read_endpoint(proc, timeout_s)


def _read_endpoint(proc: subprocess.Popen, timeout_s: float) -> str:
    return read_ready_line(proc, READY_PREFIX, name="the Zenoh router", ready="start listening",
                           timeout_s=timeout_s)

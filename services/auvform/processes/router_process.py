"""`auvsim router`: a Zenoh router in a Python session, for runs without an external zenohd."""

from __future__ import annotations

import argparse

from auvform.processes.common import StopFlag, log
from auvform.transport.zenoh_session import open_session

DEFAULT_LISTEN = "tcp/127.0.0.1:7447"


def main(args: argparse.Namespace) -> int:
    """Entry point of `auvsim router`: serve until SIGINT/SIGTERM."""
    stop = StopFlag()
    listen = args.listen or [DEFAULT_LISTEN]
    session = open_session("router", listen=listen, config_file=args.zenoh_config)
    log("router", f"listening on {', '.join(listen)}")
    try:
        while not stop.event.wait(0.5):
            pass
    finally:
        session.close()
    return 0

"""Opening Zenoh sessions the same way in every process: explicit endpoints, no multicast scouting.

Multicast scouting is unreliable in containers and CI and would let unrelated runs on the machine
find each other, so it is always off; processes reach each other only through the endpoints given.

A client whose router goes away keeps trying to reconnect (Zenoh does that by itself) and declares
its subscribers and liveliness tokens again once it is back; we only make it retry sooner than
Zenoh's default back-off (1 s doubling to 4 s), because every second without a router is a second of
lost simulation data in a realtime run. A configuration file that sets `connect/retry` keeps its own.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import zenoh

from auvform.errors import AuvsimError

# Reconnection back-off of client sessions (see the module docstring).
CLIENT_RETRY = {"period_init_ms": 250, "period_max_ms": 2000, "period_increase_factor": 2}


def make_config(mode: str, *, connect: Sequence[str] = (), listen: Sequence[str] = (),
                config_file: Path | None = None) -> zenoh.Config:
    """A Zenoh configuration for one of our processes (`mode`: client, peer or router)."""
    if config_file is not None:
        try:
            conf = zenoh.Config.from_file(str(config_file))
        except Exception as exc:  # zenoh raises its own ZError type
            raise AuvsimError(f"{config_file}: invalid Zenoh configuration: {exc}") from None
    else:
        conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(mode))
    conf.insert_json5("scouting/multicast/enabled", "false")
    # Our messages are small and go through a router: a shared-memory segment (16 MB per process)
    # would buy nothing and costs every agent that much resident memory.
    conf.insert_json5("transport/shared_memory/enabled", "false")
    if mode == "client" and conf.get_json("connect/retry") == "null":
        conf.insert_json5("connect/retry", json.dumps(CLIENT_RETRY))
    if connect:
        conf.insert_json5("connect/endpoints", json.dumps(list(connect)))
    if listen:
        conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
    return conf


def open_session(mode: str, *, connect: Sequence[str] = (), listen: Sequence[str] = (),
                 config_file: Path | None = None) -> zenoh.Session:
    """Open a session; a failure to reach the endpoints is a user error naming them."""
    conf = make_config(mode, connect=connect, listen=listen, config_file=config_file)
    try:
        return zenoh.open(conf)
    except Exception as exc:
        where = ", ".join([*connect, *listen]) or "(no endpoints)"
        raise AuvsimError(f"cannot open a Zenoh {mode} session on {where}: {exc}") from None


def reliable_publisher(session: zenoh.Session, key: str, *, express: bool = False) -> zenoh.Publisher:
    """A publisher that never drops: simulation data must all arrive (lockstep correctness).

    `express` sends each message at once instead of letting Zenoh batch it with the next ones: for
    the lockstep barrier (grants, reports) and the medium, where latency is the whole cost.
    """
    return session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK,
                                     reliability=zenoh.Reliability.RELIABLE, express=express)

"""Opening Zenoh sessions the same way in every process: explicit endpoints, no multicast scouting.

Multicast scouting is unreliable in containers and CI and would let unrelated runs on the machine
find each other, so it is always off; processes reach each other only through the endpoints given.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import zenoh

from auvform.errors import AuvsimError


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


def reliable_publisher(session: zenoh.Session, key: str) -> zenoh.Publisher:
    """A publisher that never drops: simulation data must all arrive (lockstep correctness)."""
    return session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK,
                                     reliability=zenoh.Reliability.RELIABLE)

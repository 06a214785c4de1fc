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
# Largest batch on an agent's link (Zenoh's default is 65535; the smaller of the two ends' values is
# used). Zenoh reads each batch into a buffer of this size, and every sample decoded from it keeps the
# whole buffer alive until the sample is dropped. A subscriber's callback runs on a Python thread fed
# by a 256-sample queue, which fills while the agent's main thread holds the GIL: with 64 KB buffers
# that is up to 16 MB pinned in glibc arenas, the difference between 88 and 67 MB peak RSS per agent
# with 16 vehicles on a perfect channel. Agents' messages are small (frames are 26 bytes);
# telemetry batches are larger and Zenoh fragments them.
AGENT_BATCH_SIZE = 4096
ZENOH_BATCH_SIZE = 65535  # Zenoh's default


def make_config(mode: str, *, connect: Sequence[str] = (), listen: Sequence[str] = (),
                config_file: Path | None = None, batch_size: int | None = None) -> zenoh.Config:
    """A Zenoh configuration for one of our processes (`mode`: client, peer or router).

    `batch_size` caps the link's batches unless the configuration file sets a value of its own.
    """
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
    if batch_size is not None and conf.get_json("transport/link/tx/batch_size") == str(ZENOH_BATCH_SIZE):
        conf.insert_json5("transport/link/tx/batch_size", json.dumps(batch_size))
    if connect:
        conf.insert_json5("connect/endpoints", json.dumps(list(connect)))
    if listen:
        conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
    return conf


def open_session(mode: str, *, connect: Sequence[str] = (), listen: Sequence[str] = (),
                 config_file: Path | None = None, batch_size: int | None = None) -> zenoh.Session:
    """Open a session; a failure to reach the endpoints is a user error naming them."""
    conf = make_config(mode, connect=connect, listen=listen, config_file=config_file, batch_size=batch_size)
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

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
import math
import time
from collections.abc import Sequence
from pathlib import Path

import zenoh

from auvform.errors import AuvsimError, ConfigError

# Reconnection back-off of client sessions (see the module docstring).
CLIENT_RETRY = {"period_init_ms": 250, "period_max_ms": 2000, "period_increase_factor": 2}
# Largest batch on an agent's link (Zenoh's default is 65535; the smaller of the two ends' values is
# used). Zenoh reads each batch into a buffer of this size, and every sample decoded from it keeps the
# whole buffer alive until the sample is dropped. A subscriber's callback runs on a Python thread fed
# by a 256-sample queue, which fills while the agent's main thread holds the GIL: with 64 KB buffers
# that is up to 16 MB pinned in glibc arenas per agent (16 vehicles on a perfect channel; README,
# Performance). Agents' messages are small (frames are 26 bytes);
# telemetry batches are larger and Zenoh fragments them.
AGENT_BATCH_SIZE = 4096
ZENOH_BATCH_SIZE = 65535  # Zenoh's default


def check_endpoints(endpoints: Sequence[str], flag: str) -> None:
    """ConfigError naming `flag` for the first endpoint Zenoh cannot parse."""
    for endpoint in endpoints:
        try:
            zenoh.Config().insert_json5("connect/endpoints", json.dumps([endpoint]))
        except Exception:  # zenoh raises its own ZError type
            raise ConfigError(flag, f"{endpoint!r} is not a Zenoh endpoint (PROTOCOL/ADDRESS, e.g. "
                              "tcp/10.0.0.1:7447)") from None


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
    check_endpoints(connect, "--connect")
    check_endpoints(listen, "--listen")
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


# A client that lost its router retries at most every period_max_ms: once a restarted router is
# back, every client has found it again within two such periods (the second for margin).
RECONNECT_GRACE_S = 2 * CLIENT_RETRY["period_max_ms"] / 1000.0
# Samples a recoverable publisher keeps for subscribers that missed them, and how often it tells
# them the newest one's number (a subscriber that missed the last samples learns of it that way).
RECOVERY_CACHE_SAMPLES = 256
RECOVERY_HEARTBEAT_S = 0.5


def recoverable_publisher(session: zenoh.Session, key: str) -> zenoh.ext.AdvancedPublisher:
    """A reliable publisher whose samples a `recovering_subscriber` gets even across a router restart.

    Zenoh's advanced publisher numbers its samples, keeps the last RECOVERY_CACHE_SAMPLES and
    announces the newest number periodically; a subscriber that sees a gap queries the cache for it.
    For low-rate keys (telemetry, formation commands, mission events): numbering and caching cost
    per sample, which the medium's frames cannot afford (they have their own replay,
    `auvform.transport.frame_replay`).
    """
    import zenoh.ext

    return zenoh.ext.declare_advanced_publisher(
        session, key, congestion_control=zenoh.CongestionControl.BLOCK,
        reliability=zenoh.Reliability.RELIABLE,
        cache=zenoh.ext.CacheConfig(RECOVERY_CACHE_SAMPLES),
        sample_miss_detection=zenoh.ext.MissDetectionConfig(heartbeat=RECOVERY_HEARTBEAT_S,
                                                            sporadic_heartbeat=None))


def recovering_subscriber(session: zenoh.Session, key: str, handler):
    """A subscriber that recovers, in order and once each, the samples of recoverable publishers it
    missed (samples of plain publishers pass through as they come)."""
    import zenoh.ext

    return zenoh.ext.declare_advanced_subscriber(session, key, handler,
                                                 recovery=zenoh.ext.RecoveryConfig(periodic_queries=None,
                                                                                   heartbeat=True))


class RouterWatch:
    """Whether a client session has its router, and since when (polled, from the caller's thread).

    A router restart withdraws every liveliness token at once and declares them again as clients
    reconnect; absences must be judged only from RECONNECT_GRACE_S after our own reconnection.
    """

    def __init__(self, session: zenoh.Session) -> None:
        self._session = session
        self._connected = True
        self.back_at = -math.inf  # monotonic time of the last reconnection (never: -inf)

    def connected(self) -> bool:
        """Whether the session has a router now (updates `back_at` on a reconnection)."""
        now_connected = bool(self._session.info.routers_zid())
        if now_connected and not self._connected:
            self.back_at = time.monotonic()
        self._connected = now_connected
        return now_connected

    def settled_since(self) -> float:
        """From when absences count: RECONNECT_GRACE_S after the last reconnection (inf: no router)."""
        if not self.connected():
            return math.inf
        return self.back_at + RECONNECT_GRACE_S

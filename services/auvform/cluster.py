"""The machine and the Ray cluster runs go to: how many cores this process may use, and a connection
to a Ray cluster (or a Ray instance on this machine), shared by the Ray backend of the experiments
and by the placement of one run's processes across nodes."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from typing import Any

import psutil

from auvform.errors import ConfigError

# Object store of a Ray instance started here: tasks pass only small records.
LOCAL_OBJECT_STORE_BYTES = 100 * 1024 * 1024


def available_cores() -> int:
    """CPUs this process may run on."""
    try:
        return len(psutil.Process().cpu_affinity())
    except (AttributeError, psutil.Error):  # no affinity on this platform
        return psutil.cpu_count() or 1


@contextlib.contextmanager
def ray_connection(address: str | None) -> Iterator[None]:
    """Connect to the Ray cluster at `address`, or start a Ray instance on this machine (None).

    A connection made here is closed on exit (a Ray instance started here is stopped); one that
    the process already had is left open.
    """
    if not address and "ray" not in sys.modules:
        # A Ray instance for this machine alone listens on loopback, not on the host's address
        # (Ray's own switch for single-machine use; read when ray is imported).
        os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    import ray

    if ray.is_initialized():
        yield
        return
    common: dict[str, Any] = {"logging_level": "ERROR", "log_to_driver": False}
    if address:
        try:
            ray.init(address=address, **common)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            detail = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ConfigError("--ray-address", f"cannot connect to a Ray cluster at {address!r}: "
                              f"{detail}") from None
    else:
        # Only this machine's CPUs, a small object store and no dashboard: a local instance is a
        # scheduler for runs, nothing more.
        ray.init(num_cpus=available_cores(), object_store_memory=LOCAL_OBJECT_STORE_BYTES,
                 include_dashboard=False, **common)
    try:
        yield
    finally:
        ray.shutdown()

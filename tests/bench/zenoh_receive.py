"""CPU that receiving one small Zenoh message costs a process whose main thread is busy in Python.

    python tests/bench/zenoh_receive.py [--messages N] [--repeat R]

A router, a publisher and a subscriber, each its own process on loopback (multicast scouting off, a
free port). The publisher puts N 48-byte messages (an acoustic frame's size), one every millisecond,
express; the subscriber's main thread runs a Python loop meanwhile, like an agent stepping its
ticks. Printed per mode: the CPU of the subscriber's threads other than the main one per message
received, with a Python callback (what `transport.zenoh_medium` declares) and with a FIFO channel
drained by the main thread (no Python on Zenoh's threads; the main thread's draining is then not
counted). A benchmark, not a test: the figures depend on the machine.
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import time

import zenoh

KEY = "zenoh-receive-bench"


def _config(mode: str, port: int) -> zenoh.Config:
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(mode))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints" if mode == "router" else "connect/endpoints",
                      json.dumps([f"tcp/127.0.0.1:{port}"]))
    return conf


def subscriber(mode: str, port: int, n: int) -> None:
    """Receive n messages while the main thread computes; print the CPU figures as JSON."""
    session = zenoh.open(_config("client", port))
    got: list[bytes] = []
    if mode == "callback":
        sub = session.declare_subscriber(f"{KEY}/m/*", lambda s: got.append(s.payload.to_bytes()))
    else:
        sub = session.declare_subscriber(f"{KEY}/m/*", zenoh.handlers.FifoChannel(n + 1))
    session.put(f"{KEY}/ready", b"")
    cpu0, main0, wall0 = time.process_time(), time.thread_time(), time.monotonic()
    x = 0.0
    while len(got) < n and time.monotonic() - wall0 < 60:
        for i in range(2000):
            x += i * 0.5
        if mode == "channel":
            while (sample := sub.try_recv()) is not None:
                got.append(sample.payload.to_bytes())
    other = (time.process_time() - cpu0) - (time.thread_time() - main0)
    print(json.dumps({"mode": mode, "received": len(got), "other_threads_us_per_message":
                      other / max(len(got), 1) * 1e6}))
    session.close()


def publisher(port: int, n: int) -> None:
    """Once the subscriber is ready, put n messages, one a millisecond."""
    session = zenoh.open(_config("client", port))
    ready: list[int] = []
    _ready_sub = session.declare_subscriber(f"{KEY}/ready", lambda _s: ready.append(1))
    pub = session.declare_publisher(f"{KEY}/m/f1", express=True)
    deadline = time.monotonic() + 30
    while not ready and time.monotonic() < deadline:
        time.sleep(0.01)
    for _ in range(n):
        pub.put(b"x" * 48)
        time.sleep(0.001)
    time.sleep(0.5)
    session.close()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--messages", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--role", choices=("callback", "channel", "publisher"), help=argparse.SUPPRESS)
    parser.add_argument("--port", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.role == "publisher":
        publisher(args.port, args.messages)
        return 0
    if args.role is not None:
        subscriber(args.role, args.port, args.messages)
        return 0
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    router = zenoh.open(_config("router", port))
    results: dict[str, list[float]] = {"callback": [], "channel": []}
    try:
        for _ in range(args.repeat):
            for mode in results:
                base = [sys.executable, __file__, "--messages", str(args.messages), "--port", str(port)]
                sub = subprocess.Popen([*base, "--role", mode], stdout=subprocess.PIPE, text=True)
                time.sleep(0.5)
                pub = subprocess.Popen([*base, "--role", "publisher"])
                out, _ = sub.communicate(timeout=120)
                pub.wait(timeout=60)
                results[mode].append(json.loads(out)["other_threads_us_per_message"])
    finally:
        router.close()
    for mode, values in results.items():
        print(f"{mode:>8}: {min(values):5.1f}-{max(values):5.1f} us of CPU per message received "
              f"outside the main thread ({args.repeat} runs of {args.messages})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

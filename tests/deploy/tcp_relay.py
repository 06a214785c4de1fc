"""A TCP relay that degrades a link: every chunk it forwards is delayed, some are stalled.

    python tcp_relay.py --listen HOST:PORT --to HOST:PORT [--delay-ms D] [--stall-p P] [--stall-ms S]

Each accepted connection gets its own upstream connection and one forwarding pipeline per
direction. A chunk read at time t is written at t + D; with probability P it is held for S more
milliseconds, and everything behind it waits too. That is what a lost TCP segment looks like to the
application: TCP retransmits it after a timeout and delivers the stream in order, so "loss" on a
reliable stream is a stall of the whole stream, never a missing byte. Random draws come from a
seeded numpy Generator (one stream per connection and direction), so a run's stalls repeat.

Used by tests/deploy/test_netns.py inside network namespaces that the test creates; it prints one
"listening" line on stdout when it accepts connections, runs until SIGTERM, and then prints its
totals ("connections=N chunks=N stalls=N").
"""

from __future__ import annotations

import argparse
import contextlib
import queue
import signal
import socket
import sys
import threading
import time

import numpy as np

CHUNK = 65536
# Totals over all connections, printed at exit (the GIL makes += on these safe enough for counting).
STATS = {"connections": 0, "chunks": 0, "stalls": 0}


def _address(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    return host, int(port)


class Pipe:
    """One direction of a connection: read chunks, write each one when it is due, in order."""

    def __init__(self, src: socket.socket, dst: socket.socket, delay_s: float, stall_p: float,
                 stall_s: float, rng: np.random.Generator) -> None:
        self.src, self.dst = src, dst
        self.delay_s, self.stall_p, self.stall_s = delay_s, stall_p, stall_s
        self.rng = rng
        self._due: queue.Queue[tuple[float, bytes]] = queue.Queue()

    def start(self) -> None:
        threading.Thread(target=self._read, daemon=True).start()
        threading.Thread(target=self._write, daemon=True).start()

    def _read(self) -> None:
        last_due = 0.0
        try:
            while data := self.src.recv(CHUNK):
                due = time.monotonic() + self.delay_s
                STATS["chunks"] += 1
                if self.stall_p > 0.0 and self.rng.random() < self.stall_p:
                    due += self.stall_s
                    STATS["stalls"] += 1
                last_due = max(last_due, due)  # a stream stays in order: nothing overtakes a stall
                self._due.put((last_due, data))
        except OSError:
            pass
        self._due.put((last_due, b""))

    def _write(self) -> None:
        try:
            while True:
                due, data = self._due.get()
                wait = due - time.monotonic()
                if wait > 0:
                    time.sleep(wait)
                if not data:
                    break
                self.dst.sendall(data)
        except OSError:
            pass
        for s in (self.dst, self.src):
            with contextlib.suppress(OSError):
                s.shutdown(socket.SHUT_RDWR)


def serve(listen: tuple[str, int], upstream: tuple[str, int], delay_s: float, stall_p: float,
          stall_s: float, seed: int) -> None:
    """Accept connections on `listen` and relay each to `upstream` until the process is stopped."""
    root = np.random.SeedSequence(seed)
    server = socket.create_server(listen)
    print(f"listening on {listen[0]}:{listen[1]}", flush=True)
    while True:
        client, _ = server.accept()
        try:
            up = socket.create_connection(upstream, timeout=5.0)
        except OSError:
            client.close()
            continue
        up.settimeout(None)
        for s in (client, up):
            s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        down_rng, up_rng = (np.random.Generator(np.random.PCG64(s)) for s in root.spawn(2))
        Pipe(client, up, delay_s, stall_p, stall_s, up_rng).start()
        Pipe(up, client, delay_s, stall_p, stall_s, down_rng).start()
        STATS["connections"] += 1


def main() -> int:
    """Parse the arguments and relay until SIGTERM."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--listen", required=True, type=_address)
    p.add_argument("--to", required=True, type=_address)
    p.add_argument("--delay-ms", type=float, default=0.0)
    p.add_argument("--stall-p", type=float, default=0.0)
    p.add_argument("--stall-ms", type=float, default=200.0)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    try:
        serve(args.listen, args.to, args.delay_ms / 1000.0, args.stall_p, args.stall_ms / 1000.0, args.seed)
    finally:
        print(" ".join(f"{k}={v}" for k, v in STATS.items()), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

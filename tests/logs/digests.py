"""Digests of what a run records, per topic: the reference that keeps existing missions' logs unchanged.

`python tests/logs/digests.py` rewrites `expected.json` from the current code (do that only when an
issue says a mission's log may change, and say so in the commit message).

Every message of every topic is hashed in log order (log time and payload bytes), except the
mission events, whose wall-clock field and stepping time differ between runs: of those only the
simulation time, kind and vehicle are hashed. MCAP metadata (git commit, versions) is left out.
"""

from __future__ import annotations

import hashlib
import json
import sys
import tempfile
from pathlib import Path

from mcap.reader import make_reader

ROOT = Path(__file__).resolve().parents[2]
EXPECTED = Path(__file__).with_name("expected.json")
# Study files (a `sweeps:` list over a mission) are not missions.
MISSIONS = sorted(p.relative_to(ROOT / "mission").as_posix() for p in (ROOT / "mission").rglob("*.yaml")
                  if "\nsweeps:" not in p.read_text())


def topic_digests(mcap_path: Path) -> dict[str, str]:
    """sha256 per topic of the recorded messages (see the module docstring)."""
    hashes: dict[str, hashlib._Hash] = {}
    with open(mcap_path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            h = hashes.setdefault(channel.topic, hashlib.sha256())
            data = message.data
            if channel.topic == "/mission/events":
                ev = json.loads(data)
                data = json.dumps([ev.get("t"), ev.get("kind"), ev.get("vehicle")]).encode()
            if channel.topic == "/log":
                continue
            h.update(message.log_time.to_bytes(8, "little"))
            h.update(len(data).to_bytes(4, "little"))
            h.update(data)
    return {topic: h.hexdigest() for topic, h in sorted(hashes.items())}


def mission_digests(relative: str, workdir: Path) -> dict[str, str]:
    """Run one shipped mission in-process and digest its log."""
    from auvform.config.loader import load_mission
    from auvform.in_process import run_inproc

    path = ROOT / "mission" / relative
    out = workdir / (relative.replace("/", "_") + ".mcap")
    run_inproc(load_mission(path), out, mission_path=path)
    return topic_digests(out)


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        result = {m: mission_digests(m, Path(tmp)) for m in MISSIONS}
    EXPECTED.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    print(f"wrote {EXPECTED} ({len(result)} missions)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

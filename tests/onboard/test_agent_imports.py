"""What an agent process imports: nothing heavy that its vehicle does not use (start-up CPU and RSS)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from auvform.experiments.bench import bench_mission

# Each is megabytes of resident memory and tens of milliseconds of start-up per agent.
HEAVY = ("_hashlib", "lxml", "scipy", "xarray", "rclpy", "foxglove", "foxglove_websocket", "matplotlib",
         "ray", "pandas", "mcap", "zstandard")

# The agent's own start-up path (auvsim agent's main up to its Zenoh session), in a fresh interpreter.
_AGENT_START = """
import json, sys
import auvform.cli
auvform.cli.prepare_agent_interpreter()
from auvform.processes import agent_process
from auvform.config.loader import load_mission
from auvform.onboard import factory
from auvform.onboard.agent import Agent
mission = load_mission(sys.argv[1])
for spec in mission.vehicles:
    start = factory.vehicle_start(mission, spec.id)
    vehicle = agent_process.make_vehicle(spec)
    Agent(mission, spec.id, vehicle, start=start)
    vehicle.close()
print(json.dumps(sorted({m.split(".")[0] for m, module in sys.modules.items() if module is not None})))
"""


@pytest.mark.parametrize("channel", ["perfect", "tdma4s", "physical"])
def test_an_agent_imports_nothing_heavy(channel: str, tmp_path: Path) -> None:
    mission = tmp_path / "m.yaml"
    mission.write_text(yaml.safe_dump(bench_mission(2, channel, 10.0)))
    res = subprocess.run([sys.executable, "-c", _AGENT_START, str(mission)], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    loaded = set(json.loads(res.stdout.strip().splitlines()[-1]))
    assert loaded.isdisjoint(HEAVY), sorted(loaded & set(HEAVY))

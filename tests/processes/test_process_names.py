"""The processes of a zenoh run carry their kind and vehicle; their names in files and messages."""

from __future__ import annotations

from auvform.processes.common import MISSION, RunProcess
from auvform.processes.ray_placement import placement


def test_the_placement_keys_processes_as_placement_json_names_them() -> None:
    plan = placement(["f1", "f2", "f3"], ["n1", "here", "n2"], "here")
    assert {p.label: node for p, node in plan.items()} == {
        "router": "here", "recorder": "here", "mission": "here",
        "agent:f1": "n1", "agent:f2": "n2", "agent:f3": "here"}
    agents = [p for p in plan if p.is_agent]
    assert [(p.kind, p.vehicle) for p in agents] == [("agent", "f1"), ("agent", "f2"), ("agent", "f3")]
    assert [p.title for p in agents] == ["agent f1", "agent f2", "agent f3"]
    assert RunProcess.agent("f1") in plan and MISSION.title == MISSION.label == "mission"
    assert not MISSION.is_agent

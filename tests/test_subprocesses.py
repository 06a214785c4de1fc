"""The command line of a child `auvsim` process, and its recognition (`auvsim bench` sorts by it)."""

from __future__ import annotations

import sys

from auvform.subprocesses import auvsim_argv, auvsim_verb


def test_a_child_auvsim_command_line_names_its_interpreter_and_is_recognised_by_its_verb() -> None:
    assert auvsim_argv("router", "--listen", "tcp/127.0.0.1:7447") == [
        sys.executable, "-m", "auvform.cli", "router", "--listen", "tcp/127.0.0.1:7447"]
    other = "/elsewhere/venv/bin/python"
    assert auvsim_argv("run", "m.yaml", python=other)[:4] == [other, "-m", "auvform.cli", "run"]
    for verb in ("agent", "mission", "recorder", "router"):
        assert auvsim_verb(auvsim_argv(verb, "--mission", "m.yaml", python=other)) == verb
    # What any version's launcher starts, spelled out: an older checkout measured by `auvsim bench`.
    assert auvsim_verb([other, "-m", "auvform.cli", "agent", "--id", "f1"]) == "agent"
    for argv in ([], [other], [other, "-m", "auvform.cli"], [other, "-c", "print()"],
                 [other, "-m", "ray.util.client.server", "run"], ["/usr/bin/auvsim", "run", "m.yaml"]):
        assert auvsim_verb(argv) is None

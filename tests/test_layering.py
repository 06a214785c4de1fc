"""Nothing imports upward: each part of the package imports only parts below it in LAYERS."""

from __future__ import annotations

import ast
from pathlib import Path

import auvform

PACKAGE = Path(auvform.__file__).parent

# Lowest first. A new module or subpackage takes its place here.
LAYERS = [
    "__init__", "errors", "output_paths", "validation", "progress", "subprocesses", "state", "messages",
    "geometry", "formation", "ros", "environment", "comms", "control", "navigation", "vehicle", "config",
    "onboard",
    "coordination", "recording", "analysis", "transport", "experiments", "processes", "cli",
]


def _part(path: Path) -> str:
    rel = path.relative_to(PACKAGE).with_suffix("").parts
    return rel[0]


def _imports() -> dict[tuple[str, str], str]:
    """(importing part, imported part) -> one file where it happens."""
    edges: dict[tuple[str, str], str] = {}
    for path in PACKAGE.rglob("*.py"):
        src = _part(path)
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "auvform":
                parts = node.module.split(".")
                dst = parts[1] if len(parts) > 1 else "__init__"
                if dst != src:
                    edges.setdefault((src, dst), str(path.relative_to(PACKAGE)))
    return edges


def test_every_part_has_a_layer() -> None:
    parts = {_part(p) for p in PACKAGE.rglob("*.py")} - {"py"}
    assert parts <= set(LAYERS), f"place these in LAYERS: {sorted(parts - set(LAYERS))}"


def test_nothing_imports_upward() -> None:
    rank = {name: i for i, name in enumerate(LAYERS)}
    upward = [f"{where}: {src} imports {dst}" for (src, dst), where in sorted(_imports().items())
              if rank.get(dst, -1) > rank.get(src, -1)]
    assert not upward, "\n".join(upward)

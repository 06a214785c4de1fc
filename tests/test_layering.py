"""Nothing imports upward, nothing imports in a circle, nothing imports another module's private names.

The order of the layers is the README's: the module table of its Layout section, lowest first. Every
import counts, whatever its form and wherever it stands (module level, inside a function, under
`TYPE_CHECKING`): `import auvform.x`, `from auvform import x`, `from auvform.x import y`, relative
imports, and `importlib.import_module("auvform.x")`.
"""

from __future__ import annotations

import ast
import re
import textwrap
from dataclasses import dataclass
from pathlib import Path

import auvform

PACKAGE = Path(auvform.__file__).parent
README = PACKAGE.parents[1] / "README.md"


@dataclass(frozen=True)
class Import:
    """One module importing another (or names from it)."""

    src: str
    """Dotted name of the importing module."""
    dst: str
    """Dotted name of the imported module (a package's `__init__` is the package's name)."""
    names: tuple[str, ...]
    """The names taken from `dst` (`from dst import a, b`), or the attributes used on it."""
    where: str
    """file:line"""


def readme_layers(readme: Path = README) -> list[str]:
    """The parts of the package, lowest first, as the README's module table lists them."""
    text = readme.read_text()
    table = text[text.index("| module | concept |"):].split("\n\n")[0]
    layers: list[str] = []
    for row in table.splitlines()[2:]:
        first_cell = row.split("|")[1]
        layers += [re.sub(r"(\.py|/)$", "", name) for name in re.findall(r"`([^`]+)`", first_cell)]
    return layers


def _modules(root: Path, package: str) -> dict[str, Path]:
    """Dotted module name -> file, for every module of the package at `root`."""
    out = {}
    for path in root.rglob("*.py"):
        parts = [package, *path.relative_to(root).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _resolve(name: str, modules: dict[str, Path]) -> str:
    """The module that `name` stands for: itself, else the nearest package above it."""
    while name not in modules and "." in name:
        name = name.rpartition(".")[0]
    return name


def imports(root: Path = PACKAGE, package: str = "auvform") -> list[Import]:
    """Every import of one of the package's modules by another, in every form."""
    modules = _modules(root, package)
    found: list[Import] = []
    for src, path in modules.items():
        is_package = path.name == "__init__.py"
        tree = ast.parse(path.read_text())
        aliases: dict[str, str] = {}  # local name -> module, for `import a.b as m` and `from a import b`

        def add(dst: str, names: tuple[str, ...], node: ast.AST, src: str = src, path: Path = path) -> None:
            dst = _resolve(dst, modules)
            if dst != src and (dst == package or dst.startswith(package + ".")):
                found.append(Import(src, dst, names, f"{path.relative_to(root)}:{node.lineno}"))

        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    add(alias.name, (), node)
                    if alias.asname:
                        aliases[alias.asname] = alias.name
            elif isinstance(node, ast.ImportFrom):
                if node.level:  # relative: from the module's own package upwards
                    base = src.split(".") if is_package else src.split(".")[:-1]
                    base = base[:len(base) - node.level + 1]
                    module = ".".join([*base, node.module] if node.module else base)
                else:
                    module = node.module or ""
                # `from pkg import sub` imports the submodule `pkg.sub` where there is one.
                subs = [a.name for a in node.names if f"{module}.{a.name}" in modules]
                for name in subs:
                    add(f"{module}.{name}", (), node)
                    local = next(a.asname or a.name for a in node.names if a.name == name)
                    aliases[local] = f"{module}.{name}"
                names = tuple(a.name for a in node.names if a.name not in subs)
                if names or not subs:
                    add(module, names, node)
            elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                  and node.func.attr == "import_module" and node.args
                  and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
                add(node.args[0].value, (), node)
        # Private attributes used on an imported module: `m._helper`.
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in aliases and _private(node.attr)):
                add(aliases[node.value.id], (node.attr,), node)
    return found


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def part(module: str, package: str = "auvform") -> str:
    """The part of the package a module belongs to: its first name below the package."""
    rest = module.removeprefix(package).lstrip(".")
    return rest.split(".")[0] if rest else "__init__"


def upward(found: list[Import], layers: list[str], package: str = "auvform") -> list[str]:
    rank = {name: i for i, name in enumerate(layers)}
    return [f"{i.where}: {part(i.src, package)} imports {part(i.dst, package)} ({i.dst})" for i in found
            if rank.get(part(i.dst, package), len(layers)) > rank.get(part(i.src, package), -1)]


def cycles(found: list[Import]) -> list[list[str]]:
    """The module import cycles (each strongly connected component of more than one module)."""
    graph: dict[str, set[str]] = {}
    for i in found:
        graph.setdefault(i.src, set()).add(i.dst)
        graph.setdefault(i.dst, set())
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's algorithm
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def private_names(found: list[Import]) -> list[str]:
    return [f"{i.where}: {i.src} takes {name} from {i.dst}"
            for i in found for name in i.names if _private(name)]


def test_every_part_has_a_layer() -> None:
    parts = {part(m) for m in _modules(PACKAGE, "auvform")}
    layers = readme_layers()
    assert len(layers) == len(set(layers)), "a part stands twice in the README's module table"
    assert parts <= set(layers), f"add these to the README's module table: {sorted(parts - set(layers))}"
    assert set(layers) <= parts, f"the README's module table lists missing parts: {set(layers) - parts}"


def test_nothing_imports_upward() -> None:
    problems = upward(imports(), readme_layers())
    assert not problems, "\n".join(problems)


def test_no_import_cycles() -> None:
    found = cycles(imports())
    assert not found, "\n".join(" <-> ".join(c) for c in found)


def test_no_private_name_is_imported_from_another_module() -> None:
    problems = private_names(imports())
    assert not problems, "\n".join(problems)


# Parts that must not import others, whatever the README's order says: transport/ is how frames and
# poses travel (the media, the Zenoh keys and sessions, ROS 2), not what runs a mission with them.
FORBIDDEN = {
    "transport": {"onboard", "coordination", "recording", "analysis", "in_process", "processes",
                  "experiments", "cli"},
    "processes": {"experiments", "cli"},
}


def forbidden(found: list[Import], rules: dict[str, set[str]] = FORBIDDEN,
              package: str = "auvform") -> list[str]:
    return [f"{i.where}: {part(i.src, package)} imports {i.dst}" for i in found
            if part(i.dst, package) in rules.get(part(i.src, package), set())]


def test_transport_imports_nothing_that_runs_a_mission() -> None:
    """transport/ imports nothing of onboard/, coordination/, recording/, analysis/, the run engines
    or experiments/; processes/ nothing of experiments/."""
    problems = forbidden(imports())
    assert not problems, "\n".join(problems)


def test_the_forbidden_check_catches_a_planted_import() -> None:
    launcher = "auvform.processes.launcher"
    planted = [Import("auvform.transport.keys", "auvform.onboard.agent", ("Agent",), "transport/keys.py:1"),
               Import(launcher, "auvform.experiments.runner", (), "processes/launcher.py:1"),
               Import(launcher, "auvform.transport.keys", (), "processes/launcher.py:2")]
    assert forbidden(planted) == ["transport/keys.py:1: transport imports auvform.onboard.agent",
                                  "processes/launcher.py:1: processes imports auvform.experiments.runner"]


_FORMS = {
    "import": "import pkg.high.mod\n",
    "import as": "import pkg.high.mod as m\n",
    "from package import module": "from pkg.high import mod\n",
    "from package import module as": "from pkg import high as h\n",
    "from module import name": "from pkg.high.mod import thing\n",
    "relative": "from ..high.mod import thing\n",
    "relative module": "from ..high import mod\n",
    "inside a function": "def f():\n    from pkg.high.mod import thing\n    return thing\n",
    "under TYPE_CHECKING": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import pkg.high\n",
    "importlib": "import importlib\nimportlib.import_module('pkg.high.mod')\n",
}


def _plant(root: Path, low_source: str, high_source: str = "thing = 1\n_hidden = 2\n") -> Path:
    pkg = root / "pkg"
    for sub in ("low", "high"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "low" / "mod.py").write_text(low_source)
    (pkg / "high" / "mod.py").write_text(high_source)
    return pkg


def test_the_checker_catches_each_import_form(tmp_path: Path) -> None:
    for n, (form, source) in enumerate(_FORMS.items()):
        pkg = _plant(tmp_path / str(n), source)
        problems = upward(imports(pkg, "pkg"), ["__init__", "low", "high"], "pkg")
        assert problems, f"an upward import missed: {form}"
        assert problems[0].startswith("low/mod.py:"), problems
    clean = _plant(tmp_path / "clean", "import os\nfrom pkg import low\n")
    assert upward(imports(clean, "pkg"), ["__init__", "low", "high"], "pkg") == []


def test_the_checker_catches_cycles_and_private_names(tmp_path: Path) -> None:
    pkg = _plant(tmp_path / "cycle", "def f():\n    from pkg.high.mod import thing\n",
                 textwrap.dedent("""\
                     from pkg.low import mod as low_mod
                     thing = low_mod._private_helper
                     from pkg.low.mod import _other
                 """))
    found = imports(pkg, "pkg")
    assert cycles(found) == [["pkg.high.mod", "pkg.low.mod"]]
    assert {p.split(": ")[1] for p in private_names(found)} == {
        "pkg.high.mod takes _private_helper from pkg.low.mod", "pkg.high.mod takes _other from pkg.low.mod"}


def test_the_readme_table_is_read_in_order(tmp_path: Path) -> None:
    readme = tmp_path / "README.md"
    readme.write_text("| module | concept |\n|---|---|\n| `a.py`, `b/` | x |\n| `c/` | y |\n\nmore\n")
    assert readme_layers(readme) == ["a", "b", "c"]

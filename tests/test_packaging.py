"""The wheel is complete: built from the sources and installed in a fresh virtual environment, it holds
every module of the package (pyproject.toml lists the packages explicitly), each of them imports from
the installed copy, the `auvsim` command runs, and the FMU C sources it ships build the vehicle FMUs."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "services" / "auvform"

# Run inside the fresh environment: every module of the installed package, imported, with its file.
_IMPORT_ALL = """
import importlib, json, pkgutil, sys
import auvform
names = ["auvform"] + [m.name for m in pkgutil.walk_packages(auvform.__path__, "auvform.")]
files = {name: importlib.import_module(name).__file__ for name in names}
json.dump(files, sys.stdout)
"""


def _source_modules() -> set[str]:
    names = set()
    for path in PACKAGE.rglob("*.py"):
        parts = ["auvform", *path.relative_to(PACKAGE).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts.pop()
        names.add(".".join(parts))
    return names


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh virtual environment with the wheel installed (`--no-deps`); its dependencies are taken
    from the test environment's site-packages, appended after its own (a `.pth` line), where the
    editable install's hook is not run, so `auvform` can come only from the wheel."""
    tmp = tmp_path_factory.mktemp("packaging")
    src = tmp / "src"
    # A copy of what the build reads, so that building writes nothing into the checkout.
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "*.pyc", "*.fmu")
    shutil.copytree(PACKAGE, src / "services" / "auvform", ignore=ignore)
    shutil.copytree(ROOT / "fmus", src / "fmus", ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation",
                    "--wheel-dir", str(tmp / "dist"), str(src)], check=True, cwd=tmp)
    (wheel,) = (tmp / "dist").glob("auvform-*.whl")
    env_dir = tmp / "env"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    python = env_dir / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--quiet", "--no-deps",
                    "--no-index", str(wheel)], check=True, cwd=tmp)
    purelib = "import sysconfig; print(sysconfig.get_paths()['purelib'])"
    fresh_site = subprocess.run([str(python), "-c", purelib], check=True, capture_output=True,
                                text=True).stdout.strip()
    (Path(fresh_site) / "test_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    return env_dir


def _run(env_dir: Path, *argv: str, **kwargs) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return subprocess.run(argv, capture_output=True, text=True, check=True, env=env,
                          cwd=env_dir.parent, **kwargs)


def test_every_module_ships_and_imports_from_the_wheel(installed: Path) -> None:
    out = _run(installed, str(installed / "bin" / "python"), "-c", _IMPORT_ALL).stdout
    files = json.loads(out)
    missing = _source_modules() - set(files)
    assert not missing, f"not in the wheel (add their packages to pyproject.toml): {sorted(missing)}"
    outside = {name: f for name, f in files.items()
               if not Path(f).resolve().is_relative_to(installed.resolve())}
    assert not outside, f"imported from outside the installed wheel: {outside}"
    typed = Path(files["auvform"]).with_name("py.typed")
    assert typed.exists(), "py.typed is not in the wheel"


def test_the_fmu_sources_ship_and_build_the_vehicles(installed: Path, tmp_path: Path) -> None:
    sources = [p.relative_to(ROOT / "fmus") for p in (ROOT / "fmus").rglob("*")
               if p.suffix in (".c", ".h", ".xml")]
    site = Path(_run(installed, str(installed / "bin" / "python"), "-c",
                     "import auvform.fmu_sources as s; print(s.__path__[0])").stdout.strip())
    assert site.resolve().is_relative_to(installed.resolve())
    absent = [str(s) for s in sources if not (site / s).is_file()]
    assert not absent, f"FMU sources not in the wheel: {absent}"
    out = _run(installed, str(installed / "bin" / "auvsim"), "build-fmus", "--out", str(tmp_path)).stdout
    built = sorted(p.name for p in tmp_path.glob("*.fmu"))
    assert built == ["Remus100.fmu", "Unicycle.fmu"], out
    assert _run(installed, str(installed / "bin" / "auvsim"), "--version").stdout.startswith("auvsim ")

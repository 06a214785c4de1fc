"""Building FMUs: archive layout, rebuild from shipped sources, cache keys, errors, concurrent builds."""

from __future__ import annotations

import ctypes
import math
import multiprocessing
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
from fmpy.validation import validate_fmu

from auvform.errors import FmuError
from auvform.vehicle import FmuVehicle, build_fmu, fmu_build, fmu_path


@pytest.fixture
def sources_copy(tmp_path, monkeypatch) -> Path:
    """A private copy of the FMU sources, selected through AUVFORM_FMU_SOURCES."""
    copy = tmp_path / "fmus"
    shutil.copytree(fmu_build.fmu_sources_dir(), copy)
    monkeypatch.setenv("AUVFORM_FMU_SOURCES", str(copy))
    return copy


@pytest.fixture
def cache(tmp_path, monkeypatch) -> Path:
    directory = tmp_path / "cache"
    monkeypatch.setenv("AUVFORM_CACHE_DIR", str(directory))
    return directory


@pytest.mark.parametrize("model", ["Remus100", "Unicycle"])
def test_archive_holds_description_binary_and_complete_sources(fmu_dir, model):
    with zipfile.ZipFile(fmu_dir / f"{model}.fmu") as archive:
        names = set(archive.namelist())
        description = ET.fromstring(archive.read("modelDescription.xml"))
        binary = archive.read(f"binaries/linux64/{model}.so")
    shipped = {n.removeprefix("sources/") for n in names if n.startswith("sources/")}
    assert shipped == {"fmi2_glue.c", "model_core.c", "model_core.h", "model.h", "model.c", "config.h",
                       *fmu_build.FMI2_HEADERS}
    listed = {f.get("name") for f in description.iterfind("CoSimulation/SourceFiles/File")}
    assert listed == {"fmi2_glue.c", "model_core.c", "model.c"}
    assert description.get("guid").encode() in binary  # the GUID the binary checks at instantiation


def _rebuild(sources: Path, c_files: list[str], library: Path) -> ctypes.CDLL:
    """Compile the C files an FMU lists, from its sources/ folder alone, as another FMI tool would."""
    paths = [str(sources / f) for f in c_files]
    command = ["cc", "-std=c99", "-shared", "-fPIC", f"-I{sources}", *paths, "-o", str(library), "-lm"]
    subprocess.run(command, check=True, capture_output=True)
    return ctypes.CDLL(str(library))


def test_shipped_sources_rebuild_without_the_repository(fmu_dir, tmp_path):
    with zipfile.ZipFile(fmu_dir / "Remus100.fmu") as archive:
        archive.extractall(tmp_path / "fmu")
    description = ET.parse(tmp_path / "fmu" / "modelDescription.xml").getroot()
    listed = [f.get("name") for f in description.iterfind("CoSimulation/SourceFiles/File")]
    dll = _rebuild(tmp_path / "fmu" / "sources", listed, tmp_path / "rebuilt.so")
    dll.fmi2GetVersion.restype = ctypes.c_char_p
    assert dll.fmi2GetVersion() == b"2.0"


def test_fmi3_sources_and_build_description_rebuild_without_the_repository(tmp_path):
    path = build_fmu("Unicycle", tmp_path / "out", fmi=3)
    with zipfile.ZipFile(path) as archive:
        archive.extractall(tmp_path / "fmu")
    sources = tmp_path / "fmu" / "sources"
    build = ET.parse(sources / "buildDescription.xml").getroot()
    listed = [f.get("name") for f in build.iterfind("BuildConfiguration/SourceFileSet/SourceFile")]
    assert sorted(listed) == ["fmi3_glue.c", "model.c", "model_core.c"]
    headers = {"model_core.h", "model.h", "config.h", *fmu_build.FMI3_HEADERS}
    assert {p.name for p in sources.iterdir()} >= headers
    dll = _rebuild(sources, listed, tmp_path / "rebuilt.so")
    dll.fmi3GetVersion.restype = ctypes.c_char_p
    assert dll.fmi3GetVersion() == b"3.0"


def test_fmu_path_caches_under_a_source_hash(cache):
    path = fmu_path("Unicycle")
    assert path.parent == cache
    assert re.fullmatch(r"Unicycle-[0-9a-f]{12}\.fmu", path.name)
    assert validate_fmu(str(path)) == []
    built = path.stat().st_mtime_ns
    assert fmu_path("Unicycle") == path
    assert path.stat().st_mtime_ns == built  # reused, not rebuilt
    assert list(cache.glob("*.tmp")) == []


def test_changed_sources_get_a_new_cache_entry(cache, sources_copy):
    first = fmu_path("Unicycle")
    model_c = sources_copy / "Unicycle" / "model.c"
    model_c.write_text(model_c.read_text() + "\n/* a change */\n")
    second = fmu_path("Unicycle")
    assert second != first
    assert first.is_file() and second.is_file()


def test_compiler_command_is_part_of_the_key(monkeypatch):
    key = fmu_build.source_hash("Remus100")
    monkeypatch.setenv("CC", "gcc")
    assert fmu_build.source_hash("Remus100") != key


def test_cache_directory_lookup(monkeypatch, tmp_path):
    monkeypatch.setenv("AUVFORM_CACHE_DIR", str(tmp_path / "explicit"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert fmu_build.cache_dir() == tmp_path / "explicit"
    monkeypatch.delenv("AUVFORM_CACHE_DIR")
    assert fmu_build.cache_dir() == tmp_path / "xdg" / "auvform"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert fmu_build.cache_dir() == tmp_path / "home" / ".cache" / "auvform"


def test_sources_come_from_the_package_data(monkeypatch):
    monkeypatch.delenv("AUVFORM_FMU_SOURCES", raising=False)
    sources = fmu_build.fmu_sources_dir()
    assert (sources / "common" / "fmi2_glue.c").is_file()
    assert (sources / "Remus100" / "modelDescription.xml").is_file()


def test_bad_sources_override(monkeypatch, tmp_path):
    monkeypatch.setenv("AUVFORM_FMU_SOURCES", str(tmp_path))
    with pytest.raises(FmuError, match="does not hold the FMU sources"):
        fmu_build.fmu_sources_dir()


def test_unknown_model_lists_the_known_ones(tmp_path):
    with pytest.raises(FmuError, match="unknown FMU model 'Torpedo'; known models: Remus100, Unicycle"):
        build_fmu("Torpedo", tmp_path)


def test_missing_compiler(monkeypatch, tmp_path):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    with pytest.raises(FmuError, match=r"C compiler .*no-such-cc.* not found"):
        build_fmu("Unicycle", tmp_path / "out")


def test_compile_error_carries_the_compiler_output(sources_copy, tmp_path):
    model_c = sources_copy / "Unicycle" / "model.c"
    model_c.write_text(model_c.read_text() + "\nthis is not C;\n")
    out = tmp_path / "out"
    with pytest.raises(FmuError, match=r"(?s)compiling the Unicycle FMU failed: .*model\.c:\d+:\d+: error"):
        build_fmu("Unicycle", out)
    assert list(out.glob("*")) == []


def test_guid_mismatch_between_xml_and_config_is_caught(sources_copy, tmp_path):
    xml = sources_copy / "Remus100" / "modelDescription.xml"
    other_guid = 'guid="{00000000-0000-4000-8000-000000000000}"'
    xml.write_text(re.sub(r'guid="\{[^}]+\}"', other_guid, xml.read_text()))
    with pytest.raises(FmuError, match=r"differs from MODEL_GUID in config\.h"):
        build_fmu("Remus100", tmp_path)


def test_concurrent_builds_into_one_directory(tmp_path, unicycle_fmu):
    out = tmp_path / "shared"
    # Spawned workers import the builder from the package (a test module is not importable there).
    with multiprocessing.get_context("spawn").Pool(4) as pool:
        paths = pool.starmap_async(build_fmu, [("Unicycle", out)] * 4).get(timeout=120)
    assert set(paths) == {out / "Unicycle.fmu"}
    assert sorted(p.name for p in out.iterdir()) == ["Unicycle.fmu"]  # no temporary files left
    assert validate_fmu(str(out / "Unicycle.fmu")) == []
    with FmuVehicle(out / "Unicycle.fmu", {"u0": 1.0}) as vehicle:
        vehicle.step(1.0)
        assert vehicle.pose().x == pytest.approx(0.2 * (1.0 - math.exp(-5.0)), rel=1e-6)
    # Same sources, same bytes: the archives are reproducible.
    assert (out / "Unicycle.fmu").read_bytes() == unicycle_fmu.read_bytes()


def test_build_fmus_returns_every_model(built_fmus):
    assert [p.name for p in built_fmus] == ["Remus100.fmu", "Unicycle.fmu"]
    assert all(p.is_file() for p in built_fmus)

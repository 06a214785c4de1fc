"""Build the vehicle FMUs from their C sources and cache them outside the source tree.

An FMU is compiled from exactly the files it ships in ``sources/`` (the shared FMI glue, the model and
the FMI 2 headers that come with fmpy), so any FMI tool can rebuild it. Cached FMUs are named by a hash
of those sources and the compiler command, which makes a stale cache impossible without comparing
mtimes. Every FMU is written to a temporary file beside its destination and moved into place with
``os.replace``, so processes building at the same time never see or leave a half-written archive.
"""

from __future__ import annotations

import hashlib
import os
import re
import shlex
import subprocess
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from importlib import resources
from pathlib import Path

from auvform.errors import FmuError

MODELS: tuple[str, ...] = ("Remus100", "Unicycle")

CFLAGS: tuple[str, ...] = ("-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-fvisibility=hidden")
LDLIBS: tuple[str, ...] = ("-lm",)
FMI2_HEADERS: tuple[str, ...] = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")

# Fixed archive timestamps: the same sources give the same archive bytes.
_ZIP_DATE_TIME = (2020, 1, 1, 0, 0, 0)
_GUID_DEFINE = re.compile(r'#define\s+MODEL_GUID\s+"([^"]+)"')


def fmu_sources_dir() -> Path:
    """Return the directory holding ``common/`` and one folder per model.

    Looked up as $AUVFORM_FMU_SOURCES, then the installed package data ``auvform.fmu_sources``, then
    the ``fmus/`` folder of a source checkout.
    """
    override = os.environ.get("AUVFORM_FMU_SOURCES")
    if override:
        path = Path(override)
        if not (path / "common" / "model.h").is_file():
            raise FmuError(
                f"AUVFORM_FMU_SOURCES={override} does not hold the FMU sources (no common/model.h)"
            )
        return path
    try:
        packaged = resources.files("auvform.fmu_sources")
    except ModuleNotFoundError:
        packaged = None
    if isinstance(packaged, Path) and (packaged / "common" / "model.h").is_file():
        return packaged
    checkout = Path(__file__).resolve().parents[3] / "fmus"
    if (checkout / "common" / "model.h").is_file():
        return checkout
    raise FmuError("cannot find the FMU C sources: set AUVFORM_FMU_SOURCES to the fmus/ directory")


def fmi_headers_dir() -> Path:
    """Return the directory of the FMI 2 C headers that ship with fmpy."""
    import fmpy  # deferred: importing fmpy is not free and most callers only need cached FMUs

    return Path(os.path.dirname(fmpy.__file__)) / "c-code"


def cache_dir() -> Path:
    """Return the FMU cache: $AUVFORM_CACHE_DIR, else $XDG_CACHE_HOME/auvform, else ~/.cache/auvform."""
    explicit = os.environ.get("AUVFORM_CACHE_DIR")
    if explicit:
        return Path(explicit)
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg else Path.home() / ".cache"
    return base / "auvform"


def compiler() -> list[str]:
    """Return the C compiler command: $CC (may carry options, e.g. "gcc -m64") or ``cc``."""
    return shlex.split(os.environ.get("CC") or "cc")


def _check_model(model: str) -> None:
    if model not in MODELS:
        raise FmuError(f"unknown FMU model {model!r}; known models: {', '.join(MODELS)}")


def _platform() -> tuple[str, str]:
    """The binaries/ folder name and shared-library suffix for this machine, as fmpy expects them."""
    import fmpy

    return fmpy.platform, fmpy.sharedLibraryExtension


def model_sources(model: str) -> dict[str, Path]:
    """Return the files shipped in the FMU's flat ``sources/`` folder, by name."""
    _check_model(model)
    root = fmu_sources_dir()
    files: dict[str, Path] = {}
    folders = [root / "common", root / model]
    for folder in folders:
        if not folder.is_dir():
            raise FmuError(f"FMU sources for {model} are incomplete: {folder} is missing")
        for path in sorted([*folder.glob("*.c"), *folder.glob("*.h")]):
            if path.name in files:
                raise FmuError(f"{path} and {files[path.name]} would share the name sources/{path.name}")
            files[path.name] = path
    headers = fmi_headers_dir()
    for name in FMI2_HEADERS:
        if not (headers / name).is_file():
            raise FmuError(f"the FMI 2 header {name} is missing from {headers}")
        files[name] = headers / name
    return files


def _model_description(model: str) -> Path:
    path = fmu_sources_dir() / model / "modelDescription.xml"
    if not path.is_file():
        raise FmuError(f"FMU sources for {model} are incomplete: {path} is missing")
    return path


def _check_consistency(model: str, sources: dict[str, Path], description: Path) -> None:
    """The XML must name this model, carry the GUID compiled into it and list every C file it ships."""
    try:
        root = ET.parse(description).getroot()
    except ET.ParseError as exc:
        raise FmuError(f"{description} is not well-formed XML: {exc}") from exc
    cosim = root.find("CoSimulation")
    if cosim is None or cosim.get("modelIdentifier") != model:
        raise FmuError(f"{description}: modelIdentifier must be {model!r}")
    config = sources.get("config.h")
    match = _GUID_DEFINE.search(config.read_text()) if config else None
    if match is None or match.group(1) != root.get("guid"):
        raise FmuError(f"{description}: guid {root.get('guid')!r} differs from MODEL_GUID in config.h")
    listed = {f.get("name") for f in cosim.iterfind("SourceFiles/File")}
    shipped = {name for name in sources if name.endswith(".c")}
    if listed != shipped:
        raise FmuError(
            f"{description}: <SourceFiles> lists {sorted(listed)} but the sources are {sorted(shipped)}"
        )


def source_hash(model: str) -> str:
    """Return a 12-hex-digit digest of everything that determines the FMU: sources, XML, compiler, flags."""
    digest = hashlib.sha256()
    sources = model_sources(model)
    for name in sorted(sources):
        digest.update(name.encode() + b"\0" + sources[name].read_bytes() + b"\0")
    digest.update(_model_description(model).read_bytes())
    digest.update("\0".join([*compiler(), *CFLAGS, *LDLIBS, *_platform()]).encode())
    return digest.hexdigest()[:12]


def _compile(model: str, sources: dict[str, Path], work: Path) -> Path:
    """Compile the flat copy of the sources in work/sources into a shared library; return its path."""
    _, suffix = _platform()
    staged = work / "sources"
    staged.mkdir()
    for name, path in sources.items():
        (staged / name).write_bytes(path.read_bytes())
    library = work / f"{model}{suffix}"
    # Relative paths from inside the work directory keep its random name out of the binary, so the
    # same sources give the same bytes.
    c_files = [f"sources/{name}" for name in sorted(sources) if name.endswith(".c")]
    command = [*compiler(), *CFLAGS, "-Isources", *c_files, "-o", library.name, *LDLIBS]
    try:
        result = subprocess.run(command, cwd=work, capture_output=True, text=True, check=False)
    except FileNotFoundError as exc:
        raise FmuError(f"C compiler {command[0]!r} not found: install one or set CC ({exc})") from exc
    if result.returncode != 0:
        raise FmuError(f"compiling the {model} FMU failed: {shlex.join(command)}\n{result.stderr.strip()}")
    return library


def _write_fmu(model: str, sources: dict[str, Path], description: Path, library: Path, dest: Path) -> None:
    """Write the archive to a temporary file beside dest, then atomically move it into place."""
    platform, suffix = _platform()
    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
    try:
        with os.fdopen(fd, "wb") as stream, zipfile.ZipFile(stream, "w", zipfile.ZIP_DEFLATED) as archive:
            entries = [
                ("modelDescription.xml", description),
                (f"binaries/{platform}/{model}{suffix}", library),
                *((f"sources/{name}", sources[name]) for name in sorted(sources)),
            ]
            for arcname, path in entries:
                info = zipfile.ZipInfo(arcname, date_time=_ZIP_DATE_TIME)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                archive.writestr(info, path.read_bytes())
        os.chmod(tmp_name, 0o644)  # mkstemp makes it private; a shared cache must be readable by all
        os.replace(tmp_name, dest)
    except BaseException:
        Path(tmp_name).unlink(missing_ok=True)
        raise


def _build(model: str, dest: Path) -> Path:
    sources = model_sources(model)
    description = _model_description(model)
    _check_consistency(model, sources, description)
    with tempfile.TemporaryDirectory(prefix=f"auvform-build-{model}-") as work:
        library = _compile(model, sources, Path(work))
        _write_fmu(model, sources, description, library, dest)
    return dest


def build_fmu(model: str, out_dir: Path) -> Path:
    """Compile ``model`` into ``out_dir/<model>.fmu`` (replacing any previous one) and return its path."""
    _check_model(model)
    return _build(model, Path(out_dir) / f"{model}.fmu")


def fmu_path(model: str) -> Path:
    """Return the cached FMU for ``model``, building it first when no FMU of the current sources exists."""
    _check_model(model)
    path = cache_dir() / f"{model}-{source_hash(model)}.fmu"
    if not path.is_file():
        _build(model, path)
    return path


def build_fmus(out_dir: Path | None = None) -> list[Path]:
    """Build every model into ``out_dir`` (as ``<model>.fmu``), or into the cache when it is None."""
    if out_dir is None:
        return [fmu_path(model) for model in MODELS]
    return [build_fmu(model, Path(out_dir)) for model in MODELS]

"""Build the vehicle FMUs from their C sources and cache them outside the source tree.

An FMU is compiled from exactly the files it ships in ``sources/`` (everything in ``fmus/common/``
but the other FMI version's glue, the model and the FMI headers that come with fmpy), so any FMI tool
can rebuild it. Both models build as FMI 2.0 (``fmi2_glue.c`` and the hand-written modelDescription.xml)
and as FMI 3.0 (``fmi3_glue.c`` and a modelDescription.xml generated from the FMI 2 one by
``fmi3_model_description``); both glues compile with the FMI-independent ``model_core.c``.
Cached FMUs are named by a hash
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
FMI3_HEADERS: tuple[str, ...] = ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")
FMI_VERSIONS: tuple[int, ...] = (2, 3)
_GLUES = {2: "fmi2_glue.c", 3: "fmi3_glue.c"}
_HEADERS = {2: FMI2_HEADERS, 3: FMI3_HEADERS}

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
    """Return the directory of the FMI 2 and 3 C headers that ship with fmpy."""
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


def _check_model(model: str, fmi: int = 2) -> None:
    if model not in MODELS:
        raise FmuError(f"unknown FMU model {model!r}; known models: {', '.join(MODELS)}")
    if fmi not in FMI_VERSIONS:
        raise FmuError(f"unknown FMI version {fmi!r}; the models build as FMI 2 or 3")


def _platform() -> tuple[str, str]:
    """The binaries/ folder name and shared-library suffix for this machine, as fmpy expects them."""
    import fmpy

    return fmpy.platform, fmpy.sharedLibraryExtension


def model_sources(model: str, fmi: int = 2) -> dict[str, Path]:
    """Return the files shipped in the FMU's flat ``sources/`` folder, by name (one FMI version's glue)."""
    _check_model(model, fmi)
    other_glues = {name for version, name in _GLUES.items() if version != fmi}
    root = fmu_sources_dir()
    files: dict[str, Path] = {}
    folders = [root / "common", root / model]
    for folder in folders:
        if not folder.is_dir():
            raise FmuError(f"FMU sources for {model} are incomplete: {folder} is missing")
        for path in sorted([*folder.glob("*.c"), *folder.glob("*.h")]):
            if path.name in other_glues:
                continue
            if path.name in files:
                raise FmuError(f"{path} and {files[path.name]} would share the name sources/{path.name}")
            files[path.name] = path
    headers = fmi_headers_dir()
    for name in _HEADERS[fmi]:
        if not (headers / name).is_file():
            raise FmuError(f"the FMI {fmi} header {name} is missing from {headers}")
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
    # The FMI 2 description lists the FMI 2 build's files; an FMI 3 build swaps the glue.
    listed = {_GLUES[3] if sources.keys() >= {_GLUES[3]} and f.get("name") == _GLUES[2] else f.get("name", "")
              for f in cosim.iterfind("SourceFiles/File")}
    shipped = {name for name in sources if name.endswith(".c")}
    if listed != shipped:
        raise FmuError(
            f"{description}: <SourceFiles> lists {sorted(listed)} but the sources are {sorted(shipped)}"
        )


def source_hash(model: str, fmi: int = 2) -> str:
    """Return a 12-hex-digit digest of everything that determines the FMU: sources, XML, compiler, flags."""
    digest = hashlib.sha256()
    sources = model_sources(model, fmi)
    for name in sorted(sources):
        digest.update(name.encode() + b"\0" + sources[name].read_bytes() + b"\0")
    digest.update(_model_description(model).read_bytes())
    if fmi != 2:
        digest.update(f"fmi{fmi}".encode() + Path(__file__).read_bytes())  # the generator of its XML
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


def _write_fmu(model: str, entries: list[tuple[str, bytes]], dest: Path) -> None:
    """Write the archive to a temporary file beside dest, then atomically move it into place."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
    try:
        with os.fdopen(fd, "wb") as stream, zipfile.ZipFile(stream, "w", zipfile.ZIP_DEFLATED) as archive:
            for arcname, data in entries:
                info = zipfile.ZipInfo(arcname, date_time=_ZIP_DATE_TIME)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                archive.writestr(info, data)
        os.chmod(tmp_name, 0o644)  # mkstemp makes it private; a shared cache must be readable by all
        os.replace(tmp_name, dest)
    except BaseException:
        Path(tmp_name).unlink(missing_ok=True)
        raise


# FMI 2 attributes of <CoSimulation> and their FMI 3 names (FMI 3.0, section 4.2.1).
_FMI3_COSIM_ATTRIBUTES = {
    "modelIdentifier": "modelIdentifier",
    "canHandleVariableCommunicationStepSize": "canHandleVariableCommunicationStepSize",
    "canGetAndSetFMUstate": "canGetAndSetFMUState",
    "canSerializeFMUstate": "canSerializeFMUState",
}
_FMI3_TYPES = {"Real": "Float64", "Integer": "Int32"}


def fmi3_model_description(fmi2_description: bytes) -> bytes:
    """The FMI 3.0 modelDescription.xml of a model, from its FMI 2.0 one.

    The variables keep their value references (the glue's numbering is shared); the independent
    variable `time` follows them; ModelStructure dependencies, indices in FMI 2, become value references.
    """
    root = ET.fromstring(fmi2_description)
    out = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0",
        "modelName": root.get("modelName", ""),
        "instantiationToken": root.get("guid", ""),
        "description": root.get("description", ""),
        "generationTool": "auvform fmus (hand-written C99; FMI 3 description generated from the FMI 2 one)",
        "variableNamingConvention": root.get("variableNamingConvention", "flat"),
    })
    cosim = root.find("CoSimulation")
    assert cosim is not None
    attributes = {new: cosim.get(old, "") for old, new in _FMI3_COSIM_ATTRIBUTES.items() if cosim.get(old)}
    ET.SubElement(out, "CoSimulation", {**attributes, "hasEventMode": "false",
                                        "providesIntermediateUpdate": "false"})
    for tag in ("UnitDefinitions", "LogCategories", "DefaultExperiment"):
        element = root.find(tag)
        if element is not None:
            out.append(element)
    variables = ET.SubElement(out, "ModelVariables")
    vr_of_index: dict[str, str] = {}
    last_vr = -1
    for index, sv in enumerate(root.iterfind("ModelVariables/ScalarVariable"), start=1):
        typed = next(iter(sv))
        attributes = {k: v for k, v in sv.attrib.items()}
        attributes.update({k: v for k, v in typed.attrib.items()})
        ET.SubElement(variables, _FMI3_TYPES[typed.tag], attributes)
        vr_of_index[str(index)] = sv.get("valueReference", "")
        last_vr = max(last_vr, int(sv.get("valueReference", "0")))
    ET.SubElement(variables, "Float64", {"name": "time", "valueReference": str(last_vr + 1),
                                         "causality": "independent", "variability": "continuous",
                                         "description": "Simulation time", "unit": "s"})
    structure = ET.SubElement(out, "ModelStructure")
    for unknown in root.iterfind("ModelStructure/Outputs/Unknown"):
        attributes = {"valueReference": vr_of_index[unknown.get("index", "")]}
        if unknown.get("dependencies") is not None:
            deps = unknown.get("dependencies", "").split()
            attributes["dependencies"] = " ".join(vr_of_index[d] for d in deps)
        ET.SubElement(structure, "Output", attributes)
    for unknown in root.iterfind("ModelStructure/InitialUnknowns/Unknown"):
        ET.SubElement(structure, "InitialUnknown", {"valueReference": vr_of_index[unknown.get("index", "")]})
    ET.indent(out, "  ")
    text: bytes = ET.tostring(out, encoding="utf-8")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + text + b"\n"


def _build_description(model: str, sources: dict[str, Path]) -> bytes:
    """The FMI 3 sources/buildDescription.xml: which files to compile (FMI 3.0, section 2.5.2)."""
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    config = ET.SubElement(root, "BuildConfiguration", {"modelIdentifier": model})
    files = ET.SubElement(config, "SourceFileSet", {"language": "C99"})
    for name in sorted(n for n in sources if n.endswith(".c")):
        ET.SubElement(files, "SourceFile", {"name": name})
    ET.indent(root, "  ")
    text: bytes = ET.tostring(root, encoding="utf-8")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + text + b"\n"


def _build(model: str, dest: Path, fmi: int = 2) -> Path:
    sources = model_sources(model, fmi)
    description = _model_description(model)
    _check_consistency(model, sources, description)
    platform, suffix = _platform()
    xml = description.read_bytes()
    extra: list[tuple[str, bytes]] = []
    if fmi == 3:
        xml = fmi3_model_description(xml)
        extra = [("sources/buildDescription.xml", _build_description(model, sources))]
    with tempfile.TemporaryDirectory(prefix=f"auvform-build-{model}-") as work:
        library = _compile(model, sources, Path(work))
        entries = [
            ("modelDescription.xml", xml),
            (f"binaries/{_binaries_folder(fmi, platform)}/{model}{suffix}", library.read_bytes()),
            *extra,
            *((f"sources/{name}", sources[name].read_bytes()) for name in sorted(sources)),
        ]
        _write_fmu(model, entries, dest)
    return dest


def _binaries_folder(fmi: int, platform: str) -> str:
    """FMI 2 names binaries linux64, FMI 3 x86_64-linux (the platform tuple)."""
    if fmi == 2:
        return platform
    import fmpy

    return str(fmpy.platform_tuple)


def fmu_file_name(model: str, fmi: int = 2) -> str:
    """The FMU's file name in an output directory: ``<model>.fmu``, or ``<model>-fmi3.fmu``."""
    return f"{model}.fmu" if fmi == 2 else f"{model}-fmi{fmi}.fmu"


def build_fmu(model: str, out_dir: Path, fmi: int = 2) -> Path:
    """Compile ``model`` as FMI ``fmi`` into ``out_dir`` (replacing any previous one); return its path."""
    _check_model(model, fmi)
    return _build(model, Path(out_dir) / fmu_file_name(model, fmi), fmi)


def fmu_path(model: str, fmi: int = 2) -> Path:
    """Return the cached FMU for ``model``, building it first when no FMU of the current sources exists."""
    _check_model(model, fmi)
    tag = "" if fmi == 2 else f"fmi{fmi}-"
    path = cache_dir() / f"{model}-{tag}{source_hash(model, fmi)}.fmu"
    if not path.is_file():
        _build(model, path, fmi)
    return path


def build_fmus(out_dir: Path | None = None, fmi: int = 2) -> list[Path]:
    """Build every model as FMI ``fmi`` into ``out_dir``, or into the cache when it is None."""
    if out_dir is None:
        return [fmu_path(model, fmi) for model in MODELS]
    return [build_fmu(model, Path(out_dir), fmi) for model in MODELS]

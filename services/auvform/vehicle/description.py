"""The model description of an FMU this project built, read with the standard library.

fmpy's `read_model_description` parses with lxml, which maps 3.8 MB of shared library into every
agent that loads it (measured in /proc/PID/smaps). The built-in FMUs need none of its generality:
their XML is ours (`fmus/*/modelDescription.xml` and its FMI 3 translation in `fmu_build`), so this
reader gives the attributes that the vehicle, the model resolution and the start-up check read,
under fmpy's names. FMUs from elsewhere are still read, and validated, by fmpy; a test checks that
both readers agree on every built-in FMU.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path

# FMI 2 types a variable's child element names; FMI 3 names the element itself by its type.
_FMI2_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")
_FMI3_TYPES = ("Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64",
               "UInt64", "Boolean", "String", "Binary", "Enumeration", "Clock")
_FMI2_CONTINUOUS = ("Real",)
_FMI3_CONTINUOUS = ("Float32", "Float64")


@dataclass(frozen=True)
class Variable:
    """One model variable, with fmpy's attribute names and defaults."""

    name: str
    valueReference: int  # fmpy's and the FMI standard's names
    type: str
    causality: str
    variability: str
    start: str | None
    unit: str | None
    min: str | None = None
    max: str | None = None
    declaredType: None = None


@dataclass(frozen=True)
class Interface:
    """The co-simulation (or model exchange) element: what loading the binary needs."""

    modelIdentifier: str


@dataclass(frozen=True)
class Description:
    """The parts of modelDescription.xml that the vehicles and the model resolution read."""

    fmiVersion: str
    guid: str  # FMI 3's instantiationToken, as fmpy names it too
    coSimulation: Interface | None
    modelExchange: Interface | None
    modelVariables: tuple[Variable, ...]


def _fmi2_type_element(variable: ET.Element) -> ET.Element:
    """The child of an FMI 2 ScalarVariable that gives its type, start and unit."""
    for child in variable:
        if child.tag in _FMI2_TYPES:
            return child
    raise ValueError(f"variable {variable.get('name')!r} has no type element")


def _variable(element: ET.Element, fmi3: bool) -> Variable:
    causality = element.get("causality", "local")
    typed = element if fmi3 else _fmi2_type_element(element)
    type_name = typed.tag
    continuous = type_name in (_FMI3_CONTINUOUS if fmi3 else _FMI2_CONTINUOUS)
    variability = element.get("variability", "continuous" if continuous else "discrete")
    return Variable(
        name=element.get("name", ""),
        valueReference=int(element.get("valueReference", "0")),
        type=type_name,
        causality=causality,
        variability=variability,
        start=typed.get("start"),
        unit=typed.get("unit"),
        min=typed.get("min"),
        max=typed.get("max"),
    )


def read_builtin_description(path: Path) -> Description:
    """The model description of a built-in FMU (FMI 2 or 3). ValueError if the XML lacks what a
    vehicle needs; the archive is assumed to be an FMU (the caller checked)."""
    with zipfile.ZipFile(path) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    version = root.get("fmiVersion", "")
    fmi3 = version.startswith("3.")
    token = "instantiationToken" if fmi3 else "guid"
    guid = root.get(token)
    if guid is None:
        raise ValueError(f"{path.name}: modelDescription.xml has no {token}")

    def interface(tag: str) -> Interface | None:
        element = root.find(tag)
        return None if element is None else Interface(element.get("modelIdentifier", ""))

    variables_element = root.find("ModelVariables")
    elements = [] if variables_element is None else [
        e for e in variables_element if (e.tag in _FMI3_TYPES if fmi3 else e.tag == "ScalarVariable")]
    return Description(
        fmiVersion=version,
        guid=guid,
        coSimulation=interface("CoSimulation"),
        modelExchange=interface("ModelExchange"),
        modelVariables=tuple(_variable(e, fmi3) for e in elements),
    )

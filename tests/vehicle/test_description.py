"""The standard-library reader of the built-in FMUs' descriptions agrees with fmpy's."""

from __future__ import annotations

import subprocess
import sys
import zipfile

import pytest
from fmpy import read_model_description

from auvform.errors import FmuError
from auvform.vehicle.description import read_builtin_description
from auvform.vehicle.fmu_build import MODELS, fmu_path
from auvform.vehicle.fmu_vehicle import FmuVehicle

FIELDS = ("name", "valueReference", "type", "causality", "variability", "start", "unit", "min", "max",
          "declaredType")


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("model", MODELS)
def test_every_variable_reads_as_fmpy_reads_it(model, fmi):
    path = fmu_path(model, fmi=fmi)
    ours, theirs = read_builtin_description(path), read_model_description(str(path))
    assert ours.fmiVersion == theirs.fmiVersion
    assert ours.guid == theirs.guid
    assert ours.coSimulation is not None and theirs.coSimulation is not None
    assert ours.coSimulation.modelIdentifier == theirs.coSimulation.modelIdentifier
    assert (ours.modelExchange is None) == (theirs.modelExchange is None)
    assert len(ours.modelVariables) == len(theirs.modelVariables) > 10
    for mine, fmpys in zip(ours.modelVariables, theirs.modelVariables, strict=True):
        assert {f: getattr(mine, f) for f in FIELDS} == {f: getattr(fmpys, f) for f in FIELDS}


def test_a_vehicle_loads_without_lxml():
    """What the reader is for: an agent's FMU vehicle maps no lxml (3.8 MB of every agent's memory)."""
    code = ("import sys\nfrom auvform.vehicle.fmu_build import fmu_path\n"
            "from auvform.vehicle.fmu_vehicle import FmuVehicle\n"
            "with FmuVehicle(fmu_path('Remus100')) as v:\n    v.step(0.1)\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'lxml'))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_a_description_that_is_not_xml_is_named(tmp_path):
    path = tmp_path / "bad.fmu"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("modelDescription.xml", "<fmiModelDescription")
    with pytest.raises(FmuError, match=r"bad\.fmu: cannot read modelDescription\.xml"):
        FmuVehicle(path)

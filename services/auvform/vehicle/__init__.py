"""Vehicle dynamics as FMUs: build them from the C sources in fmus/ and step them in-process.

`fmu_build` compiles the FMI 2.0 co-simulation FMUs (Remus100, Unicycle) into a content-addressed
cache; `fmu_vehicle.FmuVehicle` loads one with fmpy and steps it with preallocated ctypes arrays.
"""

from auvform.vehicle.fmu_build import MODELS, build_fmu, build_fmus, fmu_path
from auvform.vehicle.fmu_vehicle import FmuVehicle

__all__ = ["MODELS", "FmuVehicle", "build_fmu", "build_fmus", "fmu_path"]

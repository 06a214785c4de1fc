"""C sources of the vehicle FMUs, installed as package data (``auvform.fmu_sources``).

Nothing here is Python: the module exists so that ``importlib.resources`` can locate the sources of an
installed ``auvsim`` and build its FMUs on first use (see ``auvform.vehicle.fmu_build``).
"""

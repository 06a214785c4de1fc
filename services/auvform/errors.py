"""The exceptions that reach a user: each carries a message that names what is wrong and where."""

from __future__ import annotations


class AuvsimError(Exception):
    """An error caused by the user's input or environment; the CLI prints it without a traceback."""

    exit_code = 1


class ConfigError(AuvsimError):
    """Invalid mission or configuration: names the file (if known), the field path and the value."""

    exit_code = 2

    def __init__(self, field: str, message: str, *, source: str | None = None) -> None:
        self.field = field
        self.source = source
        self.detail = message
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{field}: {message}")


class InputError(AuvsimError):
    """A file or path the user named is unusable (missing, unreadable, not a run log, a file where a
    folder is wanted): a user error, exit 2 like an invalid mission."""

    exit_code = 2


class FmuError(AuvsimError):
    """An FMU could not be built, loaded or stepped (missing file, corrupt archive, fmi2Error)."""

    exit_code = 3


class VehicleLost(AuvsimError):
    """A vehicle whose body or controller lives outside the simulator (a ROS 2 node) has gone silent.
    Its agent ends as a vehicle that died: `auvsim run` drops it from the run (as after a kill -9)
    instead of failing the run, which a process's own error does."""

    exit_code = 4

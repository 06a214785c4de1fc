"""How this package starts its own child processes (run services, sweep runs, Ray-placed processes)."""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

_PR_SET_PDEATHSIG = 1


def die_with_parent() -> None:
    """In a child, before exec: have the kernel SIGTERM it when the process that started it dies
    (Linux `PR_SET_PDEATHSIG`), so that a launcher, sweep or Ray worker killed with SIGKILL leaves no
    process of its run behind. Our services stop cleanly on SIGTERM."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


CHILD_PREEXEC: Callable[[], None] | None = die_with_parent if sys.platform.startswith("linux") else None
"""The `preexec_fn` of every child process we start (None where the kernel has no such switch)."""

ERROR_FILE_ENV = "AUVSIM_ERROR_FILE"
"""The environment variable that names where a child process writes the one-line error it ends with,
so that whoever started it can give that error as its own (`auvsim run` does, `processes.launcher`)."""


def report_error(message: str) -> None:
    """Write the error this process ends with where its parent asked for it (ERROR_FILE_ENV), if it did."""
    path = os.environ.get(ERROR_FILE_ENV)
    if path:
        with contextlib.suppress(OSError):
            Path(path).write_text(message + "\n")


def describe_exit(code: int) -> str:
    """A process's exit status for people: `exit code 2`, `killed by SIGKILL`."""
    if code >= 0:
        return f"exit code {code}"
    try:
        return f"killed by {signal.Signals(-code).name}"
    except ValueError:
        return f"killed by signal {-code}"


CLI_MODULE = "auvform.cli"
"""The module a child `auvsim` process runs (`python -m auvform.cli`)."""


def auvsim_argv(verb: str, *args: str, python: str | None = None) -> list[str]:
    """The command line of a child `auvsim VERB ARGS...`: `python -m auvform.cli VERB ARGS...`.

    The module rather than the `auvsim` script: it runs the auvform of `python` (this interpreter's by
    default; another checkout's for `auvsim bench --python`), whatever is on PATH, and every version
    of the package has had it.
    """
    return [python or sys.executable, "-m", CLI_MODULE, verb, *args]


def auvsim_verb(argv: Sequence[str]) -> str | None:
    """The verb of a command line `auvsim_argv` made (with any interpreter); None for any other."""
    if len(argv) > 3 and list(argv[1:3]) == ["-m", CLI_MODULE]:
        return argv[3]
    return None


FORWARDED_ENV = ("AUVFORM_CACHE_DIR",)
"""Variables a run takes from the process that planned it, wherever it runs (a Ray worker's
environment is its node's, not the caller's)."""


def forwarded_env() -> tuple[tuple[str, str], ...]:
    """This process's values of FORWARDED_ENV."""
    return tuple((k, os.environ[k]) for k in FORWARDED_ENV if k in os.environ)

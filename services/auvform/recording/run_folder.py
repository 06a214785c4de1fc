"""The folder a run writes into: one run at a time, and never over another run's log by accident.

A folder is claimed by holding an exclusive `flock` on it for as long as the run lasts, so a second
run aimed at the same folder (the same `--out`, or the same default name) is refused while the first
one is going, whatever `--force` says. A folder that already holds a log (`run.mcap`) is refused too
unless the user asks for the log to be replaced (`--force`). Without `--out` the folder is
`runs/<mission>-<date>-<time>`, with `-2`, `-3`, ... appended when that name is taken; each
candidate is created with `mkdir`, which fails if the folder exists, so two runs started in the same
second can never pick the same one.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import time
from dataclasses import dataclass
from pathlib import Path

from auvform.errors import ConfigError

LOG_NAME = "run.mcap"
DEFAULT_ROOT = Path("runs")
_MAX_SUFFIX = 10_000


def folder_name(mission_name: str) -> str:
    """A mission name as a safe folder-name part (letters, digits, '-', '_'; at most 40 characters)."""
    return "".join(c if c.isalnum() or c in "-_" else "-" for c in mission_name)[:40] or "run"


@dataclass
class RunFolder:
    """A claimed run folder; `release()` (or leaving the `with` block) gives it up."""

    path: Path
    _fd: int | None
    created: bool = False
    """Whether claiming it created the folder (else it was the user's, and stays)."""

    @property
    def log(self) -> Path:
        """The run's MCAP log in this folder."""
        return self.path / LOG_NAME

    def discard_if_unused(self, *written: str) -> None:
        """Remove the folder if this claim created it and the run wrote no log into it: a run that
        failed before it started leaves nothing behind. `written` names the files the run put there
        before its log (they go too); anything else keeps the folder."""
        if not self.created or self.log.exists() or self.log.is_symlink():
            return
        for name in written:
            with contextlib.suppress(FileNotFoundError):
                (self.path / name).unlink()
        with contextlib.suppress(OSError):  # not empty: something else is there, keep it
            self.path.rmdir()

    def release(self) -> None:
        """Drop the claim (closing the descriptor releases the lock)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> RunFolder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def _lock(path: Path) -> int | None:
    """An exclusive lock on the folder `path`; None if another process holds it."""
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    return fd


def _oserror(exc: OSError, path: Path) -> ConfigError:
    what = exc.strerror or str(exc)
    if isinstance(exc, (NotADirectoryError, FileExistsError)):
        what = "a part of the path is a file, not a folder"
    return ConfigError("--out", f"cannot create the run folder {path}: {what}")


def claim_run_folder(out: Path | None, mission_name: str, *, force: bool = False,
                     root: Path = DEFAULT_ROOT, now: float | None = None) -> RunFolder:
    """Create (or take) and lock the folder of a new run.

    `out` is the user's `--out` (None: a fresh folder under `root` named after the mission and the
    local time `now`, default the current time). Raises ConfigError (exit 2) when the folder cannot
    be created, is in use by another run, or holds a log and `force` is False; with `force` that
    log is deleted once the folder is ours.
    """
    if out is None:
        return _claim_fresh(root, mission_name, time.time() if now is None else now)
    if out.exists() and not out.is_dir():
        raise ConfigError("--out", f"{out} is a file, not a folder")
    existed = out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _oserror(exc, out) from None
    fd = _lock(out)
    if fd is None:
        raise ConfigError("--out", f"{out} is in use by another run: give another --out")
    claimed = RunFolder(out, fd, created=not existed)
    log = claimed.log
    if log.exists() or log.is_symlink():
        if not force:
            claimed.release()
            raise ConfigError("--out", f"{log} exists (the log of an earlier run): give another --out, "
                              "or --force to replace it")
        with contextlib.suppress(FileNotFoundError):
            log.unlink()
    return claimed


def _claim_fresh(root: Path, mission_name: str, now: float) -> RunFolder:
    base = f"{folder_name(mission_name)}-{time.strftime('%Y%m%d-%H%M%S', time.localtime(now))}"
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _oserror(exc, root) from None
    for n in range(1, _MAX_SUFFIX):
        path = root / (base if n == 1 else f"{base}-{n}")
        try:
            path.mkdir()  # atomic: exactly one of two racing runs creates a given name
        except FileExistsError:
            continue
        except OSError as exc:
            raise _oserror(exc, path) from None
        fd = _lock(path)
        if fd is None:  # cannot happen for a folder we just created, unless someone else races us
            continue
        return RunFolder(path, fd, created=True)
    raise ConfigError("--out", f"no free run folder name under {root} for {base}: give --out")
